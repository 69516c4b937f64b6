//! The frame: sky, then every visible chunk with one indirect indexed draw each (the GPU wrote
//! the arguments; nothing is read back), into a [`RenderTarget`].

use super::camera::Camera;
use super::target::{COLOR_FORMAT, DEPTH_FORMAT, RenderTarget};
use crate::gpu::{Gpu, shaders};
use crate::mesh::Vertex;
use crate::mesh::pool::{DRAW_ARGS_SIZE, MeshPool};
use crate::world::build::ChunkMesh;
use crate::world::chunk::CHUNK_CELLS;
use glam::{Mat4, Vec3, Vec4};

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
}

/// `ChunkDraw` in `shaders/terrain.wgsl`; one per drawn chunk at a 256-byte stride.
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct ChunkDraw {
    pub origin: [f32; 4],
    /// The chunk origin wrapped to `0..SURFACE_PERIOD` (exact in f32): surface detail repeats
    /// with that period, so it stays crisp at any distance from the world origin.
    pub wrapped: [f32; 4],
}

/// The period (voxels) of the surface colour detail.
const SURFACE_PERIOD: f64 = 2048.0;

const CHUNK_DRAW_STRIDE: u64 = 256;

/// How the frame looks: light, sky and fog.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Look {
    pub sun_dir: Vec3,
    pub sky_zenith: Vec3,
    pub sky_horizon: Vec3,
    pub fog_start: f32,
    pub fog_end: f32,
    /// Leave out chunks wholly beyond the fog's end: they would be drawn in the sky's colour.
    pub cull_fogged: bool,
}

impl Default for Look {
    fn default() -> Self {
        Self {
            sun_dir: Vec3::new(0.62, 0.42, -0.66).normalize(),
            sky_zenith: Vec3::new(0.16, 0.34, 0.72),
            sky_horizon: Vec3::new(0.66, 0.76, 0.88),
            fog_start: 120.0,
            fog_end: 260.0,
            cull_fogged: true,
        }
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
        let depth = |write: bool| wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(write),
            depth_compare: Some(if write { wgpu::CompareFunction::Greater } else { wgpu::CompareFunction::Always }),
            stencil: Default::default(),
            bias: Default::default(),
        };
        let pipeline = |shader: &shaders::Shader,
                        layouts: &[Option<&wgpu::BindGroupLayout>],
                        buffers: &[Option<wgpu::VertexBufferLayout>],
                        write_depth: bool| {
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
                primitive: wgpu::PrimitiveState { cull_mode: write_depth.then_some(wgpu::Face::Back), ..Default::default() },
                depth_stencil: Some(depth(write_depth)),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_main"),
                    compilation_options: Default::default(),
                    targets: &[Some(COLOR_FORMAT.into())],
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let vertex_layout = wgpu::VertexBufferLayout {
            array_stride: Vertex::SIZE,
            step_mode: wgpu::VertexStepMode::Vertex,
            attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Snorm8x4],
        };
        let sky = pipeline(&shaders::SKY, &[Some(&frame_layout)], &[], false);
        let terrain = pipeline(&shaders::TERRAIN, &[Some(&frame_layout), Some(&chunk_layout)], &[Some(vertex_layout)], true);
        let (chunk_buffer, chunk_bind) = Self::chunk_uniforms(d, &chunk_layout, 64);
        Self { sky, terrain, frame_buffer, frame_bind, chunk_layout, chunk_buffer, chunk_bind, look: Look::default(), brush: None }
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
        chunks: impl IntoIterator<Item = &'a ChunkMesh>,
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
        };
        gpu.queue.write_buffer(&self.frame_buffer, 0, bytemuck::bytes_of(&frame));

        let frustum = Frustum::new(view_proj);
        let mut stats = FrameStats::default();
        let mut draws = Vec::new();
        for chunk in chunks {
            let Some(mesh) = &chunk.mesh else { continue };
            let origin = (chunk.coord.origin() - camera.position).as_vec3();
            let far = origin + Vec3::splat(CHUNK_CELLS as f32);
            let nearest = Vec3::ZERO.clamp(origin, far);
            if (look.cull_fogged && nearest.length() > look.fog_end) || !frustum.intersects_box(origin, far) {
                stats.chunks_culled += 1;
                continue;
            }
            stats.chunks_drawn += 1;
            stats.triangles_drawn += u64::from(chunk.triangles());
            let w = chunk.coord.origin().rem_euclid(glam::DVec3::splat(SURFACE_PERIOD)).as_vec3();
            let draw = ChunkDraw { origin: [origin.x, origin.y, origin.z, chunk.coord.origin().y as f32], wrapped: [w.x, w.y, w.z, 0.0] };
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
        for (i, (_, slot)) in draws.iter().enumerate() {
            pass.set_bind_group(1, &self.chunk_bind, &[(i as u64 * CHUNK_DRAW_STRIDE) as u32]);
            pass.draw_indexed_indirect(pool.draw_buffer(), u64::from(*slot) * DRAW_ARGS_SIZE);
        }
        stats
    }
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
