//! Picking: the terrain point under the cursor, read from the depth the frame has already drawn
//! (so it is exact for edited terrain too, and needs no CPU copy of any mesh). `pick.wgsl` copies
//! the 3×3 block of depth around the pixel after the frame, and it is mapped asynchronously; the
//! hit arrives a frame later with a normal from the neighbouring depths.

use super::{Camera, RenderTarget};
use crate::gpu::shaders::{Shader, shader_file};
use crate::gpu::{Gpu, PendingMap, compute_pipeline};
use glam::{DVec3, Vec3, Vec4};

/// Where the cursor ray meets the terrain.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    pub position: DVec3,
    /// Facing the camera.
    pub normal: Vec3,
}

pub const PICK: Shader = Shader { name: "pick", files: &[shader_file!("pick.wgsl")], constants: &[] };

/// `PickRegion` in `shaders/pick.wgsl`.
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct PickRegion {
    pub origin: [u32; 2],
    pub extent: [u32; 2],
}

/// Bytes of the 3×3 depths.
const DEPTH_BYTES: u64 = 9 * 4;

#[derive(Debug)]
struct Request {
    camera: Camera,
    size: [u32; 2],
    /// The first texel copied, and the block's width and height.
    origin: [u32; 2],
    extent: [u32; 2],
    pixel: [u32; 2],
}

#[derive(Debug)]
pub struct Picker {
    pipeline: wgpu::ComputePipeline,
    region: wgpu::Buffer,
    depths: wgpu::Buffer,
    staging: wgpu::Buffer,
    recorded: Option<Request>,
    pending: Option<(Request, PendingMap)>,
}

impl Picker {
    pub fn new(gpu: &Gpu) -> Self {
        use wgpu::BufferUsages as U;
        let buffer = |label, size, usage| {
            gpu.device.create_buffer(&wgpu::BufferDescriptor { label: Some(label), size, usage, mapped_at_creation: false })
        };
        Self {
            pipeline: compute_pipeline(&gpu.device, &PICK),
            region: buffer("pick region", std::mem::size_of::<PickRegion>() as u64, U::UNIFORM | U::COPY_DST),
            depths: buffer("pick depths", DEPTH_BYTES, U::STORAGE | U::COPY_SRC),
            staging: buffer("pick staging", DEPTH_BYTES, U::COPY_DST | U::MAP_READ),
            recorded: None,
            pending: None,
        }
    }

    /// Records a copy of the depth around `pixel` after the frame drawn into `target` with
    /// `camera`. Skipped (false) while the last pick is still on its way.
    pub fn request(
        &mut self,
        gpu: &Gpu,
        encoder: &mut wgpu::CommandEncoder,
        target: &RenderTarget,
        camera: &Camera,
        pixel: [u32; 2],
    ) -> bool {
        if self.pending.is_some() || self.recorded.is_some() {
            return false;
        }
        let size = [target.width, target.height];
        let pixel = [pixel[0].min(size[0] - 1), pixel[1].min(size[1] - 1)];
        let extent = [size[0].min(3), size[1].min(3)];
        let origin = [0, 1].map(|k| pixel[k].saturating_sub(1).min(size[k] - extent[k]));
        gpu.queue.write_buffer(&self.region, 0, bytemuck::bytes_of(&PickRegion { origin, extent }));
        let bind = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("pick"),
            layout: &self.pipeline.get_bind_group_layout(0),
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(&target.depth_view) },
                wgpu::BindGroupEntry { binding: 1, resource: self.region.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 2, resource: self.depths.as_entire_binding() },
            ],
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor { label: Some("pick"), timestamp_writes: None });
            pass.set_pipeline(&self.pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(1, 1, 1);
        }
        encoder.copy_buffer_to_buffer(&self.depths, 0, &self.staging, 0, DEPTH_BYTES);
        self.recorded = Some(Request { camera: *camera, size, origin, extent, pixel });
        true
    }

    /// Starts mapping the copy recorded by [`request`](Self::request) once it has been submitted.
    pub fn submitted(&mut self) {
        if let Some(r) = self.recorded.take() {
            let mapped = PendingMap::read(&self.staging, self.staging.size());
            self.pending = Some((r, mapped));
        }
    }

    /// The last pick's result once it has arrived: `Some(None)` when the cursor is on the sky.
    pub fn poll(&mut self) -> Option<Option<Hit>> {
        let ready = self.pending.as_ref()?.1.take()?;
        let (r, _) = self.pending.take()?;
        let hit = ready.ok().and_then(|()| {
            let depths: Option<Vec<f32>> =
                self.staging.get_mapped_range(..).ok().map(|view| bytemuck::pod_collect_to_vec::<u8, f32>(&view[..]));
            self.staging.unmap();
            hit_from(&r, &depths?)
        });
        Some(hit)
    }

    /// Whether a pick is recorded or on its way.
    pub fn is_busy(&self) -> bool {
        self.pending.is_some() || self.recorded.is_some()
    }
}

/// The point and normal under the request's pixel, from the copied depths (reverse-Z: 0 is sky).
fn hit_from(r: &Request, depths: &[f32]) -> Option<Hit> {
    let inverse = r.camera.view_proj(r.size[0] as f32 / r.size[1] as f32).inverse();
    let point = |x: u32, y: u32| -> Option<Vec3> {
        let (dx, dy) = (x.checked_sub(r.origin[0])?, y.checked_sub(r.origin[1])?);
        if dx >= r.extent[0] || dy >= r.extent[1] {
            return None;
        }
        let depth = *depths.get(dy as usize * 3 + dx as usize)?;
        if depth <= 0.0 || !depth.is_finite() {
            return None;
        }
        let ndc = Vec4::new((x as f32 + 0.5) / r.size[0] as f32 * 2.0 - 1.0, 1.0 - (y as f32 + 0.5) / r.size[1] as f32 * 2.0, depth, 1.0);
        let p = inverse * ndc;
        Some(p.truncate() / p.w)
    };
    let [x, y] = r.pixel;
    let centre = point(x, y)?;
    let side = |a: Option<Vec3>, b: Option<Vec3>| match (a, b) {
        (Some(a), Some(b)) => Some(b - a),
        (Some(a), None) => Some(centre - a),
        (None, Some(b)) => Some(b - centre),
        (None, None) => None,
    };
    let towards_camera = (-centre).normalize_or(Vec3::Y);
    let normal = match (
        side(x.checked_sub(1).and_then(|x| point(x, y)), point(x + 1, y)),
        side(y.checked_sub(1).and_then(|y| point(x, y)), point(x, y + 1)),
    ) {
        (Some(dx), Some(dy)) => dx.cross(dy).normalize_or(towards_camera),
        _ => towards_camera,
    };
    let normal = if normal.dot(towards_camera) < 0.0 { -normal } else { normal };
    Some(Hit { position: r.camera.position + centre.as_dvec3(), normal })
}
