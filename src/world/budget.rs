//! How much a world builds: its fixed GPU memory (the density cache and the batch buffers, by
//! [`GpuMemory`] preset, chosen to fit the device's limits) and the [`BuildBudget`] of chunks a
//! frame's batch may take.

use crate::edit::CHUNK_BYTES;
use strata_core::mesh::Vertex;

/// The most chunks one batch may hold.
pub const BATCH_CHUNKS: usize = 64;
/// The most chunks a batch takes while no terrain is drawn yet: a software GPU generates a
/// chunk in about 20 ms, so a full batch would keep the first terrain off the screen for over a
/// second.
pub const FIRST_BATCH: usize = 8;

/// The mesh pool's first vertex and index capacity (it grows up to the device's limits).
pub const POOL_VERTICES: u32 = 1 << 20;
pub const POOL_INDICES: u32 = 1 << 22;

/// How much GPU memory a world's fixed buffers take: the density cache and the batch buffers
/// (the mesh pool grows with what is resident). Several instances on one page each take theirs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum GpuMemory {
    /// A 64-chunk batch and 320 cache slots: about 100 MiB, the quickest to fill a ring.
    #[default]
    Normal,
    /// A 16-chunk batch and the smallest cache: about 38 MiB.
    Small,
}

impl GpuMemory {
    pub fn batch_chunks(self) -> usize {
        match self {
            Self::Normal => BATCH_CHUNKS,
            Self::Small => 16,
        }
    }

    pub fn cache_slots(self) -> u32 {
        match self {
            Self::Normal => strata_core::edit::cache::CACHE_SLOTS,
            Self::Small => crate::edit::MIN_CACHE_SLOTS,
        }
    }

    /// The largest buffer its world binds from the start (bytes): the density cache, the
    /// batch's density or the mesh pool's first buffers.
    pub fn largest_buffer(self) -> u64 {
        let pool = (u64::from(POOL_VERTICES) * Vertex::SIZE).max(u64::from(POOL_INDICES) * 4);
        (u64::from(self.cache_slots()) * CHUNK_BYTES).max(self.batch_chunks() as u64 * CHUNK_BYTES).max(pool)
    }

    /// `memory=auto`: the quickest preset whose buffers a device with these limits can bind
    /// (the smallest where none fits: [`shortfall`](Self::shortfall) says so).
    pub fn fitting(limits: &wgpu::Limits) -> Self {
        let room = crate::gpu::binding_room(limits);
        [Self::Normal, Self::Small].into_iter().find(|m| m.largest_buffer() <= room).unwrap_or(Self::Small)
    }

    /// Why a device with these limits cannot run a world, in one sentence (`None`: it can).
    /// Strata needs WebGPU's default limits, which every browser grants, but for memory, where
    /// the small preset's buffers are enough; native adapters may offer less.
    pub fn shortfall(limits: &wgpu::Limits) -> Option<String> {
        let least = Self::Small.largest_buffer();
        let needed = wgpu::Limits { max_storage_buffer_binding_size: least, max_buffer_size: least, ..wgpu::Limits::default() };
        let mut first = None;
        needed.check_limits_with_fail_fn(limits, true, |name, need, has| first = Some((name, need, has)));
        first.map(|(name, need, has)| {
            let amount = |v: u64| if name.ends_with("size") && v >= 1 << 20 { format!("{} MiB", v >> 20) } else { v.to_string() };
            format!(
                "this GPU's {name} is {}, below the {} Strata needs, so Strata cannot run on it; try another GPU or browser",
                amount(has),
                amount(need)
            )
        })
    }
}

/// How many chunks a batch takes: grows while frames are quick, halves when one is slow, so that
/// generation adds at most `headroom` to the quickest recent frame and never stalls one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuildBudget {
    pub chunks: usize,
    pub max_chunks: usize,
    /// How much longer than the quickest recent frame a frame may take (1.3: 30 % more).
    pub headroom: f32,
    /// Frames quicker than this never shrink the budget (ms).
    pub floor_ms: f32,
    /// The quickest recent frame time, slowly forgotten (ms).
    quickest_ms: f32,
}

impl Default for BuildBudget {
    fn default() -> Self {
        Self { chunks: 4, max_chunks: 32, headroom: 1.3, floor_ms: 20.0, quickest_ms: f32::INFINITY }
    }
}

impl BuildBudget {
    /// Adapts to the last frame's time.
    pub fn adapt(&mut self, last_frame_ms: f32) {
        self.quickest_ms = last_frame_ms.min(self.quickest_ms * 1.005);
        let target = (self.quickest_ms * self.headroom).max(self.floor_ms);
        if last_frame_ms > target {
            self.chunks = (self.chunks / 2).max(1);
        } else if last_frame_ms < target * 0.9 {
            self.chunks = (self.chunks + 1).min(self.max_chunks);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::BuildBudget;

    #[test]
    fn the_budget_grows_on_quick_frames_and_halves_on_slow_ones() {
        let mut b = BuildBudget::default();
        for _ in 0..10 {
            b.adapt(10.0);
        }
        assert_eq!(b.chunks, 14);
        b.adapt(40.0);
        assert_eq!(b.chunks, 7);
        // A slow machine whose frames all take 90 ms still generates: the target follows it.
        let mut slow = BuildBudget::default();
        for _ in 0..10 {
            slow.adapt(90.0);
        }
        assert!(slow.chunks > 4);
    }
}
