//! Copying GPU buffers and textures back to the CPU (native, blocking: tests, exports, renders).

#![cfg(not(target_arch = "wasm32"))]

use super::{Gpu, GpuError};

/// Reads `size` bytes at `offset` of a buffer that has `COPY_SRC`.
pub fn read_buffer(gpu: &Gpu, buffer: &wgpu::Buffer, offset: u64, size: u64) -> Result<Vec<u8>, GpuError> {
    if size == 0 {
        return Ok(Vec::new());
    }
    let staging = gpu.device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("readback staging"),
        size,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    encoder.copy_buffer_to_buffer(buffer, offset, &staging, 0, size);
    gpu.queue.submit([encoder.finish()]);
    map_and_copy(gpu, &staging)
}

/// Maps a `MAP_READ` buffer, waits, and copies its contents out.
pub fn map_and_copy(gpu: &Gpu, staging: &wgpu::Buffer) -> Result<Vec<u8>, GpuError> {
    let (tx, rx) = std::sync::mpsc::channel();
    staging.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    gpu.finish()?;
    rx.recv().map_err(|e| GpuError::Readback(e.to_string()))?.map_err(|e| GpuError::Readback(e.to_string()))?;
    let bytes = staging.get_mapped_range(..).map_err(|e| GpuError::Readback(e.to_string()))?.to_vec();
    staging.unmap();
    Ok(bytes)
}

/// Reads a buffer of plain values.
pub fn read_pod<T: bytemuck::Pod>(gpu: &Gpu, buffer: &wgpu::Buffer, first: u64, count: u64) -> Result<Vec<T>, GpuError> {
    let size = std::mem::size_of::<T>() as u64;
    let bytes = read_buffer(gpu, buffer, first * size, count * size)?;
    Ok(bytemuck::pod_collect_to_vec(&bytes))
}
