//! The frame: sky, then every visible chunk with one indirect indexed draw each (the GPU wrote
//! the arguments; nothing is read back), into a [`RenderTarget`].

use super::camera::Camera;
use super::target::{COLOR_FORMAT, DEPTH_FORMAT, RenderTarget};
use crate::gpu::Gpu;
use crate::gpu::shaders::{Prelude, Shader, shader_file};
use crate::mesh::pool::{DRAW_ARGS_SIZE, MeshPool};
use crate::world::Dither;
use crate::world::build::ChunkMesh;
use glam::{Mat4, Vec3, Vec4};
use strata_core::material::MaterialRules;
use strata_core::material::textures::{self, PALETTE, TEXTURE_SIZE};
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
    /// [`MaterialRules`], and the sea level (world height) last.
    pub rules: [[f32; 4]; 2],
    /// Each material's dark and light colour ([`PALETTE`]).
    pub palette: [[f32; 4]; 10],
    /// The sea's height relative to the camera; seconds; the camera's x and z wrapped.
    pub water: [f32; 4],
    /// What the terrain shows ([`TerrainView`]); 1 to mark chunk borders; 1 for textures.
    pub view: [f32; 4],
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

/// What the terrain pass shows: the landscape, or one of its inputs for looking at the mesh.
/// The discriminants are shared with WGSL.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u32)]
pub enum TerrainView {
    #[default]
    Shaded = 0,
    /// The (texture-bent) normal as a colour.
    Normals = 1,
    /// The strongest material at each pixel, flat coloured.
    Materials = 2,
}

impl TerrainView {
    pub const ALL: [TerrainView; 3] = [Self::Shaded, Self::Normals, Self::Materials];

    pub fn name(self) -> &'static str {
        match self {
            Self::Shaded => "shaded",
            Self::Normals => "normals",
            Self::Materials => "materials",
        }
    }
}

pub const SKY: Shader = Shader { name: "sky", files: &[shader_file!("frame.wgsl"), shader_file!("sky.wgsl")], constants: &[constants] };
pub const TERRAIN: Shader =
    Shader { name: "terrain", files: &[shader_file!("frame.wgsl"), shader_file!("terrain.wgsl")], constants: &[constants] };
pub const WATER: Shader =
    Shader { name: "water", files: &[shader_file!("frame.wgsl"), shader_file!("water.wgsl")], constants: &[constants] };

/// The terrain views, for `frame.wgsl`.
fn constants(p: &mut Prelude) {
    p.values("VIEW", &TerrainView::ALL, TerrainView::name, |v| v as u32);
}

/// How the frame looks: light, sky, fog, sea and the materials' rules.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    pub sun_dir: Vec3,
    pub sky_zenith: Vec3,
    pub sky_horizon: Vec3,
    pub fog_start: f32,
    pub fog_end: f32,
    /// Leave out chunks wholly beyond the fog's end: they would be drawn in the sky's colour.
    pub cull_fogged: bool,
    /// The sea's surface (world height); `None`: no sea.
    pub sea_level: Option<f32>,
    pub materials: MaterialRules,
    pub view: TerrainView,
    /// Textured shading; off, each material's plain colours (a slow GPU's last resort).
    pub textured: bool,
    pub chunk_borders: bool,
    /// Seconds the waves have moved (a host advances it; fixed for a still frame).
    pub time: f32,
}

/// The sea level of the default terrain: low ground becomes bays, lakes and beaches.
pub const SEA_LEVEL: f32 = 0.0;

impl Default for Look {
    fn default() -> Self {
        Self {
            sun_dir: Vec3::new(0.62, 0.42, -0.66).normalize(),
            sky_zenith: Vec3::new(0.16, 0.34, 0.72),
            sky_horizon: Vec3::new(0.66, 0.76, 0.88),
            fog_start: 120.0,
            fog_end: 260.0,
            cull_fogged: true,
            sea_level: Some(SEA_LEVEL),
            materials: MaterialRules::default(),
            view: TerrainView::Shaded,
            textured: true,
            chunk_borders: false,
            time: 0.0,
        }
    }
}

impl Look {
    /// The sun's direction from its compass bearing (degrees clockwise from north, −z) and its
    /// elevation above the horizon (degrees).
    pub fn sun_from(bearing: f32, elevation: f32) -> Vec3 {
        let (b, e) = (bearing.to_radians(), elevation.to_radians());
        Vec3::new(b.sin() * e.cos(), e.sin(), -b.cos() * e.cos())
    }

    /// The sun's bearing and elevation in degrees (the inverse of [`sun_from`](Self::sun_from)).
    pub fn sun_angles(&self) -> (f32, f32) {
        let d = self.sun_dir.normalize_or(Vec3::Y);
        (d.x.atan2(-d.z).to_degrees().rem_euclid(360.0), d.y.clamp(-1.0, 1.0).asin().to_degrees())
    }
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
        // Reverse-Z: nearer is greater. The sky is drawn behind everything, the terrain writes
        // depth, the water tests against it without writing (it reads it as a texture).
        let depth = |pass: Pass| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(pass == Pass::Terrain),
            depth_compare: Some(if pass == Pass::Sky { wgpu::CompareFunction::Always } else { wgpu::CompareFunction::Greater }),
            stencil: Default::default(),
            bias: Default::default(),
        };
        let pipeline = |shader: &Shader,
                        layouts: &[Option<&wgpu::BindGroupLayout>],
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        pass: Pass| {
            let module = shader.module(d);
            let layout = d.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(shader.name),
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
            d.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(shader.name),
                layout: Some(&layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_main"),
                    compilation_options: Default::default(),
                    buffers,
                },
                primitive: wgpu::PrimitiveState { cull_mode: (pass == Pass::Terrain).then_some(wgpu::Face::Back), ..Default::default() },
                depth_stencil: Some(depth(pass)),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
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
        let sky = pipeline(&SKY, &[Some(&frame_layout)], &[], Pass::Sky);
        let terrain =
            pipeline(&TERRAIN, &[Some(&frame_layout), Some(&chunk_layout), Some(&materials_layout)], &[Some(vertex_layout)], Pass::Terrain);
        let water = pipeline(&WATER, &[Some(&frame_layout), Some(&depth_layout)], &[], Pass::Water);
        let materials_bind = material_textures(gpu, &materials_layout);
        let (chunk_buffer, chunk_bind) = Self::chunk_uniforms(d, &chunk_layout, 64);
        Self {
            sky,
            terrain,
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

    /// Records the frame into `encoder`: the sky, then every chunk inside the view frustum and
    /// nearer than the end of the fog (beyond it a chunk is drawn in the sky's own colour).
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
            rules: {
                let r = look.materials;
                [
                    [r.beach, r.snow_line, r.dirt_slope, r.cliff_slope],
                    [r.snow_slope, r.height_blend, r.slope_blend, look.sea_level.unwrap_or(-1.0e9)],
                ]
            },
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
            draws.push((draw, mesh.draw_slot));
        }
        if draws.len() as u64 * CHUNK_DRAW_STRIDE > self.chunk_buffer.size() {
            let capacity = (draws.len() as u64).next_power_of_two();
            (self.chunk_buffer, self.chunk_bind) = Self::chunk_uniforms(&gpu.device, &self.chunk_layout, capacity);
        }
        let mut bytes = vec![0u8; draws.len() * CHUNK_DRAW_STRIDE as usize];
        for (i, (draw, _)) in draws.iter().enumerate() {
            let at = i * CHUNK_DRAW_STRIDE as usize;
            bytes[at..at + std::mem::size_of::<ChunkDraw>()].copy_from_slice(bytemuck::bytes_of(draw));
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
        pass.set_pipeline(&self.sky);
        pass.draw(0..3, 0..1);
        pass.set_pipeline(&self.terrain);
        pass.set_vertex_buffer(0, pool.vertex_buffer().slice(..));
        pass.set_index_buffer(pool.index_buffer().slice(..), wgpu::IndexFormat::Uint32);
        pass.set_bind_group(2, &self.materials_bind, &[]);
        for (i, (_, slot)) in draws.iter().enumerate() {
            pass.set_bind_group(1, &self.chunk_bind, &[(i as u64 * CHUNK_DRAW_STRIDE) as u32]);
            pass.draw_indexed_indirect(pool.draw_buffer(), u64::from(*slot) * DRAW_ARGS_SIZE);
        }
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

/// Which pass a pipeline draws: it decides depth, culling and blending.
#[derive(Clone, Copy, PartialEq)]
enum Pass {
    Sky,
    Terrain,
    Water,
}

/// Uploads the generated material textures (every mip of every layer) and binds them with a
/// repeating, trilinear sampler.
fn material_textures(gpu: &Gpu, layout: &wgpu::BindGroupLayout) -> wgpu::BindGroup {
    let layers = textures::layers();
    let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
        label: Some("material textures"),
        size: wgpu::Extent3d { width: TEXTURE_SIZE, height: TEXTURE_SIZE, depth_or_array_layers: layers.len() as u32 },
        mip_level_count: textures::mip_count(),
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    for (z, layer) in (0u32..).zip(layers) {
        for (level, mip) in (0u32..).zip(&layer.mips) {
            let size = TEXTURE_SIZE >> level;
            gpu.queue.write_texture(
                wgpu::TexelCopyTextureInfo {
                    texture: &texture,
                    mip_level: level,
                    origin: wgpu::Origin3d { x: 0, y: 0, z },
                    aspect: wgpu::TextureAspect::All,
                },
                bytemuck::cast_slice(mip),
                wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(size * 4), rows_per_image: Some(size) },
                wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 1 },
            );
        }
    }
    let view =
        texture.create_view(&wgpu::TextureViewDescriptor { dimension: Some(wgpu::TextureViewDimension::D2Array), ..Default::default() });
    let sampler = gpu.device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("material textures"),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    });
    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("material textures"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&view) },
            wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&sampler) },
        ],
    })
}

/// The five finite planes of a view frustum (camera-relative; the far plane is at infinity).
struct Frustum {
    planes: [Vec4; 5],
}

impl Frustum {
    fn new(view_proj: Mat4) -> Self {
        let r = |i| view_proj.row(i);
        // Left, right, bottom, top, near (reverse-Z: near is w - z >= 0; the far plane is at infinity).
        Self { planes: [r(3) + r(0), r(3) - r(0), r(3) + r(1), r(3) - r(1), r(3) - r(2)] }
    }

    fn intersects_box(&self, min: Vec3, max: Vec3) -> bool {
        self.planes.iter().all(|p| {
            let corner = Vec3::select(p.truncate().cmpge(Vec3::ZERO), max, min);
            p.truncate().dot(corner) + p.w >= 0.0
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frustum_keeps_what_is_ahead_and_culls_what_is_behind() {
        let cam = Camera { pitch: 0.0, ..Camera::default() };
        let f = Frustum::new(cam.view_proj(1.0));
        assert!(f.intersects_box(Vec3::new(-1.0, -1.0, -20.0), Vec3::new(1.0, 1.0, -18.0)));
        assert!(!f.intersects_box(Vec3::new(-1.0, -1.0, 18.0), Vec3::new(1.0, 1.0, 20.0)));
        assert!(!f.intersects_box(Vec3::new(100.0, -1.0, -20.0), Vec3::new(102.0, 1.0, -18.0)));
    }
}
