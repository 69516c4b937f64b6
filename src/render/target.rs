//! The offscreen colour and depth textures a frame is rendered into, and their readback.

use crate::gpu::{Gpu, GpuError, PendingMap};

pub const COLOR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

pub struct RenderTarget {
    pub color: wgpu::Texture,
    pub color_view: wgpu::TextureView,
    /// The same texels viewed as plain `Rgba8Unorm`: egui samples its textures as gamma-encoded
    /// values, which is what the sRGB bytes are.
    pub display_view: wgpu::TextureView,
    /// Depth (reverse-Z: 0 is the far plane); picking copies texels out of it.
    pub depth: wgpu::Texture,
    pub depth_view: wgpu::TextureView,
    pub width: u32,
    pub height: u32,
}

impl RenderTarget {
    pub fn new(gpu: &Gpu, width: u32, height: u32) -> Self {
        let (width, height) = (width.max(1), height.max(1));
        let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let texture = |label, format, usage, view_formats: &[wgpu::TextureFormat]| {
            gpu.device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats,
            })
        };
        use wgpu::TextureUsages as T;
        let display_format = wgpu::TextureFormat::Rgba8Unorm;
        let color = texture("frame colour", COLOR_FORMAT, T::RENDER_ATTACHMENT | T::TEXTURE_BINDING | T::COPY_SRC, &[display_format]);
        let depth = texture("frame depth", DEPTH_FORMAT, T::RENDER_ATTACHMENT | T::TEXTURE_BINDING, &[]);
        Self {
            display_view: color.create_view(&wgpu::TextureViewDescriptor { format: Some(display_format), ..Default::default() }),
            color_view: color.create_view(&Default::default()),
            depth_view: depth.create_view(&Default::default()),
            depth,
            color,
            width,
            height,
        }
    }

    pub fn aspect(&self) -> f32 {
        self.width as f32 / self.height as f32
    }

    /// Starts copying the colour texture out; the capture lands without blocking a frame.
    pub fn capture(&self, gpu: &Gpu) -> Capture {
        let row = self.width * 4;
        let padded = row.next_multiple_of(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT);
        let size = u64::from(padded) * u64::from(self.height);
        let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame readback"),
            size,
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = gpu.device.create_command_encoder(&Default::default());
        encoder.copy_texture_to_buffer(
            self.color.as_image_copy(),
            wgpu::TexelCopyBufferInfo {
                buffer: &staging,
                layout: wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(padded), rows_per_image: None },
            },
            self.color.size(),
        );
        gpu.queue.submit([encoder.finish()]);
        let mapped = PendingMap::read(&staging, size);
        Capture { staging, mapped, width: self.width, height: self.height, padded }
    }

    /// Reads the colour texture back as tightly packed RGBA8 (sRGB) rows, waiting for it.
    #[cfg(not(target_arch = "wasm32"))]
    pub fn read_rgba(&self, gpu: &Gpu) -> Result<Vec<u8>, GpuError> {
        let capture = self.capture(gpu);
        gpu.finish()?;
        capture.poll().unwrap_or_else(|| Err(GpuError::Readback("the frame did not land after the GPU finished".into())))
    }
}

/// A frame on its way back from the GPU.
pub struct Capture {
    staging: wgpu::Buffer,
    mapped: PendingMap,
    pub width: u32,
    pub height: u32,
    padded: u32,
}

impl Capture {
    /// The frame as tightly packed RGBA8 (sRGB) rows, once it has landed.
    pub fn poll(&self) -> Option<Result<Vec<u8>, GpuError>> {
        let landed = self.mapped.take()?;
        Some(landed.and_then(|()| {
            let row = self.width as usize * 4;
            let view = self.staging.get_mapped_range(..).map_err(|e| GpuError::Readback(e.to_string()))?;
            let rgba = view.chunks(self.padded as usize).flat_map(|r| &r[..row]).copied().collect();
            drop(view);
            self.staging.unmap();
            Ok(rgba)
        }))
    }
}
