//! Marching Cubes on the GPU against the CPU reference, and the properties the mesh must have:
//! closed and manifold, the right area and volume, seamless across chunks, deterministic, and
//! complete even for the worst-case field.

mod common;

use common::{assert_same_mesh, gpu, gpu_meshes};
use glam::{DVec3, Vec3};
use std::collections::HashMap;
use strata::density::params::DensityParams;
use strata::export::ExportMesh;
use strata::mesh::cpu::mesh_chunk;
use strata::mesh::pool::MeshPool;
use strata::mesh::{Mesh, Vertex};
use strata::world::build::{ChunkBuilder, DensitySource};
use strata::world::chunk::{CHUNK_CELLS, CHUNK_SAMPLES, ChunkCoord, SAMPLES_PER_CHUNK, sample_index};
use strata_core::rng::Xorshift;

/// Deterministic pseudo-random numbers in [-1, 1).
fn noise_field(seed: u64, smooth: bool) -> Vec<f32> {
    let mut rng = Xorshift::new(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let mut next = move || (rng.next_u64() >> 40) as f32 / (1u64 << 23) as f32 - 1.0;
    if !smooth {
        return (0..SAMPLES_PER_CHUNK).map(|_| next()).collect();
    }
    // A few random blobs: a field with large connected regions and curved surfaces.
    let blobs: Vec<(Vec3, f32)> = (0..6).map(|_| (Vec3::new(next(), next(), next()) * 20.0 + 16.0, 6.0 + 6.0 * next().abs())).collect();
    let n = CHUNK_SAMPLES;
    let mut f = vec![0.0; SAMPLES_PER_CHUNK as usize];
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                let p = Vec3::new(x as f32, y as f32, z as f32) - 1.0;
                f[sample_index(x, y, z)] = blobs.iter().map(|(c, r)| r - (p - *c).length()).fold(f32::MIN, f32::max);
            }
        }
    }
    f
}

#[test]
fn gpu_mesh_equals_cpu_mesh_for_random_fields_with_and_without_subgroups() {
    let fields: Vec<Vec<f32>> = (0..6).map(|i| noise_field(i + 1, i % 2 == 0)).collect();
    let coords: Vec<ChunkCoord> = (0..fields.len() as i32).map(|i| ChunkCoord::new(i, 0, 0)).collect();
    let samples: Vec<f32> = fields.concat();
    for gpu in common::gpus_with_and_without_subgroups() {
        let meshes = gpu_meshes(&gpu, &coords, DensitySource::Samples(&samples));
        for (i, (g, field)) in meshes.iter().zip(&fields).enumerate() {
            let c = mesh_chunk(field);
            assert!(c.triangle_count() > 100, "field {i} has a surface");
            assert_same_mesh(g, &c, 1e-4, &format!("random field {i}, subgroups: {}", gpu.has_subgroups()));
        }
    }
}

#[test]
fn gpu_mesh_equals_cpu_mesh_for_terrain_chunks() {
    let gpu = gpu();
    let params = DensityParams::terrain(11);
    let coords = [
        ChunkCoord::new(0, 0, 0),
        ChunkCoord::new(-1, 0, 2),
        ChunkCoord::new(3, 1, -2),
        ChunkCoord::new(2, -1, 5),
        ChunkCoord::new(-4, 0, -4),
    ];
    let mut pool = MeshPool::new(&gpu.device, 1 << 16, 1 << 16, 8);
    let mut builder = ChunkBuilder::new(&gpu, coords.len());
    let built = builder.build_blocking(&gpu, &mut pool, &coords, DensitySource::Generate(&params)).unwrap();
    let gpu_density: Vec<f32> =
        strata::gpu::readback::read_pod(&gpu, builder.density_buffer(), 0, coords.len() as u64 * u64::from(SAMPLES_PER_CHUNK)).unwrap();
    let meshes = common::read_back(&gpu, &pool, &built);
    let mut surfaced = 0;
    for (i, (coord, mesh)) in coords.iter().zip(&meshes).enumerate() {
        // Mesh the GPU's own samples on the CPU: the meshes must match exactly. (The density
        // itself agrees to rounding; tests/terrain.rs checks that.)
        let field = &gpu_density[i * SAMPLES_PER_CHUNK as usize..(i + 1) * SAMPLES_PER_CHUNK as usize];
        assert_same_mesh(mesh, &mesh_chunk(field), 1e-4, &format!("terrain chunk {coord:?}"));
        // And the whole CPU path agrees in size with the GPU path.
        let cpu = mesh_chunk(&params.chunk_field(*coord));
        let diff = cpu.triangle_count().abs_diff(mesh.triangle_count());
        assert!(diff <= 2, "chunk {coord:?}: CPU path {} vs GPU path {} triangles", cpu.triangle_count(), mesh.triangle_count());
        surfaced += usize::from(mesh.triangle_count() > 0);
    }
    assert!(surfaced >= 3, "the test chunks should mostly contain the surface");
}

/// An indexed mesh welded from chunks, with its edge use counts.
fn edge_uses(mesh: &ExportMesh) -> HashMap<(u32, u32), (u32, u32)> {
    // (undirected uses, directed uses in the canonical direction)
    let mut uses: HashMap<(u32, u32), (u32, u32)> = HashMap::new();
    for t in mesh.indices.chunks_exact(3) {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            let e = uses.entry((a.min(b), a.max(b))).or_default();
            e.0 += 1;
            e.1 += u32::from(a < b);
        }
    }
    uses
}

fn sphere_mesh(radius: f32, centre: Vec3) -> ExportMesh {
    let gpu = gpu();
    let params =
        DensityParams::parse(&format!("sphere:radius={radius},x={},y={},z={}", centre.x, centre.y, centre.z), 0).expect("a valid sphere");
    let coords: Vec<ChunkCoord> = ChunkCoord::all_in(glam::IVec3::splat(-1), glam::IVec3::ZERO).collect();
    let meshes = gpu_meshes(&gpu, &coords, DensitySource::Generate(&params));
    let chunks: Vec<(ChunkCoord, Mesh)> = coords.into_iter().zip(meshes).collect();
    assert!(chunks.iter().all(|(_, m)| m.triangle_count() > 0), "the sphere crosses all 8 chunks");
    ExportMesh::weld(&chunks)
}

#[test]
fn sphere_is_closed_manifold_with_the_right_area_volume_and_normals() {
    let (r, c) = (20.0f32, Vec3::new(0.31, 0.17, -0.23));
    let mesh = sphere_mesh(r, c);
    for ((a, b), (uses, forward)) in edge_uses(&mesh) {
        assert_eq!(uses, 2, "edge {a}-{b} is used by {uses} triangles: the surface has a crack or a fin");
        assert_eq!(forward, 1, "edge {a}-{b}: its two triangles are wound inconsistently");
    }
    let world = |i: u32| (mesh.origin + mesh.positions[i as usize].as_dvec3()) - c.as_dvec3();
    let (mut area, mut volume) = (0.0f64, 0.0f64);
    for t in mesh.indices.chunks_exact(3) {
        let (p0, p1, p2) = (world(t[0]), world(t[1]), world(t[2]));
        area += (p1 - p0).cross(p2 - p0).length() / 2.0;
        volume += p0.dot(p1.cross(p2)) / 6.0;
    }
    let r = f64::from(r);
    let (true_area, true_volume) = (4.0 * std::f64::consts::PI * r * r, 4.0 / 3.0 * std::f64::consts::PI * r * r * r);
    assert!((area / true_area - 1.0).abs() < 0.01, "area {area:.1} vs {true_area:.1}");
    assert!((volume / true_volume - 1.0).abs() < 0.01, "volume {volume:.1} vs {true_volume:.1} (negative: inside out)");
    let mut worst = 1.0f64;
    for (i, n) in mesh.normals.iter().enumerate() {
        let analytic = world(i as u32).normalize();
        worst = worst.min(analytic.dot(n.as_dvec3()));
    }
    assert!(worst > 0.98, "a vertex normal is {:.1}° off the analytic gradient", worst.acos().to_degrees());
}

/// The 8 chunks meeting at the corner `base + (1, 1, 1)` share faces whose vertices must coincide.
fn assert_seamless_corner(base: ChunkCoord) {
    let gpu = gpu();
    let params = DensityParams::terrain(5);
    let coords: Vec<ChunkCoord> = (0..8).map(|i| ChunkCoord(base.0 + glam::IVec3::new(i & 1, i >> 1 & 1, i >> 2 & 1))).collect();
    let meshes = gpu_meshes(&gpu, &coords, DensitySource::Generate(&params));
    let mut compared = 0;
    for (a, ma) in coords.iter().zip(&meshes) {
        for (b, mb) in coords.iter().zip(&meshes) {
            let d = b.0 - a.0;
            let Some(axis) = (0..3).find(|&k| d[k] == 1 && d.abs().element_sum() == 1) else { continue };
            let plane = b.origin()[axis];
            let (va, vb) = (common::on_plane(*a, ma, axis, plane), common::on_plane(*b, mb, axis, plane));
            assert_eq!(va, vb, "chunks {a:?} and {b:?} disagree on their shared face");
            compared += va.len();
        }
    }
    assert!(compared > 50, "the shared faces should cross the surface ({compared} vertices compared)");
}

#[test]
fn vertices_on_shared_faces_coincide_exactly() {
    assert_seamless_corner(ChunkCoord::new(0, 0, 0));
}

#[test]
fn chunks_a_million_voxels_out_are_seamless_too() {
    // x = 31 250 chunks = 1 000 000 voxels; the surface there sits in the rows around 0.
    assert_seamless_corner(ChunkCoord::new(31_250, 0, -3));
}

#[test]
fn an_exported_region_has_no_cracks_inside() {
    let gpu = gpu();
    let params = DensityParams::terrain(9);
    let coords: Vec<ChunkCoord> = ChunkCoord::all_in(glam::IVec3::splat(-1), glam::IVec3::ONE).collect();
    let meshes = gpu_meshes(&gpu, &coords, DensitySource::Generate(&params));
    let mesh = ExportMesh::weld(&coords.iter().copied().zip(meshes).collect::<Vec<_>>());
    let (lo, hi) = (DVec3::splat(-32.0), DVec3::splat(64.0));
    let mut boundary = 0;
    for ((a, b), (uses, _)) in edge_uses(&mesh) {
        let (pa, pb) = (mesh.origin + mesh.positions[a as usize].as_dvec3(), mesh.origin + mesh.positions[b as usize].as_dvec3());
        let on_outside = (0..3).any(|k| (pa[k] == lo[k] && pb[k] == lo[k]) || (pa[k] == hi[k] && pb[k] == hi[k]));
        if uses == 1 {
            assert!(on_outside, "open edge {pa:?}-{pb:?} inside the region: a crack between chunks");
            boundary += 1;
        } else {
            assert_eq!(uses, 2, "edge {pa:?}-{pb:?} used {uses} times");
        }
    }
    assert!(boundary > 0 && mesh.indices.len() > 30_000);
}

#[test]
fn the_worst_case_field_loses_no_triangle() {
    let gpu = gpu();
    let n = CHUNK_SAMPLES;
    let mut field = vec![0.0; SAMPLES_PER_CHUNK as usize];
    for z in 0..n {
        for y in 0..n {
            for x in 0..n {
                field[sample_index(x, y, z)] = if (x + y + z) % 2 == 0 { 1.0 } else { -1.0 };
            }
        }
    }
    let g = &gpu_meshes(
        &gpu,
        &[ChunkCoord::new(0, 0, 0), ChunkCoord::new(1, 0, 0)],
        DensitySource::Samples(&[field.clone(), field.clone()].concat()),
    );
    let c = mesh_chunk(&field);
    let cells = (CHUNK_CELLS * CHUNK_CELLS * CHUNK_CELLS) as usize;
    assert_eq!(c.triangle_count(), 4 * cells, "every cell of the checkerboard cuts off its 4 solid corners");
    let edges = 3 * (CHUNK_CELLS as usize) * (CHUNK_CELLS as usize + 1).pow(2);
    assert_eq!(c.vertices.len(), edges, "every grid edge crosses the surface");
    for m in g {
        assert_same_mesh(m, &c, 1e-4, "worst case");
    }
}

#[test]
fn two_runs_give_byte_identical_meshes() {
    let gpu = gpu();
    let params = DensityParams::terrain(3);
    let coords: Vec<ChunkCoord> = (0..12).map(|i| ChunkCoord::new(i % 4, i / 4 - 1, 1)).collect();
    let first = gpu_meshes(&gpu, &coords, DensitySource::Generate(&params));
    let second = gpu_meshes(&common::gpu(), &coords, DensitySource::Generate(&params));
    let bytes = |m: &[Mesh]| {
        m.iter()
            .flat_map(|m| {
                bytemuck::cast_slice::<Vertex, u8>(&m.vertices)
                    .iter()
                    .chain(bytemuck::cast_slice::<u32, u8>(&m.indices))
                    .copied()
                    .collect::<Vec<u8>>()
            })
            .collect::<Vec<u8>>()
    };
    assert!(first.iter().map(Mesh::triangle_count).sum::<usize>() > 1000);
    assert_eq!(bytes(&first), bytes(&second));
}

#[test]
fn the_gpu_writes_each_chunks_draw_arguments() {
    let gpu = gpu();
    let params = DensityParams::parse("sphere:radius=20,x=0.5,y=0.5,z=0.5", 0).unwrap();
    let coords = [ChunkCoord::new(0, 0, 0), ChunkCoord::new(-1, 0, 0), ChunkCoord::new(5, 5, 5)];
    let mut pool = MeshPool::new(&gpu.device, 16, 16, 1);
    let mut builder = ChunkBuilder::new(&gpu, 4);
    let built = builder.build_blocking(&gpu, &mut pool, &coords, DensitySource::Generate(&params)).unwrap();
    assert!(built[2].mesh.is_none(), "an all-air chunk takes no mesh memory");
    for chunk in &built[..2] {
        let a = chunk.mesh.as_ref().expect("the sphere crosses this chunk");
        let args = pool.read_draw_args(&gpu, a).unwrap();
        assert_eq!(args, [a.indices.len() as u32, 1, a.indices.start, a.vertices.start, 0]);
    }
    assert!(pool.bytes_reserved() > 16 * 16, "the pool grew from its tiny start to fit both meshes");
}

#[test]
fn the_mesh_benchmark_times_each_batch_and_meshes_what_the_cpu_meshes() {
    use strata::bench::{MeshBench, MeshBenchProgress};
    let gpu = common::gpu();
    let params = DensityParams::terrain(7);
    let start = std::time::Instant::now();
    let mut bench = MeshBench::new(&gpu, params, 4, 2, Box::new(move || start.elapsed().as_secs_f64() * 1e3));
    assert!(matches!(bench.step(&gpu), Ok(MeshBenchProgress::Running { done: 0, of: 3 })), "it does not wait for the GPU");
    let report = bench.run(&gpu).expect("runs");
    assert_eq!((report.batch, report.batches, report.chunk_cells), (4, 2, 32));
    assert!(report.ms_per_chunk > 0.0 && report.first_batch_ms > 0.0);
    assert!((report.cells_per_second * report.ms_per_chunk / 1e3 - 32768.0).abs() < 1e-6);
    let cpu: usize = bench.chunks().iter().map(|&c| mesh_chunk(&params.chunk_field(c)).triangle_count()).sum();
    assert!(cpu > 4 * 1000, "every chunk holds the surface ({cpu} triangles)");
    assert_eq!(report.triangles_per_chunk * 4.0, cpu as f64);
    assert!(matches!(bench.step(&gpu), Ok(MeshBenchProgress::Done(r)) if r == report), "it stays done");
}
