//! The frame: every visible chunk with one indirect indexed draw each (the GPU wrote the
//! arguments; nothing is read back), nearest first, then the sky where no terrain is, then the
//! sea, into a [`RenderTarget`].

use super::camera::Camera;
use super::frustum::Frustum;
pub use super::look::{Look, SEA_LEVEL, TerrainView};
use super::target::{COLOR_FORMAT, DEPTH_FORMAT, RenderTarget};
use super::textures::material_textures;
use crate::gpu::Gpu;
use crate::gpu::shaders::{Prelude, Shader, shader_file};
use crate::mesh::pool::{DRAW_ARGS_SIZE, MeshPool};
use crate::world::Dither;
use crate::world::build::ChunkMesh;
use glam::Vec3;
use strata_core::material::MaterialRules;
use strata_core::material::textures::PALETTE;
use strata_core::mesh::Vertex;

/// `Frame` in `shaders/frame.wgsl`.
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct FrameUniforms {
    pub view_proj: [[f32; 4]; 4],
    pub inv_view_proj: [[f32; 4]; 4],
    pub sun_dir: [f32; 4],
    pub sky_zenith: [f32; 4],
    pub sky_horizon: [f32; 4],
    pub fog: [f32; 4],
    /// The brush preview: centre relative to the camera, radius (0: none).
    pub brush: [f32; 4],
    /// The preview's colour; w: 1 for a cube, 0 for a sphere.
    pub brush_style: [f32; 4],
    /// [`MaterialRules`], and the sea level (world height) last ([`FrameUniforms::pack_rules`]).
    pub rules: [[f32; 4]; 2],
    /// Each material's dark and light colour ([`PALETTE`]).
    pub palette: [[f32; 4]; 10],
    /// The sea's height relative to the camera; seconds; the camera's x and z wrapped.
    pub water: [f32; 4],
    /// What the terrain shows ([`TerrainView`]); 1 to mark chunk borders; 1 for textures.
    pub view: [f32; 4],
}

impl FrameUniforms {
    /// [`FrameUniforms::rules`] for these rules and sea level (none: one far below any ground,
    /// so no sand by it), as `material_weights` in `shaders/terrain.wgsl` reads them.
    pub fn pack_rules(r: &MaterialRules, sea_level: Option<f32>) -> [[f32; 4]; 2] {
        [[r.beach, r.snow_line, r.dirt_slope, r.cliff_slope], [r.snow_slope, r.height_blend, r.slope_blend, sea_level.unwrap_or(-1.0e9)]]
    }
}

/// `ChunkDraw` in `shaders/terrain.wgsl`; one per drawn chunk at a 256-byte stride.
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct ChunkDraw {
    pub origin: [f32; 4],
    /// The chunk origin wrapped to `0..SURFACE_PERIOD` (exact in f32): surface detail repeats
    /// with that period, so it stays crisp at any distance from the world origin. w: voxels per
    /// cell (the chunk's level).
    pub wrapped: [f32; 4],
    /// The dither values kept, `[x, y)` (a [`Dither`]); `[0, 2)` keeps every pixel.
    pub dither: [f32; 4],
}

/// The period (voxels) of the surface colour detail.
const SURFACE_PERIOD: f64 = 2048.0;

const CHUNK_DRAW_STRIDE: u64 = 256;

pub const SKY: Shader = Shader { name: "sky", files: &[shader_file!("frame.wgsl"), shader_file!("sky.wgsl")], constants: &[constants] };
pub const TERRAIN: Shader =
    Shader { name: "terrain", files: &[shader_file!("frame.wgsl"), shader_file!("terrain.wgsl")], constants: &[constants] };
pub const WATER: Shader =
    Shader { name: "water", files: &[shader_file!("frame.wgsl"), shader_file!("water.wgsl")], constants: &[constants] };

/// The terrain views, for `frame.wgsl`.
fn constants(p: &mut Prelude) {
    p.values("VIEW", &TerrainView::ALL, TerrainView::name, |v| v as u32);
}

/// Where the brush would act, drawn on the terrain as a rim and a tint.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrushPreview {
    pub centre: glam::DVec3,
    pub radius: f32,
    pub cube: bool,
    pub color: Vec3,
}

/// What one frame drew.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameStats {
    pub chunks_drawn: u32,
    pub chunks_culled: u32,
    pub triangles_drawn: u64,
}

pub struct Renderer {
    sky: wgpu::RenderPipeline,
    terrain: wgpu::RenderPipeline,
    /// The terrain of chunks fading in or out, which discards the pixels they do not keep.
    fading: wgpu::RenderPipeline,
    water: wgpu::RenderPipeline,
    /// The generated material textures and their sampler (terrain group 2).
    materials_bind: wgpu::BindGroup,
    /// Layout of the water pass's view of the frame's depth (made per target).
    depth_layout: wgpu::BindGroupLayout,
    frame_buffer: wgpu::Buffer,
    frame_bind: wgpu::BindGroup,
    chunk_layout: wgpu::BindGroupLayout,
    chunk_buffer: wgpu::Buffer,
    chunk_bind: wgpu::BindGroup,
    pub look: Look,
    pub brush: Option<BrushPreview>,
}

impl Renderer {
    pub fn new(gpu: &Gpu) -> Self {
        let d = &gpu.device;
        let uniform_entry = |dynamic: bool, size: u64| wgpu::BindGroupLayoutEntry {
            binding: 0,
            visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: dynamic,
                min_binding_size: wgpu::BufferSize::new(size),
            },
            count: None,
        };
        let frame_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame"),
            entries: &[uniform_entry(false, std::mem::size_of::<FrameUniforms>() as u64)],
        });
        let chunk_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("chunk draw"),
            entries: &[uniform_entry(true, std::mem::size_of::<ChunkDraw>() as u64)],
        });
        let frame_buffer = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniforms"),
            size: std::mem::size_of::<FrameUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &frame_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: frame_buffer.as_entire_binding() }],
        });
        // Reverse-Z: nearer is greater, and the far plane (0) is where nothing was drawn. The
        // terrain writes depth; the sky, at the far plane, fills only what the terrain left; the
        // water tests against it without writing (it reads it as a texture).
        let depth = |pass: Pass| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(pass.is_terrain()),
            depth_compare: Some(if pass == Pass::Sky { wgpu::CompareFunction::GreaterEqual } else { wgpu::CompareFunction::Greater }),
            stencil: Default::default(),
            bias: Default::default(),
        };
        // One module per shader: the terrain's two pipelines share theirs.
        let pipeline = |shader: &Shader,
                        module: &wgpu::ShaderModule,
                        layouts: &[Option<&wgpu::BindGroupLayout>],
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        pass: Pass| {
            let layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(shader.name),
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
            d.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(shader.name),
                layout: Some(&layout),
                vertex: wgpu::VertexState { module, entry_point: Some("vs_main"), compilation_options: Default::default(), buffers },
                primitive: wgpu::PrimitiveState { cull_mode: pass.is_terrain().then_some(wgpu::Face::Back), ..Default::default() },
                depth_stencil: Some(depth(pass)),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module,
                    entry_point: Some(if pass == Pass::FadingTerrain { "fs_fading" } else { "fs_main" }),
                    compilation_options: Default::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format: COLOR_FORMAT,
                        blend: (pass == Pass::Water).then_some(wgpu::BlendState::ALPHA_BLENDING),
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: Vertex::SIZE,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Uint32],
        };
        let fragment_entry = |binding: u32, ty: wgpu::BindingType| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::FRAGMENT,
            ty,
            count: None,
        };
        let materials_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("material textures"),
            entries: &[
                fragment_entry(
                    0,
                    wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2Array,
                        multisampled: false,
                    },
                ),
                fragment_entry(1, wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering)),
            ],
        });
        let depth_layout = d.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("scene depth"),
            entries: &[fragment_entry(
                0,
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Depth,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
            )],
        });
        let sky = pipeline(&SKY, &SKY.module(d), &[Some(&frame_layout)], &[], Pass::Sky);
        let (terrain_module, terrain_layouts) = (TERRAIN.module(d), [Some(&frame_layout), Some(&chunk_layout), Some(&materials_layout)]);
        let terrain = pipeline(&TERRAIN, &terrain_module, &terrain_layouts, &[Some(vertex_layout.clone())], Pass::Terrain);
        let fading = pipeline(&TERRAIN, &terrain_module, &terrain_layouts, &[Some(vertex_layout)], Pass::FadingTerrain);
        let water = pipeline(&WATER, &WATER.module(d), &[Some(&frame_layout), Some(&depth_layout)], &[], Pass::Water);
        let materials_bind = material_textures(gpu, &materials_layout);
        let (chunk_buffer, chunk_bind) = Self::chunk_uniforms(d, &chunk_layout, 64);
        Self {
            sky,
            terrain,
            fading,
            water,
            materials_bind,
            depth_layout,
            frame_buffer,
            frame_bind,
            chunk_layout,
            chunk_buffer,
            chunk_bind,
            look: Look::default(),
            brush: None,
        }
    }

    fn chunk_uniforms(d: &wgpu::Device, layout: &wgpu::BindGroupLayout, capacity: u64) -> (wgpu::Buffer, wgpu::BindGroup) {
        let buffer = d.create_buffer(&wgpu::BufferDescriptor {
            label: Some("chunk draws"),
            size: capacity * CHUNK_DRAW_STRIDE,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind = d.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("chunk draws"),
            layout,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                    buffer: &buffer,
                    offset: 0,
                    size: wgpu::BufferSize::new(std::mem::size_of::<ChunkDraw>() as u64),
                }),
            }],
        });
        (buffer, bind)
    }

    /// Records the frame into `encoder`: every chunk inside the view frustum and nearer than the
    /// end of the fog (beyond it a chunk is drawn in the sky's own colour), the nearest first so
    /// that a GPU testing depth before shading shades what is hidden least, then the sky.
    pub fn render<'a>(
        &mut self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        camera: &Camera,
        chunks: impl IntoIterator<Item = (&'a ChunkMesh, Dither)>,
        pool: &MeshPool,
    ) -> FrameStats {
        let view_proj = camera.view_proj(target.aspect());
        let look = self.look;
        let frame = FrameUniforms {
            view_proj: view_proj.to_cols_array_2d(),
            inv_view_proj: view_proj.inverse().to_cols_array_2d(),
            sun_dir: look.sun_dir.extend(0.0).to_array(),
            sky_zenith: look.sky_zenith.extend(1.0).to_array(),
            sky_horizon: look.sky_horizon.extend(1.0).to_array(),
            fog: [look.fog_start, look.fog_end, 0.0, 0.0],
            brush: self.brush.map_or([0.0; 4], |b| (b.centre - camera.position).as_vec3().extend(b.radius).to_array()),
            brush_style: self.brush.map_or([0.0; 4], |b| b.color.extend(if b.cube { 1.0 } else { 0.0 }).to_array()),
            rules: FrameUniforms::pack_rules(&look.materials, look.sea_level),
            palette: std::array::from_fn(|i| PALETTE[i / 2][i % 2].extend(1.0).to_array()),
            water: {
                let wrapped = camera.position.rem_euclid(glam::DVec3::splat(SURFACE_PERIOD));
                let sea = look.sea_level.map_or(0.0, |level| (f64::from(level) - camera.position.y) as f32);
                [sea, look.time, wrapped.x as f32, wrapped.z as f32]
            },
            view: [look.view as u32 as f32, if look.chunk_borders { 1.0 } else { 0.0 }, if look.textured { 1.0 } else { 0.0 }, 0.0],
        };
        gpu.queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&frame));

        let frustum = Frustum::new(view_proj);
        let mut stats = FrameStats::default();
        let mut draws = Vec::new();
        for (chunk, dither) in chunks {
            let Some(mesh) = &chunk.mesh else { continue };
            let origin = (chunk.key.origin() - camera.position).as_vec3();
            let far = origin + Vec3::splat(chunk.key.size() as f32);
            let nearest = Vec3::ZERO.clamp(origin, far);
            if (look.cull_fogged && nearest.length() > look.fog_end) || !frustum.intersects_box(origin, far) {
                stats.chunks_culled += 1;
                continue;
            }
            stats.chunks_drawn += 1;
            stats.triangles_drawn += u64::from(chunk.triangles());
            let w = chunk.key.origin().rem_euclid(glam::DVec3::splat(SURFACE_PERIOD)).as_vec3();
            let draw = ChunkDraw {
                origin: [origin.x, origin.y, origin.z, chunk.key.origin().y as f32],
                wrapped: [w.x, w.y, w.z, chunk.key.spacing() as f32],
                dither: [dither.0[0], dither.0[1], 0.0, 0.0],
            };
            draws.push(Draw { fading: dither != Dither::ALL, distance: nearest.length(), uniform: draw, slot: mesh.draw_slot });
        }
        // Whole chunks nearest first, then the fading ones (their dithers complement each other,
        // so their order does not matter).
        draws.sort_by(|a, b| a.fading.cmp(&b.fading).then(a.distance.total_cmp(&b.distance)));
        if draws.len() as u64 * CHUNK_DRAW_STRIDE > self.chunk_buffer.size() {
            let capacity = (draws.len() as u64).next_power_of_two();
            (self.chunk_buffer, self.chunk_bind) = Self::chunk_uniforms(&gpu.device, &self.chunk_layout, capacity);
        }
        let mut bytes = vec![0u8; draws.len() * CHUNK_DRAW_STRIDE as usize];
        for (i, draw) in draws.iter().enumerate() {
            let at = i * CHUNK_DRAW_STRIDE as usize;
            bytes[at..at + std::mem::size_of::<ChunkDraw>()].copy_from_slice(bytemuck::bytes_of(&draw.uniform));
        }
        if !bytes.is_empty() {
            gpu.queue.write_buffer(&self.chunk_buffer, 0, &bytes);
        }

        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("frame"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(0.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.frame_bind, &[]);
        pass.set_pipeline(&self.terrain);
        pass.set_vertex_buffer(0, pool.vertex_buffer().slice(..));
        pass.set_index_buffer(pool.index_buffer().slice(..), wgpu::IndexFormat::Uint32);
        pass.set_bind_group(2, &self.materials_bind, &[]);
        let mut fading = false;
        for (i, draw) in draws.iter().enumerate() {
            if draw.fading && !std::mem::replace(&mut fading, true) {
                pass.set_pipeline(&self.fading);
            }
            pass.set_bind_group(1, &self.chunk_bind, &[(i as u64 * CHUNK_DRAW_STRIDE) as u32]);
            pass.draw_indexed_indirect(pool.draw_buffer(), u64::from(draw.slot) * DRAW_ARGS_SIZE);
        }
        pass.set_pipeline(&self.sky);
        pass.draw(0..3, 0..1);
        drop(pass);
        if look.sea_level.is_some() {
            self.draw_water(gpu, encoder, target);
        }
        stats
    }

    /// The sea over the terrain: a pass of its own, since it reads the depth the terrain wrote.
    fn draw_water(&self, gpu: &Gpu, encoder: &mut wgpu::CommandEncoder, target: &RenderTarget) {
        let depth = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("scene depth"),
            layout: &self.depth_layout,
            entries: &[wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&target.depth_view) }],
        });
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("water"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &target.color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
            })],
            // Read-only: tested against, and sampled by the shader at the same time.
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &target.depth_view,
                depth_ops: None,
                stencil_ops: None,
            }),
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_pipeline(&self.water);
        pass.set_bind_group(0, &self.frame_bind, &[]);
        pass.set_bind_group(1, &depth, &[]);
        pass.draw(0..6, 0..1);
    }
}

/// One chunk's draw in a frame, in the order they are drawn.
struct Draw {
    /// Drawn with the fading pipeline (its dither keeps only some pixels).
    fading: bool,
    /// From the camera to the nearest point of the chunk's box (voxels).
    distance: f32,
    uniform: ChunkDraw,
    /// Its indirect draw arguments' slot in the pool.
    slot: u32,
}

/// Which pass a pipeline draws: it decides depth, culling, blending and the fragment entry.
#[derive(Clone, Copy, PartialEq)]
enum Pass {
    Sky,
    Terrain,
    FadingTerrain,
    Water,
}

impl Pass {
    fn is_terrain(self) -> bool {
        matches!(self, Pass::Terrain | Pass::FadingTerrain)
    }
}
