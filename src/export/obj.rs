//! Wavefront OBJ: world positions written in full (f64) precision, normals, 1-based faces.

use super::ExportMesh;
use std::fmt::Write;

pub fn encode(m: &ExportMesh) -> String {
    let mut s = String::with_capacity(m.positions.len() * 64 + m.indices.len() * 8);
    let _ = writeln!(s, "# Strata terrain export: {} vertices, {} triangles", m.positions.len(), m.indices.len() / 3);
    for p in &m.positions {
        let w = m.origin + p.as_dvec3();
        let _ = writeln!(s, "v {} {} {}", w.x, w.y, w.z);
    }
    for n in &m.normals {
        let _ = writeln!(s, "vn {} {} {}", n.x, n.y, n.z);
    }
    for t in m.indices.chunks_exact(3) {
        let _ = writeln!(s, "f {0}//{0} {1}//{1} {2}//{2}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s
}
