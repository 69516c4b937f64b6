//! Marching Cubes: the generated case tables, the GPU passes that mesh a batch of chunks straight
//! into the draw pool, and the CPU reference mesher that produces the same mesh.

pub mod cpu;
pub mod gpu;
pub mod pool;
pub mod tables;

use glam::Vec3;

/// One mesh vertex as the GPU stores it: chunk-local position and a normal packed as snorm8x4.
/// 16 bytes; the renderer reads it as `Float32x3` + `Snorm8x4`.
#[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
#[repr(C)]
pub struct Vertex {
    pub position: [f32; 3],
    pub normal: u32,
}

impl Vertex {
    pub const SIZE: u64 = std::mem::size_of::<Self>() as u64;

    /// Packs the normal as `mc_emit.wgsl` does with `pack4x8snorm(vec4(normalize(n), 0))`
    /// (equal up to the rounding of the normalisation).
    pub fn new(position: Vec3, normal: Vec3) -> Self {
        let n = normal.try_normalize().unwrap_or(Vec3::Y);
        let q = |v: f32| ((0.5 + 127.0 * v.clamp(-1.0, 1.0)).floor() as i8) as u8 as u32;
        Self { position: position.to_array(), normal: q(n.x) | q(n.y) << 8 | q(n.z) << 16 }
    }

    pub fn position(&self) -> Vec3 {
        Vec3::from_array(self.position)
    }

    pub fn normal(&self) -> Vec3 {
        let c = |shift: u32| f32::from((self.normal >> shift) as u8 as i8).max(-127.0) / 127.0;
        Vec3::new(c(0), c(8), c(16))
    }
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
