//! Marching Cubes' data: the generated case tables, the vertex the GPU stores, and the CPU
//! reference mesher (the GPU passes that produce the same mesh are `strata::mesh::gpu`).

pub mod cpu;
pub mod tables;

use crate::material::{MATERIAL_BITS, Material};
use glam::Vec3;

/// One mesh vertex as the GPU stores it: chunk-local position, then a word of the normal as
/// three snorm8 bytes and a fourth byte holding the ground's material (its low
/// [`MATERIAL_BITS`]) and its occlusion (the rest). 16 bytes; the renderer reads `Float32x3` +
/// `Uint32` and unpacks.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: u32,
}

impl Vertex {
    pub const SIZE: u64 = std::mem::size_of::<Self>() as u64;

    /// Packs the normal as `mc_emit.wgsl` does with `pack4x8snorm` (equal up to the rounding
    /// of the normalisation), with the material and the occlusion (0..=1) in the fourth byte.
    pub fn new(position: Vec3, normal: Vec3, material: Material, occlusion: f32) -> Self {
        let n = normal.try_normalize().unwrap_or(Vec3::Y);
        let q = |v: f32| ((0.5 + 127.0 * v.clamp(-1.0, 1.0)).floor() as i8) as u8 as u32;
        let occlusion = (occlusion.clamp(0.0, 1.0) * OCCLUSION_LEVELS as f32).round() as u32;
        let fourth = material as u32 | occlusion << MATERIAL_BITS;
        Self { position: position.to_array(), normal: q(n.x) | q(n.y) << 8 | q(n.z) << 16 | fourth << 24 }
    }

    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }

    pub fn normal(&self) -> Vec3 {
        let c = |shift: u32| f32::from((self.normal >> shift) as u8 as i8).max(-127.0) / 127.0;
        Vec3::new(c(0), c(8), c(16))
    }

    /// The material of the ground at this vertex (`Auto`: chosen by slope and height).
    pub fn material(&self) -> Material {
        Material::from_id(self.normal >> 24 & ((1 << MATERIAL_BITS) - 1))
    }

    /// How enclosed the ground is here, 0..=1: 0.5 on a plane, more in a crease, less on a
    /// ridge (from the density's curvature).
    pub fn occlusion(&self) -> f32 {
        (self.normal >> (24 + MATERIAL_BITS)) as f32 / OCCLUSION_LEVELS as f32
    }
}

/// A vertex lies on its edge at a multiple of `1 / VERTEX_STEPS` of the edge: then its chunk-local
/// position is exact, and a vertex on a seam has the same world position in the finer chunk's
/// frame as in the coarser one's, bit for bit (the offset is below 2⁻¹⁶ of a cell).
pub const VERTEX_STEPS: f32 = 65536.0;

/// Steps of a vertex's occlusion (the bits the fourth byte has left).
pub const OCCLUSION_LEVELS: u32 = (1 << (8 - MATERIAL_BITS)) - 1;
/// Occlusion per unit of curvature (the density's Laplacian over its gradient's length, about
/// one over the radius of the crease in voxels), around 0.5 for flat ground.
pub const OCCLUSION_SCALE: f32 = 1.5;

/// A vertex's occlusion from the density's Laplacian and gradient length there (as `mc_emit`).
pub fn occlusion(laplacian: f32, gradient_length: f32) -> f32 {
    (0.5 + OCCLUSION_SCALE * laplacian / gradient_length.max(1e-3)).clamp(0.0, 1.0)
}

/// An indexed triangle mesh in chunk-local coordinates.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
}

impl Mesh {
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}
