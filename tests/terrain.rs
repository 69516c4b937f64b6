//! The GPU density pass evaluates the same function as the CPU reference.

mod common;

use strata::density::params::DensityParams;
use strata::mesh::pool::MeshPool;
use strata::world::build::{ChunkBuilder, DensitySource};
use strata::world::chunk::{ALL_SEAMS, CHUNK_SAMPLES, ChunkBuild, ChunkCoord, ChunkKey, SAMPLES_PER_CHUNK, sample_index};

fn compare(spec: &str, coords: &[impl Copy + Into<ChunkBuild> + std::fmt::Debug]) {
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
fn gpu_coarse_terrain_with_and_without_seams_equals_the_cpu_reference() {
    // Levels 3 to 6 sum fewer octaves than the finest, and a seam sample takes its coarser
    // neighbour's count: every level from 1 up, seamed on all sides and not.
    let builds: Vec<ChunkBuild> = (1..=6)
        .flat_map(|level| {
            [(ChunkCoord::new(1, 0, -2), ALL_SEAMS), (ChunkCoord::new(0, 0, 0), 0)]
                .map(|(coord, seams)| ChunkBuild { key: ChunkKey { level, coord }, seams })
        })
        .collect();
    compare("terrain", &builds);
}

#[test]
fn gpu_preset_densities_equal_the_cpu_reference() {
    for spec in ["sphere:radius=20", "torus:major=20,minor=6", "gyroid:period=20,thickness=0.4", "plane:height=3"] {
        compare(spec, &[ChunkCoord::new(0, 0, 0), ChunkCoord::new(-1, -1, 0)]);
    }
}

#[test]
fn terrain_far_from_the_origin_is_still_exact() {
    // 10⁶ and the world limit, 10⁷ (312 500 chunks).
    compare("terrain", &[ChunkCoord::new(31_250, 0, 0), ChunkCoord::new(-31_250, 1, 31_250), ChunkCoord::new(312_499, 0, -312_499)]);
}

/// The surface of the 6 × 6 chunk columns from `corner` (x and z in chunks), the chunks the
/// ground crosses: triangles per chunk that has any, and roughness, the mean |second
/// difference| of the density along x at samples within two voxels of the surface.
fn surface_statistics(params: &DensityParams, corner: (i32, i32)) -> (f64, f64) {
    let (mut triangles, mut meshed, mut roughness, mut near) = (0usize, 0usize, 0.0f64, 0usize);
    for cz in corner.1..corner.1 + 6 {
        for cx in corner.0..corner.0 + 6 {
            for cy in -2..=2 {
                let field = params.chunk_field(ChunkCoord::new(cx, cy, cz));
                let mesh = strata::mesh::cpu::mesh_chunk(&field);
                if !mesh.indices.is_empty() {
                    triangles += mesh.indices.len() / 3;
                    meshed += 1;
                }
                let s = CHUNK_SAMPLES;
                for z in 0..s {
                    for y in 0..s {
                        for x in 1..s - 1 {
                            let d = |x: u32| f64::from(field[sample_index(x, y, z)]);
                            if d(x).abs() < 2.0 {
                                roughness += (d(x + 1) - 2.0 * d(x) + d(x - 1)).abs();
                                near += 1;
                            }
                        }
                    }
                }
            }
        }
    }
    (triangles as f64 / meshed.max(1) as f64, roughness / near.max(1) as f64)
}

#[test]
fn the_terrain_at_the_world_limit_has_the_detail_it_has_at_the_origin() {
    // With f32 products of position and frequency, the finest octave's input steps by about a
    // quarter of a cell at 10⁷: the surface facets and its roughness jumps.
    let params = DensityParams::terrain(7);
    let far = (312_400, -312_400);
    let home: Vec<(f64, f64)> = [(0, 0), (-40, 25), (60, -70)].iter().map(|&c| surface_statistics(&params, c)).collect();
    let (far_triangles, far_roughness) = surface_statistics(&params, far);
    let (lo_t, hi_t) = home.iter().fold((f64::MAX, 0.0f64), |(lo, hi), h| (lo.min(h.0), hi.max(h.0)));
    let (lo_r, hi_r) = home.iter().fold((f64::MAX, 0.0f64), |(lo, hi), h| (lo.min(h.1), hi.max(h.1)));
    eprintln!("near the origin {home:?}; at 10⁷ ({far_triangles:.0}, {far_roughness:.4})");
    assert!(
        far_roughness >= lo_r * 0.95 && far_roughness <= hi_r * 1.05,
        "roughness {far_roughness:.4} vs {lo_r:.4}..{hi_r:.4} near the origin"
    );
    assert!(far_triangles >= lo_t * 0.9 && far_triangles <= hi_t * 1.1, "triangles per chunk {far_triangles:.0} vs {lo_t:.0}..{hi_t:.0}");
}
