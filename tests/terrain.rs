//! The GPU density pass evaluates the same function as the CPU reference.

mod common;

use strata::density::params::DensityParams;
use strata::mesh::pool::MeshPool;
use strata::world::build::{ChunkBuilder, DensitySource};
use strata::world::chunk::{ChunkCoord, SAMPLES_PER_CHUNK};

fn compare(spec: &str, coords: &[ChunkCoord]) {
    let gpu = common::gpu();
    let params = DensityParams::parse(spec, 21).expect("a valid spec");
    let mut pool = MeshPool::new(&gpu.device, 1 << 16, 1 << 16, 8);
    let mut builder = ChunkBuilder::new(&gpu, coords.len());
    builder.build_blocking(&gpu, &mut pool, coords, DensitySource::Generate(&params)).expect("the batch builds");
    let n = SAMPLES_PER_CHUNK as usize;
    let got: Vec<f32> =
        strata::gpu::readback::read_pod(&gpu, builder.density_buffer(), 0, (coords.len() * n) as u64).expect("density reads back");
    for (i, coord) in coords.iter().enumerate() {
        let want = params.chunk_field(*coord);
        for (k, (g, w)) in got[i * n..(i + 1) * n].iter().zip(&want).enumerate() {
            let tol = 2e-4 * w.abs().max(1.0);
            assert!((g - w).abs() <= tol, "{spec} chunk {coord:?} sample {k}: GPU {g} vs CPU {w}");
        }
    }
}

#[test]
fn gpu_terrain_density_equals_the_cpu_reference() {
    compare("terrain", &[ChunkCoord::new(0, 0, 0), ChunkCoord::new(-3, -1, 7), ChunkCoord::new(12, 2, -9)]);
}

#[test]
fn gpu_preset_densities_equal_the_cpu_reference() {
    for spec in ["sphere:radius=20", "torus:major=20,minor=6", "gyroid:period=20,thickness=0.4", "plane:height=3"] {
        compare(spec, &[ChunkCoord::new(0, 0, 0), ChunkCoord::new(-1, -1, 0)]);
    }
}

#[test]
fn terrain_far_from_the_origin_is_still_exact() {
    compare("terrain", &[ChunkCoord::new(31_250, 0, 0), ChunkCoord::new(-31_250, 1, 31_250)]);
}
