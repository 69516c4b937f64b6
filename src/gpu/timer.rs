//! GPU pass timing with timestamp queries, where the adapter has them (benchmarks only).

use super::Gpu;

/// Begin/end timestamps for a fixed list of named passes.
pub struct PassTimer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    names: &'static [&'static str],
}

impl PassTimer {
    /// `None` where the device has no timestamp queries.
    pub fn new(gpu: &Gpu, names: &'static [&'static str]) -> Option<Self> {
        if !gpu.has_timestamps() {
            return None;
        }
        let count = 2 * names.len() as u32;
        Some(Self {
            queries: gpu.device.create_query_set(&wgpu::QuerySetDescriptor {
                label: Some("pass timer"),
                ty: wgpu::QueryType::Timestamp,
                count,
            }),
            resolve: gpu.device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("pass timer resolve"),
                size: u64::from(count) * 8,
                usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            }),
            names,
        })
    }

    /// The timestamp writes for pass `name`, to put in its pass descriptor.
    pub fn writes(&self, name: &str) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let i = self.names.iter().position(|n| *n == name)? as u32;
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * i),
            end_of_pass_write_index: Some(2 * i + 1),
        })
    }

    /// Records the resolve; call after the last timed pass.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        encoder.resolve_query_set(&self.queries, 0..2 * self.names.len() as u32, &self.resolve, 0);
    }

    /// Milliseconds per pass, in the order of `names` (native; blocks).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn read_ms(&self, gpu: &Gpu) -> Result<Vec<(&'static str, f64)>, super::GpuError> {
        let ticks: Vec<u64> = super::readback::read_pod(gpu, &self.resolve, 0, 2 * self.names.len() as u64)?;
        let period = f64::from(gpu.queue.get_timestamp_period()) / 1e6;
        Ok(self.names.iter().enumerate().map(|(i, n)| (*n, ticks[2 * i + 1].saturating_sub(ticks[2 * i]) as f64 * period)).collect())
    }
}
