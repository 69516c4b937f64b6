//! The house keeps its shape: the library's top-level modules import only from floors below
//! their own (so there is no import circle), read from the source's `crate::` paths. No GPU.
//!
//! Below every floor is `strata_core`, a crate of its own; `scripts/test.sh` checks that its
//! dependency tree has no GPU, UI or browser crate.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The floors, lowest first. A module may import from the floors below its own, never from its
/// own floor or one above: data flows one way, up this list.
const FLOORS: &[&[&str]] = &[
    // The GPU floor (device, buffers, readbacks, runs, the chunk job, shaders and their
    // prelude), and the minimap's contours, which need core alone.
    &["gpu", "map"],
    // The generation passes: density, and Marching Cubes into the mesh pool.
    &["density", "mesh"],
    // The brush on the GPU: the density cache, its readbacks and undo.
    &["edit"],
    // The ring of chunks around the camera, which re-meshes what the editor changed first.
    &["world"],
    // What is made of a world: frames and picking, saved worlds and screenshots, the walker,
    // exported meshes.
    &["render", "save", "motion", "export"],
    // The world, its camera and renderer as one; the panels.
    &["scene", "ui"],
    // What a host sets.
    &["options"],
    // The frame loop.
    &["app"],
    // The page's meshing benchmark, an app of its own.
    &["bench"],
];

fn floor_of(module: &str) -> Option<usize> {
    FLOORS.iter().position(|floor| floor.contains(&module))
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("a readable source folder") {
        let path = entry.expect("a readable entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level modules a line of code names through `crate::` (comments left out).
fn named_modules(line: &str) -> Vec<&str> {
    let code = line.split("//").next().unwrap_or_default();
    code.match_indices("crate::")
        .filter(|(at, _)| !code[..*at].ends_with(|c: char| c.is_alphanumeric() || c == '_' || c == ':' || c == '$'))
        .map(|(at, m)| {
            let rest = &code[at + m.len()..];
            &rest[..rest.find(|c: char| !(c.is_alphanumeric() || c == '_')).unwrap_or(rest.len())]
        })
        .collect()
}

/// Every `(from, to, file:line)` import between two top-level modules of `src/`.
fn imports() -> Vec<(String, String, String)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut found = Vec::new();
    for file in files {
        let relative = file.strip_prefix(&src).expect("under src/").to_string_lossy().into_owned();
        let top = relative.split('/').next().unwrap_or_default().trim_end_matches(".rs").to_string();
        if top == "lib" {
            continue;
        }
        let text = std::fs::read_to_string(&file).expect("a readable source file");
        for (n, line) in text.lines().enumerate() {
            assert!(!line.contains("super::super"), "{relative}:{}: reach other modules through `crate::`, so this test sees it", n + 1);
            for module in named_modules(line) {
                if module != top {
                    found.push((top.clone(), module.to_string(), format!("src/{relative}:{}", n + 1)));
                }
            }
        }
    }
    found
}

#[test]
fn every_top_level_module_has_a_floor() {
    let lib = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("src/lib.rs")).expect("src/lib.rs");
    let modules: BTreeSet<&str> = lib
        .lines()
        .filter_map(|l| l.trim().strip_prefix("pub mod ").or_else(|| l.trim().strip_prefix("mod "))?.strip_suffix(';'))
        .collect();
    assert!(modules.len() > 10, "the modules are read from src/lib.rs: {modules:?}");
    for module in &modules {
        assert!(floor_of(module).is_some(), "`{module}` is not on any floor of tests/house.rs: place it");
    }
    for module in FLOORS.iter().flat_map(|f| f.iter()) {
        assert!(modules.contains(module), "`{module}` is on a floor but not a module of src/lib.rs");
    }
}

#[test]
fn modules_import_only_from_the_floors_below_them() {
    let imports = imports();
    assert!(imports.len() > 100, "the imports are read from the source ({} found)", imports.len());
    let upward: Vec<String> = imports
        .iter()
        .filter_map(|(from, to, at)| {
            let (f, t) = (floor_of(from)?, floor_of(to)?);
            (t >= f).then(|| format!("{at}: `{from}` (floor {f}) imports `{to}` (floor {t})"))
        })
        .collect();
    assert!(upward.is_empty(), "imports that do not go down the house:\n{}", upward.join("\n"));
}

#[test]
fn the_reader_sees_paths_but_not_comments_or_other_crates() {
    assert_eq!(named_modules("use crate::world::chunk::ChunkCoord; // crate::app"), ["world"]);
    assert_eq!(named_modules("let a = crate::gpu::Gpu::headless(crate::edit::X);"), ["gpu", "edit"]);
    assert!(named_modules("use strata_core::density::params; /// [`crate::app`]").is_empty());
    assert!(named_modules("//! see crate::world").is_empty());
}
