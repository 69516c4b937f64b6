//! Shared by the native tests: the lavapipe device, and meshing helpers.
#![allow(dead_code, reason = "each test binary uses a different subset")]

use glam::DVec3;
use std::collections::HashMap;
use strata::density::params::DensityParams;
use strata::edit::brush::{BrushMode, BrushShape};
use strata::edit::script::ScriptedStroke;
use strata::gpu::Gpu;
use strata::material::Material;
use strata::mesh::Mesh;
use strata::mesh::pool::MeshPool;
use strata::world::World;
use strata::world::build::{ChunkBuild, ChunkBuilder, ChunkMesh, DensitySource};
use strata::world::chunk::ChunkCoord;
use strata_core::rng::Xorshift;

/// The software adapter (lavapipe), chosen explicitly: a missing one fails loudly, never skips.
pub fn gpu() -> Gpu {
    match Gpu::headless(true) {
        Ok(g) => g,
        Err(e) => panic!("GPU tests need lavapipe (apt-get install mesa-vulkan-drivers): {e}"),
    }
}

/// Both of the mesher's scans: lavapipe with subgroup operations, and without them (the
/// fallback for devices that lack them); each asserted, so neither path goes untested.
pub fn gpus_with_and_without_subgroups() -> [Gpu; 2] {
    let with = gpu();
    assert!(with.has_subgroups(), "lavapipe offers subgroup operations");
    let without = Gpu::headless_with(true, strata::gpu::OPTIONAL_FEATURES - wgpu::Features::SUBGROUP).expect("lavapipe");
    assert!(!without.has_subgroups(), "a device asked for no subgroup operations has none");
    [with, without]
}

/// Meshes chunks on the GPU and reads every mesh back, in order (empty chunks give empty meshes).
pub fn gpu_meshes<C: Copy + Into<ChunkBuild>>(gpu: &Gpu, coords: &[C], source: DensitySource) -> Vec<Mesh> {
    let mut pool = MeshPool::new(&gpu.device, 1 << 16, 1 << 16, 16);
    let mut builder = ChunkBuilder::new(gpu, 16);
    let built = builder.build_blocking(gpu, &mut pool, coords, source).expect("batch builds");
    read_back(gpu, &pool, &built)
}

pub fn read_back(gpu: &Gpu, pool: &MeshPool, built: &[ChunkMesh]) -> Vec<Mesh> {
    built.iter().map(|c| c.mesh.as_ref().map(|a| pool.read_mesh(gpu, a).expect("mesh reads back")).unwrap_or_default()).collect()
}

/// Asserts two meshes are the same: vertices in the same order within `tol` (materials exact),
/// identical indices.
pub fn assert_same_mesh(gpu: &Mesh, cpu: &Mesh, tol: f32, what: &str) {
    assert_eq!(gpu.vertices.len(), cpu.vertices.len(), "{what}: vertex counts differ");
    assert_eq!(gpu.indices.len(), cpu.indices.len(), "{what}: index counts differ");
    for (i, (g, c)) in gpu.vertices.iter().zip(&cpu.vertices).enumerate() {
        let d = (g.position() - c.position()).abs().max_element();
        assert!(d <= tol, "{what}: vertex {i} at {:?} vs {:?}", g.position(), c.position());
        let n = (g.normal() - c.normal()).abs().max_element();
        assert!(n <= 0.02, "{what}: normal {i} {:?} vs {:?}", g.normal(), c.normal());
        assert_eq!(g.material(), c.material(), "{what}: material of vertex {i}");
        // One step of occlusion either way: the GPU rounds halves to even.
        let o = (g.occlusion() - c.occlusion()).abs();
        assert!(o <= 1.01 / strata::mesh::OCCLUSION_LEVELS as f32, "{what}: occlusion {i} {} vs {}", g.occlusion(), c.occlusion());
    }
    if let Some(i) = gpu.indices.iter().zip(&cpu.indices).position(|(a, b)| a != b) {
        panic!("{what}: index {i} differs: {} vs {}", gpu.indices[i], cpu.indices[i]);
    }
}

/// Every built full-detail chunk's mesh in a world, read back (empty chunks give empty meshes).
pub fn world_meshes(gpu: &Gpu, world: &World) -> HashMap<ChunkCoord, Mesh> {
    world
        .built()
        .filter(|c| c.key.level == 0)
        .map(|c| (c.key.coord, c.mesh.as_ref().map(|a| world.pool.read_mesh(gpu, a).expect("mesh reads back")).unwrap_or_default()))
        .collect()
}

/// World positions (as bits, sorted) of a chunk mesh's vertices on the plane `axis = value`.
pub fn on_plane(coord: ChunkCoord, mesh: &Mesh, axis: usize, value: f64) -> Vec<[u64; 3]> {
    let mut v: Vec<[u64; 3]> = mesh
        .vertices
        .iter()
        .map(|v| coord.origin() + v.position().as_dvec3())
        .filter(|p| p[axis] == value)
        .map(|p| p.to_array().map(f64::to_bits))
        .collect();
    v.sort();
    v
}

/// A point on the terrain surface above `(x, z)`.
pub fn surface(params: &DensityParams, x: f64, z: f64) -> DVec3 {
    let y = params.ground_level(x as f32, z as f32).expect("the terrain has a surface here");
    DVec3::new(x, f64::from(y), z)
}

/// Core's deterministic generator with the strokes property tests need, so they are reproducible.
pub struct Rng(pub Xorshift);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(Xorshift::new(seed))
    }

    pub fn next(&mut self) -> u64 {
        self.0.next_u64()
    }

    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        self.0.range(lo, hi)
    }

    /// A stroke of any mode and shape at `centre` (paint with any material): radius 2–12,
    /// strength 0.5–3, 1–3 steps.
    pub fn stroke(&mut self, centre: DVec3) -> ScriptedStroke {
        let mode = BrushMode::ALL[(self.next() % BrushMode::ALL.len() as u64) as usize];
        let shape = BrushShape::ALL[(self.next() % 2) as usize];
        let material = Material::ALL[(self.next() % Material::ALL.len() as u64) as usize];
        ScriptedStroke {
            mode,
            shape,
            centre: centre.to_array(),
            radius: self.range(2.0, 12.0) as f32,
            strength: self.range(0.5, 3.0) as f32,
            steps: 1 + (self.next() % 3) as u32,
            normal: None,
            material,
            falloff: 0.5,
        }
    }
}
