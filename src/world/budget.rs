//! How much a world builds: its fixed GPU memory (the density cache and the batch buffers, by
//! [`GpuMemory`] preset) and the [`BuildBudget`] of chunks a frame's batch may take.

/// The most chunks one batch may hold.
pub const BATCH_CHUNKS: usize = 64;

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
