//! The `strata` command line as a person uses it: bad input gets one clear sentence and exit
//! status 2 (and writes nothing); good input writes a PNG, a valid glTF binary or an OBJ.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn strata(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_strata")).args(args).env("RUST_LOG", "warn").output().expect("strata runs")
}

fn out_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli");
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// The last line of stderr that is Strata's (Mesa may print its own notices first).
fn error_line(o: &Output) -> String {
    let text = String::from_utf8_lossy(&o.stderr);
    text.lines().rfind(|l| l.starts_with("strata: error:") || l.starts_with("error:")).unwrap_or_default().to_string()
}

#[test]
fn bad_arguments_get_one_sentence_and_exit_status_2() {
    let out = out_dir().join("never.png");
    let out = out.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["render", "--out", out, "--width", "0"], "width and height must be from 1 to 8192"),
        (&["render", "--out", out, "--density", "cube"], "unknown density preset `cube`"),
        (&["render", "--out", out, "--density", "sphere:radius=-3"], "`radius` = `-3`"),
        (&["render", "--out", out, "--density", "terrain:octaves=100"], "`octaves` = `100`"),
        (&["render", "--out", out, "--density", "sphere:radius=nan"], "`radius` = `nan`"),
        (&["render", "--out", out, "--at", "1,2"], "`--at 1,2` is not valid"),
        (&["render", "--out", out, "--look", "10,95"], "pitch must be within"),
        (&["render", "--out", out, "--radius", "99"], "`--radius 99`"),
        (&["render", "--out", out, "--radius", "2"], "`--radius 2 --levels 6` is not valid: levels of detail need a radius of at least 3"),
        (&["export", "--out", "terrain.stl"], "no known mesh extension"),
        (&["export", "--out", "t.glb", "--chunks", "0,0,0"], "expected `x0,y0,z0:x1,y1,z1`"),
        (&["export", "--out", "t.glb", "--chunks", "0,0,0:100,100,100"], "at most 4096"),
        (&["bench", "mesh", "--batch", "0"], "`--batch` must be from 1 to 256"),
        (&["bench", "serve", "--clients", "0,16"], "`--clients 0,16` is not valid: expected counts from 1 to 100"),
        (&["bench", "serve", "--servers", "2"], "`--servers` needs `--db postgres://…`"),
        (&["bench", "serve", "--db", "postgres://127.0.0.1:1/x", "--servers", "1,9"], "`--servers 1,9` is not valid"),
        (&["render", "--seed", "-1"], "error"),
        (&["fly"], "error"),
    ];
    for (args, expected) in cases {
        let o = strata(args);
        assert_eq!(o.status.code(), Some(2), "{args:?} should exit 2: {}", String::from_utf8_lossy(&o.stderr));
        let line = error_line(&o);
        assert!(line.contains(expected), "{args:?}: `{line}` should mention `{expected}`");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"), "{args:?} panicked");
    }
    assert!(!Path::new(out).exists(), "a refused command writes nothing");
}

#[test]
fn an_unknown_adapter_name_is_refused_with_the_list_of_adapters() {
    let o = Command::new(env!("CARGO_BIN_EXE_strata"))
        .args(["render", "--out", "never.png"])
        .env("WGPU_ADAPTER_NAME", "no-such-gpu")
        .output()
        .expect("strata runs");
    assert_eq!(o.status.code(), Some(1));
    let line = error_line(&o);
    assert!(line.contains("WGPU_ADAPTER_NAME=`no-such-gpu`") && line.contains("llvmpipe"), "{line}");
}

#[test]
fn help_lists_the_commands() {
    let o = strata(&["--help"]);
    let text = String::from_utf8_lossy(&o.stdout);
    for cmd in ["render", "export", "bench"] {
        assert!(text.contains(cmd), "--help mentions {cmd}");
    }
}

#[test]
fn render_writes_the_png_it_was_asked_for() {
    let path = out_dir().join("shot.png");
    let _ = std::fs::remove_file(&path);
    let o = strata(&[
        "render",
        "--seed",
        "7",
        "--out",
        path.to_str().unwrap(),
        "--width",
        "200",
        "--height",
        "120",
        "--radius",
        "2",
        "--levels",
        "0",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&path).expect("the PNG exists");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(u32::from_be_bytes(bytes[16..20].try_into().unwrap()), 200);
    assert_eq!(u32::from_be_bytes(bytes[20..24].try_into().unwrap()), 120);
}

#[test]
fn export_writes_a_consistent_gltf_binary_and_obj() {
    let glb = out_dir().join("sphere.glb");
    let o = strata(&[
        "export",
        "--density",
        "sphere:radius=20,x=0.3,y=0.2,z=0.1",
        "--out",
        glb.to_str().unwrap(),
        "--chunks",
        "-1,-1,-1:0,0,0",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let bytes = std::fs::read(&glb).unwrap();
    let word = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize;
    assert_eq!(&bytes[..4], b"glTF");
    assert_eq!((word(4), word(8)), (2, bytes.len()));
    let json_len = word(12);
    assert_eq!(&bytes[16..20], b"JSON");
    let json: serde_json::Value = serde_json::from_slice(&bytes[20..20 + json_len]).expect("the JSON chunk parses");
    let bin = &bytes[28 + json_len..];
    assert_eq!(&bytes[24 + json_len..28 + json_len], b"BIN\0");
    let accessors = json["accessors"].as_array().unwrap();
    let (vertices, indices) = (accessors[0]["count"].as_u64().unwrap() as usize, accessors[2]["count"].as_u64().unwrap() as usize);
    assert!(vertices > 1000 && indices % 3 == 0);
    let view = &json["bufferViews"][2];
    let at = view["byteOffset"].as_u64().unwrap() as usize;
    let max_index = bin[at..at + 4 * indices].chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).max().unwrap();
    assert_eq!(max_index as usize, vertices - 1, "indices address exactly the vertices written");

    let obj = out_dir().join("sphere.obj");
    let o = strata(&[
        "export",
        "--density",
        "sphere:radius=20,x=0.3,y=0.2,z=0.1",
        "--out",
        obj.to_str().unwrap(),
        "--centre",
        "0,0,0",
        "--radius",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&obj).unwrap();
    assert_eq!(text.lines().filter(|l| l.starts_with("v ")).count(), vertices, "same welded sphere as the .glb");
    assert_eq!(text.lines().filter(|l| l.starts_with("f ")).count(), indices / 3);
}

#[test]
fn export_view_writes_what_a_camera_keeps_resident_across_levels_without_a_crack() {
    let dir = out_dir();
    let out = dir.join("view.glb");
    // A sphere bigger than the full-detail box: its surface crosses into the first coarse level.
    let o = strata(&["export", "--view", "10,0,0", "--density", "sphere:radius=150", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let said = String::from_utf8_lossy(&o.stdout);
    assert!(said.contains("over 2 levels") && said.contains(" 0 open edges inside the view"), "{said}");
    assert!(std::fs::metadata(&out).expect("the file exists").len() > 1_000_000);
    let o = strata(&["export", "--view", "1,2", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("`--view 1,2` is not valid: expected three numbers"));
}

#[test]
fn scripted_edits_sculpt_renders_and_exports_and_bad_scripts_exit_2() {
    let dir = out_dir();
    let strokes = dir.join("strokes.json");
    // A dig right through the sphere's surface at the top, and a raise on its side.
    std::fs::write(
        &strokes,
        r#"[{"mode": "dig", "centre": [0, 20, 0], "radius": 8, "strength": 4, "steps": 3},
            {"mode": "raise", "shape": "cube", "centre": [20, 0, 0], "radius": 5, "strength": 3, "steps": 2}]"#,
    )
    .expect("writes the script");
    let export = |edits: Option<&Path>, name: &str| {
        let out = dir.join(name);
        let mut args = vec!["export", "--density", "sphere:radius=20", "--out", out.to_str().unwrap(), "--chunks", "-1,-1,-1:0,0,0"];
        if let Some(e) = edits {
            args.extend(["--edits", e.to_str().unwrap()]);
        }
        let o = strata(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::fs::read_to_string(out).expect("the OBJ exists")
    };
    let plain = export(None, "plain.obj");
    let sculpted = export(Some(&strokes), "sculpted.obj");
    let highest = |obj: &str| {
        obj.lines().filter_map(|l| l.strip_prefix("v ")).filter_map(|v| v.split(' ').nth(1)?.parse::<f64>().ok()).fold(f64::MIN, f64::max)
    };
    assert!((highest(&plain) - 20.0).abs() < 0.5, "the plain sphere reaches y = 20");
    assert!(highest(&sculpted) < 19.0, "the dig lowers the top to {}", highest(&sculpted));
    let png = dir.join("sculpted.png");
    let o = strata(&[
        "render",
        "--density",
        "sphere:radius=20",
        "--at",
        "0,45,30",
        "--look",
        "0,-50",
        "--edits",
        strokes.to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
        "--width",
        "160",
        "--height",
        "90",
        "--radius",
        "2",
        "--levels",
        "0",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(png.exists());

    let bad = dir.join("bad.json");
    for (text, expected) in [
        (r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 99}]"#, "stroke 1 of"),
        (r#"[{"mode": "dig""#, "is not a valid list of strokes"),
    ] {
        std::fs::write(&bad, text).expect("writes the script");
        let never = dir.join("never-edited.png");
        let o = strata(&["render", "--edits", bad.to_str().unwrap(), "--out", never.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2));
        assert!(error_line(&o).contains(expected), "{}", error_line(&o));
        assert!(!never.exists());
    }
    let o = strata(&["render", "--edits", "/no/such/strokes.json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(error_line(&o).contains("cannot read the strokes file"), "{}", error_line(&o));
}

#[test]
fn edit_makes_and_extends_a_world_file_that_info_render_and_export_read() {
    let dir = out_dir().join("world");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let world = dir.join("cave.strata");
    let w = world.to_str().unwrap();
    let strokes = dir.join("dig.json");
    std::fs::write(&strokes, r#"[{"mode": "dig", "centre": [0, 20, 0], "radius": 8, "strength": 4, "steps": 3}]"#).expect("writes");
    let more = dir.join("raise.json");
    std::fs::write(&more, r#"[{"mode": "raise", "shape": "cube", "centre": [20, 0, 0], "radius": 5, "strength": 3, "steps": 2}]"#)
        .expect("writes");
    // Made when missing, with the given generation.
    let o = strata(&["edit", w, "--edits", strokes.to_str().unwrap(), "--density", "sphere:radius=20"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info = |w: &str| {
        let o = strata(&["world", "info", w, "--json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        serde_json::from_slice::<serde_json::Value>(&o.stdout).expect("one JSON object")
    };
    let first = info(w);
    assert_eq!((first["format"].as_u64(), first["kind"].as_str()), (Some(u64::from(strata::save::format::FORMAT_VERSION)), Some("sphere")));
    let dug = first["edited_chunks"].as_u64().expect("a count");
    assert!(dug >= 4, "{first}");
    // Extended: the world keeps its generation, and more chunks are edited.
    let o = strata(&["edit", w, "--edits", more.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let second = info(w);
    assert!(second["edited_chunks"].as_u64().expect("a count") > dug, "{second}");
    assert_eq!(second["params"]["shape"], first["params"]["shape"]);
    // The digest of the edits follows the density, not the file: the same world copied has the
    // same one, more edits another.
    let digest = |v: &serde_json::Value| v["edits_sha256"].as_str().expect("a digest").to_string();
    assert!(digest(&first).len() == 64 && digest(&first).bytes().all(|b| b.is_ascii_hexdigit()), "{first}");
    assert_ne!(digest(&second), digest(&first));
    let copy = dir.join("copy.strata");
    std::fs::copy(&world, &copy).expect("copies");
    assert_eq!(digest(&info(copy.to_str().unwrap())), digest(&second));
    let text = String::from_utf8_lossy(&strata(&["world", "info", w]).stdout).into_owned();
    let format = format!("format {}", strata::save::format::FORMAT_VERSION);
    assert!(text.contains(&format) && text.contains("sphere") && text.contains("edited chunks"), "{text}");
    // Export and render read it: the dig shows.
    let obj = dir.join("cave.obj");
    let o = strata(&["export", "--world", w, "--out", obj.to_str().unwrap(), "--chunks", "-1,-1,-1:0,0,0"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let top = std::fs::read_to_string(&obj)
        .expect("the OBJ")
        .lines()
        .filter_map(|l| l.strip_prefix("v ")?.split(' ').nth(1)?.parse::<f64>().ok())
        .fold(f64::MIN, f64::max);
    assert!(top < 19.0, "the saved dig lowers the top to {top}");
    let png = dir.join("cave.png");
    let o = strata(&[
        "render",
        "--world",
        w,
        "--out",
        png.to_str().unwrap(),
        "--width",
        "96",
        "--height",
        "64",
        "--radius",
        "1",
        "--levels",
        "0",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Another generation than the world's is refused, and the world is left as it was.
    let before = std::fs::read(&world).expect("reads");
    let o = strata(&["edit", w, "--edits", more.to_str().unwrap(), "--seed", "3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(error_line(&o).contains("other generation parameters"), "{}", error_line(&o));
    assert_eq!(std::fs::read(&world).expect("reads"), before);
}

#[test]
fn bad_world_files_get_one_sentence_and_exit_status_2() {
    let dir = out_dir().join("bad-worlds");
    std::fs::create_dir_all(&dir).expect("temp dir");
    let text = dir.join("notes.strata");
    std::fs::write(&text, "these are my notes\n").expect("writes");
    let empty = dir.join("empty.strata");
    std::fs::write(&empty, "").expect("writes");
    let strokes = dir.join("s.json");
    std::fs::write(&strokes, r#"[{"mode": "dig", "centre": [0, 0, 0], "radius": 4}]"#).expect("writes");
    let (t, e) = (text.to_str().unwrap(), empty.to_str().unwrap());
    let cases: &[(&[&str], &str)] = &[
        (&["world", "info", t], "notes.strata` cannot be opened: it is not a Strata world"),
        (&["world", "info", e], "empty.strata` cannot be opened: it is empty"),
        (&["world", "info", "/no/such.strata"], "such.strata` cannot be read"),
        (&["render", "--world", t, "--out", "never.png"], "it is not a Strata world"),
        (&["export", "--world", e, "--out", "never.obj"], "it is empty"),
        (&["edit", t, "--edits", strokes.to_str().unwrap()], "it is not a Strata world"),
    ];
    for (args, expected) in cases {
        let o = strata(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
        let line = error_line(&o);
        assert!(line.contains(expected), "{args:?}: `{line}` should mention `{expected}`");
        assert!(!String::from_utf8_lossy(&o.stderr).contains("panicked"));
    }
    assert_eq!(std::fs::read_to_string(&text).expect("reads"), "these are my notes\n", "a refused world is left as it was");
}
