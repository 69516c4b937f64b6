//! The scene: the world, the camera looking at it and the renderer drawing it. The window, the
//! browser and the headless commands all draw a frame through this one type.

use crate::gpu::Gpu;
use crate::render::renderer::FrameStats;
use crate::render::{Camera, RenderTarget, Renderer};
use crate::world::{GpuMemory, Quality, World};
pub use strata_core::camera::start_camera;
use strata_core::density::params::{DensityKind, DensityParams};
use strata_core::save::format::WorldFile;
use strata_core::world::ring::RingLayout;

/// What a scene shows; parsed from the CLI, URL parameters or embed options.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneOptions {
    pub density: DensityParams,
    /// The resident boxes; `None` (`quality=auto`): the [`Quality`] for the adapter.
    pub layout: Option<RingLayout>,
    /// `None`: start above the surface near the origin (or where `world` was saved).
    pub camera: Option<Camera>,
    /// A saved world to show: its parameters and edits replace `density`.
    pub world: Option<WorldFile>,
    /// The world's fixed GPU memory; `None` (`memory=auto`): the quickest the device fits.
    pub memory: Option<GpuMemory>,
}

impl Default for SceneOptions {
    fn default() -> Self {
        Self { density: DensityParams::terrain(7), layout: None, camera: None, world: None, memory: None }
    }
}

pub struct Scene {
    pub world: World,
    pub camera: Camera,
    pub renderer: Renderer,
    pub last_frame: FrameStats,
}

impl Scene {
    pub fn new(gpu: &Gpu, options: &SceneOptions) -> Self {
        let saved = options.world.as_ref().map(|w| w.header.camera.camera());
        let camera = options.camera.or(saved).unwrap_or_else(|| start_camera(&options.density, 0.0, 0.0));
        let memory = options.memory.unwrap_or_else(|| GpuMemory::fitting(&gpu.device.limits()));
        let layout = options.layout.unwrap_or_else(|| Quality::for_adapter(&gpu.info, "", &gpu.device.limits()).layout());
        let mut world = World::with_memory(gpu, options.density, layout, memory);
        if let Some(file) = &options.world {
            crate::save::open(&mut world, gpu, file.clone());
        }
        let mut renderer = Renderer::new(gpu);
        // Fog hides the edge of the resident world: it is thick by the nearest edge.
        renderer.look.fog_end = world.reach().max(48.0);
        renderer.look.fog_start = renderer.look.fog_end * 0.4;
        // The shapes of the other presets float in the air: a sea is the terrain's alone.
        if world.params().kind() != DensityKind::Terrain {
            renderer.look.sea_level = None;
        }
        Self { world, camera, renderer, last_frame: FrameStats::default() }
    }

    /// Records one frame into `target`.
    pub fn render(&mut self, gpu: &Gpu, encoder: &mut wgpu::CommandEncoder, target: &RenderTarget) {
        self.last_frame = self.renderer.render(gpu, encoder, target, &self.camera, self.world.drawn(), &self.world.pool);
    }

    /// Builds the whole world, renders one frame and reads it back as RGBA8 (headless).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn render_headless(&mut self, gpu: &Gpu, width: u32, height: u32) -> Result<Vec<u8>, crate::world::WorldError> {
        self.world.build_all(gpu, self.camera.position)?;
        let target = RenderTarget::new(gpu, width, height);
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        self.render(gpu, &mut encoder, &target);
        gpu.queue.submit([encoder.finish()]);
        Ok(target.read_rgba(gpu)?)
    }
}
