//! Marching Cubes case tables, generated rather than typed in.
//!
//! For each of the 256 corner cases the surface is traced face by face: on every cube face the
//! crossed edges are joined by segments that keep the solid corners on one side (an ambiguous face,
//! two diagonal solid corners, always cuts each solid corner off on its own; the rule depends only
//! on that face's corners, so the two cubes sharing a face always agree and the mesh stays closed).
//! The segments link into loops around the cube, and each loop is fanned into triangles wound
//! counter-clockwise when seen from the air. The GPU gets the same table packed into a storage buffer.
//!
//! Corner `c` sits at `(c & 1, c >> 1 & 1, c >> 2 & 1)`. Edge `e` runs along axis `e / 4` from
//! corner offset [`edge_start`] to that plus the axis' unit vector.

use glam::Vec3;
use std::sync::OnceLock;

/// Most triangles any case produces.
pub const MAX_CASE_TRIANGLES: usize = 5;

/// Axis (0 = x, 1 = y, 2 = z) and start offset of cube edge `e`; the start is the grid point
/// that owns the edge's vertex.
pub const fn edge_start(e: u32) -> (u32, [u32; 3]) {
    let axis = e >> 2;
    let (b0, b1) = (e & 1, (e >> 1) & 1);
    let start = match axis {
        0 => [0, b0, b1],
        1 => [b0, 0, b1],
        _ => [b0, b1, 0],
    };
    (axis, start)
}

const fn corner_pos(c: u32) -> [u32; 3] {
    [c & 1, (c >> 1) & 1, (c >> 2) & 1]
}

fn corner_index(p: [u32; 3]) -> u32 {
    p[0] | p[1] << 1 | p[2] << 2
}

/// The cube edge between two corners that differ in one coordinate.
fn edge_between(a: u32, b: u32) -> u32 {
    let (pa, pb) = (corner_pos(a), corner_pos(b));
    let axis = (0..3).find(|&i| pa[i] != pb[i]).expect("corners are adjacent");
    let others: Vec<u32> = (0..3).filter(|&i| i != axis).map(|i| pa[i]).collect();
    axis as u32 * 4 + (others[0] | others[1] << 1)
}

fn edge_midpoint(e: u32) -> Vec3 {
    let (axis, s) = edge_start(e);
    let mut p = Vec3::new(s[0] as f32, s[1] as f32, s[2] as f32);
    p[axis as usize] += 0.5;
    p
}

/// The six faces as (outward normal, four corners in cyclic order).
fn faces() -> [(Vec3, [u32; 4]); 6] {
    let mut out = [(Vec3::ZERO, [0; 4]); 6];
    for axis in 0..3 {
        for side in 0..2u32 {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            let corner = |du: u32, dv: u32| {
                let mut p = [0u32; 3];
                p[axis] = side;
                p[u] = du;
                p[v] = dv;
                corner_index(p)
            };
            let mut n = Vec3::ZERO;
            n[axis] = if side == 1 { 1.0 } else { -1.0 };
            out[axis * 2 + side as usize] = (n, [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]);
        }
    }
    out
}

/// Triangles (as cube edge triples) for one corner case; bit `c` of `case` set means corner `c` is solid.
fn triangulate(case: u32) -> Vec<[u32; 3]> {
    let solid = |c: u32| case >> c & 1 == 1;
    let mut next = [u32::MAX; 12];
    for (normal, corners) in faces() {
        let mut segments = Vec::new();
        let crossed = |i: usize| solid(corners[i]) != solid(corners[(i + 1) % 4]);
        let edge = |i: usize| edge_between(corners[i], corners[(i + 1) % 4]);
        let crossings: Vec<usize> = (0..4).filter(|&i| crossed(i)).collect();
        match crossings.len() {
            0 => {}
            2 => {
                let s = corners.into_iter().find(|&c| solid(c)).expect("a crossed face has a solid corner");
                segments.push((edge(crossings[0]), edge(crossings[1]), s));
            }
            _ => {
                // Ambiguous face: cut each solid corner off with the two edges beside it.
                for (i, &corner) in corners.iter().enumerate() {
                    if solid(corner) {
                        segments.push((edge((i + 3) % 4), edge(i), corner));
                    }
                }
            }
        }
        for (a, b, s) in segments {
            // Direct the segment so the solid side is on its right seen from outside the cube:
            // then each loop winds counter-clockwise seen from the air.
            let (pa, pb) = (edge_midpoint(a), edge_midpoint(b));
            let sp = corner_pos(s);
            let to_solid = Vec3::new(sp[0] as f32, sp[1] as f32, sp[2] as f32) - pa;
            let (from, to) = if normal.cross(pb - pa).dot(to_solid) < 0.0 { (a, b) } else { (b, a) };
            next[from as usize] = to;
        }
    }
    let mut triangles = Vec::new();
    let mut visited = [false; 12];
    for start in 0..12u32 {
        if next[start as usize] == u32::MAX || visited[start as usize] {
            continue;
        }
        let mut ring = vec![start];
        visited[start as usize] = true;
        let mut e = next[start as usize];
        while e != start {
            visited[e as usize] = true;
            ring.push(e);
            e = next[e as usize];
        }
        for i in 1..ring.len() - 1 {
            triangles.push([ring[0], ring[i], ring[i + 1]]);
        }
    }
    triangles
}

/// The triangle table: for each case, its triangles as cube edge triples.
pub fn triangle_table() -> &'static [Vec<[u32; 3]>; 256] {
    static TABLE: OnceLock<[Vec<[u32; 3]>; 256]> = OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|case| triangulate(case as u32)))
}

/// The table packed for WGSL: per case two words of nibbles, edges in nibbles 0..15 and the
/// triangle count in nibble 15.
pub fn packed_triangle_table() -> [[u32; 2]; 256] {
    let mut out = [[0u32; 2]; 256];
    for (case, tris) in triangle_table().iter().enumerate() {
        let mut bits = 0u64;
        for (i, e) in tris.iter().flatten().enumerate() {
            bits |= u64::from(*e) << (4 * i);
        }
        bits |= (tris.len() as u64) << 60;
        out[case] = [bits as u32, (bits >> 32) as u32];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_case_fits_the_packed_table() {
        let t = triangle_table();
        assert!(t.iter().all(|tris| tris.len() <= MAX_CASE_TRIANGLES));
        assert!(t[0].is_empty() && t[255].is_empty());
        assert_eq!(t[1].len(), 1);
        assert_eq!(t.iter().map(Vec::len).max(), Some(MAX_CASE_TRIANGLES));
    }

    #[test]
    fn each_case_is_consistently_wound() {
        // The triangles of one case are consistently wound: no directed edge is used twice, so the
        // fan diagonals inside a loop appear once in each direction.
        for (case, tris) in triangle_table().iter().enumerate() {
            let mut directed = std::collections::HashMap::new();
            for t in tris {
                for i in 0..3 {
                    *directed.entry((t[i], t[(i + 1) % 3])).or_insert(0) += 1;
                }
            }
            for (&(a, b), &n) in &directed {
                assert_eq!(n, 1, "case {case}: edge {a}->{b} used {n} times");
            }
        }
    }

    #[test]
    fn a_single_solid_corner_faces_away_from_it() {
        let tri = triangle_table()[1][0];
        let p: Vec<Vec3> = tri.iter().map(|&e| edge_midpoint(e)).collect();
        let normal = (p[1] - p[0]).cross(p[2] - p[0]);
        assert!(normal.dot(Vec3::ONE) > 0.0, "winding points into the solid corner");
    }

    #[test]
    fn complementary_cases_cut_the_same_edges() {
        for case in 0..256usize {
            let edges = |c: usize| {
                let mut v: Vec<u32> = triangle_table()[c].iter().flatten().copied().collect();
                v.sort();
                v.dedup();
                v
            };
            assert_eq!(edges(case), edges(255 - case));
        }
    }
}
