//! The CPU reference mesher: the same algorithm as the GPU passes (`mc_count.wgsl`,
//! `mc_emit.wgsl`), in the same order, so its output is the GPU's output.
//!
//! Each grid point owns the (up to three) edges that start at it along +x, +y, +z; an edge whose
//! ends differ in sign gets one vertex, shared by every triangle of the chunk that uses it. Points
//! are visited column by column (the GPU's unit: x, then z, each column bottom to top), so vertex
//! and index offsets are an exclusive prefix sum of the per-point counts in that order, exactly
//! what the GPU scan computes.

use super::tables::{edge_start, triangle_table};
use super::{Mesh, VERTEX_STEPS, Vertex, occlusion};
use crate::material::material_of;
use crate::world::chunk::{self, CHUNK_CELLS, CHUNK_POINTS, POINTS_PER_CHUNK, sample_index};
use glam::{IVec3, Vec3, Vec4};

/// A chunk's samples and the faces where its neighbour is one level coarser.
#[derive(Clone, Copy)]
struct Grid<'a> {
    field: &'a [f32],
    seams: u32,
}

/// The grid point standing in for `p` (see [`chunk::seam_point`]).
fn seam_point(seams: u32, p: [i32; 3]) -> [i32; 3] {
    chunk::seam_point(seams, IVec3::from_array(p)).to_array()
}

/// Density at local grid point `p` (the apron makes `-1..=CHUNK_POINTS` valid).
fn at(grid: Grid, x: i32, y: i32, z: i32) -> f32 {
    let [x, y, z] = seam_point(grid.seams, [x, y, z]);
    grid.field[sample_index((x + 1) as u32, (y + 1) as u32, (z + 1) as u32)]
}

fn solid(d: f32) -> bool {
    d > 0.0
}

/// Bits 0..3: which of the point's +x, +y, +z edges cross the surface.
fn edge_mask(field: Grid, p: [i32; 3]) -> u32 {
    let inside = solid(at(field, p[0], p[1], p[2]));
    let mut mask = 0;
    for axis in 0..3 {
        let mut q = p;
        q[axis] += 1;
        if p[axis] < CHUNK_CELLS as i32 && solid(at(field, q[0], q[1], q[2])) != inside {
            mask |= 1 << axis;
        }
    }
    mask
}

fn cell_case(field: Grid, p: [i32; 3]) -> usize {
    if p.iter().any(|&c| c >= CHUNK_CELLS as i32) {
        return 0;
    }
    (0..8).fold(0, |case, c| {
        let d = at(field, p[0] + (c & 1), p[1] + (c >> 1 & 1), p[2] + (c >> 2 & 1));
        case | usize::from(solid(d)) << c
    })
}

/// The density's gradient (xyz) and Laplacian (w) at `p`, by central differences.
fn derivatives(field: Grid, p: [i32; 3]) -> Vec4 {
    let [x, y, z] = p;
    let (x0, x1) = (at(field, x - 1, y, z), at(field, x + 1, y, z));
    let (y0, y1) = (at(field, x, y - 1, z), at(field, x, y + 1, z));
    let (z0, z1) = (at(field, x, y, z - 1), at(field, x, y, z + 1));
    let sum = (x0 + x1) + (y0 + y1) + (z0 + z1);
    Vec4::new((x1 - x0) * 0.5, (y1 - y0) * 0.5, (z1 - z0) * 0.5, sum - 6.0 * at(field, x, y, z))
}

/// The vertex on `axis`'s edge out of point `p`: interpolated position, normal from the
/// gradient, the solid end's material, occlusion from the curvature (in voxels: `spacing` is
/// the voxels per cell).
fn edge_vertex(field: Grid, p: [i32; 3], axis: usize, spacing: f32) -> Vertex {
    let mut q = p;
    q[axis] += 1;
    let (d0, d1) = (at(field, p[0], p[1], p[2]), at(field, q[0], q[1], q[2]));
    let t = ((d0 / (d0 - d1)) * VERTEX_STEPS + 0.5).floor() / VERTEX_STEPS;
    // On a seam both ends may have folded onto the coarser lattice.
    let (a, b) = (seam_point(field.seams, p), seam_point(field.seams, q));
    let va = Vec3::new(a[0] as f32, a[1] as f32, a[2] as f32);
    let pos = va + t * (Vec3::new(b[0] as f32, b[1] as f32, b[2] as f32) - va);
    let g0 = derivatives(field, a);
    let g = g0 + (derivatives(field, b) - g0) * t;
    let material = material_of(if solid(d0) { d0 } else { d1 });
    Vertex::new(pos, -g.truncate(), material, occlusion(g.w / spacing, g.truncate().length()))
}

fn point_index(p: [i32; 3]) -> usize {
    chunk::point_index(p[0] as u32, p[1] as u32, p[2] as u32)
}

/// Meshes one level-0 chunk's density samples (`SAMPLES_PER_CHUNK` of them, apron included)
/// with no seams.
pub fn mesh_chunk(field: &[f32]) -> Mesh {
    mesh_chunk_at(field, 0, 0)
}

/// Meshes a chunk of `level` whose faces in `seams` border a chunk one level coarser.
pub fn mesh_chunk_at(field: &[f32], level: u32, seams: u32) -> Mesh {
    let field = Grid { field, seams };
    let spacing = (1u32 << level) as f32;
    let n = CHUNK_POINTS as i32;
    let points = || (0..n).flat_map(move |z| (0..n).flat_map(move |x| (0..n).map(move |y| [x, y, z])));
    // Pass 1 (mc_count): per-point vertex and index counts, prefix-summed.
    let mut vertex_base = vec![0; POINTS_PER_CHUNK as usize];
    let (mut vertices, mut indices) = (0u32, 0u32);
    for p in points() {
        vertex_base[point_index(p)] = vertices;
        vertices += edge_mask(field, p).count_ones();
        indices += 3 * triangle_table()[cell_case(field, p)].len() as u32;
    }
    // Pass 2 (mc_emit): vertices of each point's edges, then its cell's triangles.
    let mut mesh = Mesh { vertices: Vec::with_capacity(vertices as usize), indices: Vec::with_capacity(indices as usize) };
    let index_of = |p: [i32; 3], e: u32| {
        let (axis, s) = edge_start(e);
        let owner = [p[0] + s[0] as i32, p[1] + s[1] as i32, p[2] + s[2] as i32];
        vertex_base[point_index(owner)] + (edge_mask(field, owner) & ((1 << axis) - 1)).count_ones()
    };
    for p in points() {
        let mask = edge_mask(field, p);
        for axis in 0..3 {
            if mask >> axis & 1 == 1 {
                mesh.vertices.push(edge_vertex(field, p, axis, spacing));
            }
        }
        for tri in &triangle_table()[cell_case(field, p)] {
            mesh.indices.extend(tri.iter().map(|&e| index_of(p, e)));
        }
    }
    mesh
}
