//! glTF 2.0 binary (.glb): one mesh with POSITION, NORMAL and u32 indices, placed by a node
//! translation at the region's origin so that positions stay precise.

use super::ExportMesh;
use glam::Vec3;

pub fn encode(m: &ExportMesh) -> Vec<u8> {
    let mut bin = Vec::with_capacity(m.positions.len() * 24 + m.indices.len() * 4);
    bin.extend(m.positions.iter().flat_map(|p| p.to_array()).flat_map(f32::to_le_bytes));
    let normals_at = bin.len();
    bin.extend(m.normals.iter().flat_map(|n| n.to_array()).flat_map(f32::to_le_bytes));
    let indices_at = bin.len();
    bin.extend(m.indices.iter().flat_map(|i| i.to_le_bytes()));
    let (min, max) = m.positions.iter().fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
    let (n, t) = (m.positions.len(), m.indices.len());
    let v3 = |v: Vec3| format!("[{},{},{}]", v.x, v.y, v.z);
    let json = format!(
        concat!(
            r#"{{"asset":{{"version":"2.0","generator":"Strata"}},"scene":0,"scenes":[{{"nodes":[0]}}],"#,
            r#""nodes":[{{"mesh":0,"name":"terrain","translation":[{tx},{ty},{tz}]}}],"#,
            r#""meshes":[{{"name":"terrain","primitives":[{{"attributes":{{"POSITION":0,"NORMAL":1}},"indices":2,"mode":4}}]}}],"#,
            r#""buffers":[{{"byteLength":{len}}}],"#,
            r#""bufferViews":[{{"buffer":0,"byteOffset":0,"byteLength":{plen},"target":34962}},"#,
            r#"{{"buffer":0,"byteOffset":{noff},"byteLength":{plen},"target":34962}},"#,
            r#"{{"buffer":0,"byteOffset":{ioff},"byteLength":{ilen},"target":34963}}],"#,
            r#""accessors":[{{"bufferView":0,"componentType":5126,"count":{n},"type":"VEC3","min":{min},"max":{max}}},"#,
            r#"{{"bufferView":1,"componentType":5126,"count":{n},"type":"VEC3"}},"#,
            r#"{{"bufferView":2,"componentType":5125,"count":{t},"type":"SCALAR"}}]}}"#
        ),
        tx = m.origin.x,
        ty = m.origin.y,
        tz = m.origin.z,
        len = bin.len(),
        plen = normals_at,
        noff = normals_at,
        ioff = indices_at,
        ilen = bin.len() - indices_at,
        n = n,
        t = t,
        min = v3(min),
        max = v3(max),
    );
    let mut json = json.into_bytes();
    json.resize(json.len().next_multiple_of(4), b' ');
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((json.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(json);
    out.extend((bin.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(bin);
    out
}
