//! Exporting meshes: chunks welded into one crack-free mesh, written as glTF 2.0 binary or OBJ.

mod gltf;
mod obj;

use crate::world::build::ChunkBuild;
use glam::{DVec3, Vec3};
use std::collections::HashMap;
use std::path::Path;
use strata_core::mesh::Mesh;
use strata_core::world::chunk::ChunkKey;

/// One mesh for a region: positions relative to `origin` (so f32 stays exact far away).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExportMesh {
    pub origin: DVec3,
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    pub indices: Vec<u32>,
}

#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    #[error("cannot write `{path}`: {source}")]
    Io { path: String, source: std::io::Error },
    #[error("`{0}` has no known mesh extension; use .glb or .obj")]
    UnknownFormat(String),
    #[error("the region holds no triangles, so there is nothing to export")]
    Empty,
}

/// The file formats an export can write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    Glb,
    Obj,
}

impl MeshFormat {
    /// The format named by a path's extension.
    pub fn from_path(path: &Path) -> Result<Self, ExportError> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("glb") => Ok(Self::Glb),
            Some("obj") => Ok(Self::Obj),
            _ => Err(ExportError::UnknownFormat(path.display().to_string())),
        }
    }
}

impl ExportMesh {
    /// Welds chunk meshes (of any levels) into one: vertices on shared chunk faces coincide
    /// exactly (density is a function of world position, seams fold onto the coarser lattice,
    /// and positions are exact multiples of a step), so they merge by position; triangles that
    /// welding collapses (two edge vertices at one grid point, where the density is exactly
    /// zero, or on a seam's folded cells) are dropped.
    pub fn weld<K: Copy + Into<ChunkKey>>(chunks: &[(K, Mesh)]) -> Self {
        let origin = chunks.iter().map(|(c, _)| (*c).into().origin()).reduce(DVec3::min).unwrap_or_default();
        let mut out = Self { origin, ..Default::default() };
        let mut by_position: HashMap<[u32; 3], u32> = HashMap::new();
        for (key, mesh) in chunks {
            let key: ChunkKey = (*key).into();
            let offset = (key.origin() - origin).as_vec3();
            let spacing = key.spacing() as f32;
            let remap: Vec<u32> = mesh
                .vertices
                .iter()
                .map(|v| {
                    let p = offset + v.position() * spacing;
                    *by_position.entry(p.to_array().map(f32::to_bits)).or_insert_with(|| {
                        out.positions.push(p);
                        out.normals.push(v.normal().normalize_or(Vec3::Y));
                        out.positions.len() as u32 - 1
                    })
                })
                .collect();
            for t in mesh.indices.chunks_exact(3) {
                let (a, b, c) = (remap[t[0] as usize], remap[t[1] as usize], remap[t[2] as usize]);
                if a != b && b != c && a != c {
                    out.indices.extend([a, b, c]);
                }
            }
        }
        out
    }

    /// Edges that do not close: used more often in one direction than in the other (the rim of a
    /// crack, or a flipped face), as their two world positions.
    pub fn open_edges(&self) -> Vec<(DVec3, DVec3)> {
        let mut directed: HashMap<(u32, u32), i32> = HashMap::new();
        for t in self.indices.chunks_exact(3) {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                *directed.entry((a.min(b), a.max(b))).or_default() += if a < b { 1 } else { -1 };
            }
        }
        let at = |i: u32| self.origin + self.positions[i as usize].as_dvec3();
        directed.into_iter().filter(|&(_, n)| n != 0).map(|((a, b), _)| (at(a), at(b))).collect()
    }

    /// How many directed edges two triangles use the same way: where two fans of Marching Cubes
    /// cross an ambiguous face along one diagonal (closed, but not a manifold there).
    pub fn doubled_edges(&self) -> usize {
        let mut directed: HashMap<(u32, u32), u32> = HashMap::new();
        for t in self.indices.chunks_exact(3) {
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        directed.values().filter(|&&n| n > 1).count()
    }

    /// The open edges that are not on the outer faces of the coarsest level's box, where the
    /// resident world ends: cracks. Zero for a crack-free view.
    pub fn open_edges_inside(&self, shells: &strata_core::world::ring::Shells) -> Vec<(DVec3, DVec3)> {
        let top = shells.levels() - 1;
        let (lo, hi) = shells.bounds(top);
        let size = ChunkKey::new(top, Default::default()).size();
        let (lo, hi) = (lo.as_dvec3() * size, (hi + glam::IVec3::ONE).as_dvec3() * size);
        let outside = |p: DVec3| (0..3).any(|i| (p[i] - lo[i]).abs() < 1e-3 || (p[i] - hi[i]).abs() < 1e-3);
        self.open_edges().into_iter().filter(|&(a, b)| !(outside(a) && outside(b))).collect()
    }

    /// Writes `.glb` or `.obj`, chosen by the file extension.
    pub fn write(&self, path: &Path) -> Result<(), ExportError> {
        if self.indices.is_empty() {
            return Err(ExportError::Empty);
        }
        let bytes = match MeshFormat::from_path(path)? {
            MeshFormat::Glb => gltf::encode(self),
            MeshFormat::Obj => obj::encode(self).into_bytes(),
        };
        std::fs::write(path, bytes).map_err(|source| ExportError::Io { path: path.display().to_string(), source })
    }
}

/// Meshes `chunks` on the GPU — generated, or edited density from `editor` — and reads every
/// mesh back.
#[cfg(not(target_arch = "wasm32"))]
pub fn mesh_region<C: Copy + Into<ChunkBuild>>(
    gpu: &crate::gpu::Gpu,
    density: &strata_core::density::params::DensityParams,
    chunks: &[C],
    editor: &mut crate::edit::Editor,
) -> Result<Vec<(ChunkKey, Mesh)>, crate::world::WorldError> {
    let chunks: Vec<ChunkBuild> = chunks.iter().map(|&c| c.into()).collect();
    use crate::mesh::pool::MeshPool;
    use crate::world::build::{ChunkBuilder, DensitySource};
    let mut pool = MeshPool::new(&gpu.device, 1 << 20, 1 << 22, 256);
    let mut builder = ChunkBuilder::new(gpu, crate::world::BATCH_CHUNKS);
    let (edited, generated): (Vec<ChunkBuild>, Vec<ChunkBuild>) =
        chunks.into_iter().partition(|c| c.key.level == 0 && editor.has_edits(c.key.coord));
    let mut built = builder.build_blocking(gpu, &mut pool, &generated, DensitySource::Generate(density))?;
    for part in edited.chunks(builder.capacity()) {
        let coords: Vec<_> = part.iter().map(|c| c.key.coord).collect();
        let slots = editor.slots_for(gpu, &coords)?;
        built.extend(builder.build_blocking(
            gpu,
            &mut pool,
            part,
            DensitySource::Slots { buffer: editor.cache_buffer(), slots: &slots },
        )?);
    }
    let mut out = Vec::new();
    for chunk in built {
        if let Some(a) = &chunk.mesh {
            out.push((chunk.key, pool.read_mesh(gpu, a)?));
        }
    }
    Ok(out)
}
