//! Benchmarks: commands that print figures measured in one run, so ratios are honest on a noisy
//! shared machine. Steady-state figures are medians over batches; pipeline creation is separate.

mod edit;
mod flight;
mod mesh;
mod serve;
mod walk;
mod world;

use crate::cli::{BenchArgs, CliError};
use strata::density::params::DensityParams;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Benchmark {
    /// Generate and mesh batches of terrain chunks: GPU vs CPU reference vs fast-surface-nets.
    Mesh,
    /// Fly over the terrain at a fixed speed: frame times, stalls, chunks per crossing, memory.
    Flight,
    /// Sculpt at a corner of 8 chunks: stroke-to-visible latency, and frame time while dragging.
    Edit,
    /// Save and open worlds of 100 and 1000 edited chunks; frame times while autosaving.
    World,
    /// Walk over the terrain, digging ahead now and then: frame times and the walker's step.
    Walk,
    /// Headless clients sculpting through a real `strata serve`: strokes a second, latency, bytes, memory.
    Serve,
}

pub fn run(density: &DensityParams, args: &BenchArgs) -> Result<(), CliError> {
    match args.what {
        Benchmark::Mesh => mesh::run(density, args),
        Benchmark::Flight => flight::run(density, args),
        Benchmark::Edit => edit::run(density, args),
        Benchmark::World => world::run(density, args),
        Benchmark::Walk => walk::run(density, args),
        Benchmark::Serve => serve::run(density, args),
    }
}

pub use strata::bench::median;

/// The value below which `q` (0..1) of the sample lies (nearest rank).
pub fn percentile(values: &[f64], q: f64) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        return f64::NAN;
    }
    let rank = ((q * v.len() as f64).ceil() as usize).clamp(1, v.len());
    v[rank - 1]
}

#[cfg(test)]
mod tests {
    #[test]
    fn median_and_percentile() {
        assert_eq!(super::median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(super::median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert_eq!(super::percentile(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0], 0.9), 9.0);
    }
}
