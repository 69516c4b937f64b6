//! Every shader parses and validates with naga, with no adapter, and the structs Rust and WGSL
//! share have the same layout.

use std::mem::{offset_of, size_of};
use strata::density::gpu::{DENSITY, DENSITY_PATCH};
use strata::density::params::DensityParams;
use strata::edit::brush::DabUniform;
use strata::edit::{BRUSH, BRUSH_STORE};
use strata::gpu::job::ChunkJob;
use strata::gpu::shaders::Shader;
use strata::mesh::gpu::{MC_COUNT, MC_COUNT_SUBGROUPS, MC_EMIT};
use strata::render::pick::{PICK, PickRegion};
use strata::render::renderer::{ChunkDraw, FrameUniforms, SKY, TERRAIN, WATER};

/// Every shader Strata builds, each declared by its pass.
const ALL: [Shader; 11] = [DENSITY, MC_COUNT, MC_COUNT_SUBGROUPS, MC_EMIT, BRUSH, BRUSH_STORE, DENSITY_PATCH, PICK, SKY, TERRAIN, WATER];

/// Parses and validates a shader; only the subgroup scan may use subgroup operations, so every
/// other shader runs where they are missing (the web).
fn module(shader: &Shader) -> naga::Module {
    let source = shader.source();
    let module = naga::front::wgsl::parse_str(&source).unwrap_or_else(|e| panic!("{}: {}", shader.name, e.emit_to_string(&source)));
    let capabilities =
        if shader.name == MC_COUNT_SUBGROUPS.name { naga::valid::Capabilities::SUBGROUP } else { naga::valid::Capabilities::empty() };
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), capabilities)
        .validate(&module)
        .unwrap_or_else(|e| panic!("{}: {}", shader.name, e.emit_to_string(&source)));
    module
}

#[test]
fn every_shader_parses_and_validates() {
    for shader in ALL {
        module(&shader);
    }
}

#[test]
fn every_shader_file_is_used() {
    let used: std::collections::HashSet<&str> = ALL.iter().flat_map(|s| s.files.iter().map(|(n, _)| *n)).collect();
    for entry in std::fs::read_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/shaders")).expect("shaders/ exists") {
        let name = entry.expect("readable").file_name().into_string().expect("utf-8 name");
        assert!(used.contains(name.as_str()), "shaders/{name} is not part of any pipeline");
    }
}

/// Member offsets and total size of a WGSL struct.
fn wgsl_layout(module: &naga::Module, name: &str) -> (Vec<(String, u32)>, u32) {
    let (_, ty) = module.types.iter().find(|(_, t)| t.name.as_deref() == Some(name)).unwrap_or_else(|| panic!("no struct {name}"));
    match &ty.inner {
        naga::TypeInner::Struct { members, span } => {
            (members.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).collect(), *span)
        }
        _ => panic!("{name} is not a struct"),
    }
}

fn assert_layout(module: &naga::Module, name: &str, rust: &[(&str, usize)], rust_size: usize) {
    let (members, size) = wgsl_layout(module, name);
    let rust: Vec<(String, u32)> = rust.iter().map(|(n, o)| (n.to_string(), *o as u32)).collect();
    assert_eq!(members, rust, "{name}: WGSL and Rust members differ");
    assert_eq!(size as usize, rust_size, "{name}: WGSL and Rust sizes differ");
}

#[test]
fn density_params_match_their_rust_twin() {
    macro_rules! fields { ($t:ty: $($f:ident),*) => { &[$((stringify!($f), offset_of!($t, $f))),*] } }
    assert_layout(
        &module(&DENSITY),
        "DensityParams",
        fields!(DensityParams: kind, seed, octaves, height_octaves, frequency, lacunarity, gain, detail_amplitude,
            surface_level, height_amplitude, height_frequency, mountains, cave_amount, cave_frequency, shape, center, detail_reach,
            detail_octaves),
        size_of::<DensityParams>(),
    );
    assert_layout(
        &module(&DENSITY),
        "ChunkJob",
        fields!(ChunkJob: coord, vertex_base, index_base, draw_slot, flags),
        size_of::<ChunkJob>(),
    );
    assert_layout(
        &module(&MC_EMIT),
        "ChunkJob",
        fields!(ChunkJob: coord, vertex_base, index_base, draw_slot, flags),
        size_of::<ChunkJob>(),
    );
    assert_layout(
        &module(&SKY),
        "Frame",
        fields!(FrameUniforms: view_proj, inv_view_proj, sun_dir, sky_zenith, sky_horizon, fog, brush, brush_style, rules, palette, water, view),
        size_of::<FrameUniforms>(),
    );
    assert_layout(&module(&TERRAIN), "ChunkDraw", fields!(ChunkDraw: origin, wrapped, dither), size_of::<ChunkDraw>());
    assert_layout(&module(&PICK), "PickRegion", fields!(PickRegion: origin, extent), size_of::<PickRegion>());
    for shader in [&BRUSH, &BRUSH_STORE] {
        assert_layout(
            &module(shader),
            "Dab",
            fields!(DabUniform: box_lo, box_size, table_lo, table_size, centre, plane, mode, shape, amount, limit, material, falloff),
            size_of::<DabUniform>(),
        );
    }
}

#[test]
fn the_mesh_vertex_matches_the_emitted_struct() {
    let (members, size) = wgsl_layout(&module(&MC_EMIT), "MeshVertex");
    assert_eq!(size as u64, strata::mesh::Vertex::SIZE);
    assert_eq!(members.iter().map(|m| m.1).collect::<Vec<_>>(), vec![0, 4, 8, 12]);
}

#[test]
fn the_emitted_draw_arguments_match_the_indirect_layout() {
    let (members, size) = wgsl_layout(&module(&MC_EMIT), "DrawArgs");
    assert_eq!(u64::from(size), strata::mesh::pool::DRAW_ARGS_SIZE);
    let names: Vec<&str> = members.iter().map(|m| m.0.as_str()).collect();
    assert_eq!(
        names,
        ["index_count", "instance_count", "first_index", "base_vertex", "first_instance"],
        "wgpu's DrawIndexedIndirectArgs order"
    );
    assert_eq!(u64::from(size), std::mem::size_of::<wgpu::util::DrawIndexedIndirectArgs>() as u64);
}

#[test]
fn the_prelude_carries_the_rust_constants() {
    let p = MC_COUNT.prelude();
    assert!(p.contains(&format!("const CHUNK_CELLS: u32 = {}u;", strata::world::chunk::CHUNK_CELLS)));
    assert!(p.contains(&format!("const COLUMNS_PER_CHUNK: u32 = {}u;", strata::mesh::gpu::COLUMNS_PER_CHUNK)));
    assert!(p.contains(&format!("const COUNT_THREADS: u32 = {}u;", strata::mesh::gpu::COUNT_THREADS)), "a pass's own constants");
    assert!(!SKY.prelude().contains("COUNT_THREADS"), "and no other pass's");
}
