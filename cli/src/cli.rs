//! The command line: `strata` opens the window; `render`, `export` and `bench` run headless.
//! Every bad argument becomes one sentence on stderr and exit status 2; GPU failures exit 1.

use crate::strokes::{self, ScriptError};
use clap::{Args, Parser, Subcommand};
use glam::{DVec3, IVec3};
use std::path::{Path, PathBuf};
use strata::density::params::{DensityError, DensityParams};
use strata::edit::brush::Brush;
use strata::edit::script;
use strata::edit::store::EditStore;
use strata::edit::{EditError, Editor};
use strata::export::{ExportError, ExportMesh};
use strata::gpu::{Gpu, GpuError};
use strata::options;
use strata::render::Camera;
use strata::save::Snapshot;
use strata::save::file::{self, FileError};
use strata::save::format::{self, CameraPose, WorldFile};
use strata::scene::{Scene, SceneOptions, start_camera};
use strata::world::BATCH_CHUNKS;
use strata::world::WorldError;
use strata::world::build::BuildError;
use strata::world::chunk::{ChunkCoord, WORLD_LIMIT};
use strata::world::ring::RingLayout;

#[derive(Parser, Debug)]
#[command(name = "strata", version, about = "An infinite, editable voxel terrain on WebGPU. With no command, opens the window.")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    #[command(flatten)]
    pub world: WorldArgs,
    /// Open this world file in the window (it is created on the first save).
    #[arg(long = "world")]
    pub world_file: Option<PathBuf>,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Render one frame headless and write it as a PNG.
    Render(RenderArgs),
    /// Export a region's terrain mesh as glTF binary (.glb) or OBJ (.obj).
    Export(ExportArgs),
    /// Measure performance (prints figures; `--json` ends with one JSON object).
    Bench(BenchArgs),
    /// Sculpt a world file with scripted strokes and save it (created from --density/--seed when missing), or a shared world through its edit link.
    Edit(EditArgs),
    /// Inspect world files, and push them to a server or pull them from one.
    #[command(subcommand)]
    World(WorldCommand),
    /// Host shared worlds: an HTTP and WebSocket server over one SQLite file (prints its address first).
    Serve(crate::share::ServeArgs),
}

#[derive(Subcommand, Debug)]
pub enum WorldCommand {
    /// Print a world file's format version, generation parameters, edited chunks and sizes.
    Info {
        path: PathBuf,
        /// Print one JSON object instead.
        #[arg(long)]
        json: bool,
    },
    /// Upload a world file to a server and print its edit and view links.
    Push {
        path: PathBuf,
        /// The server, `http://HOST:PORT`.
        #[arg(long)]
        server: String,
        /// Print `{"world": ID, "edit": LINK, "view": LINK}` instead.
        #[arg(long)]
        json: bool,
    },
    /// Download a shared world as it is now, as a world file (recording its revision).
    Pull {
        /// The world's edit or view link.
        link: String,
        #[arg(long)]
        out: PathBuf,
    },
    /// Copy every world of one server database into another, exactly (rows, chunks and edit
    /// log): a SQLite file or a `postgres://` URL each way. A world the target has already is
    /// refused before anything is copied.
    Migrate {
        #[arg(long)]
        from: String,
        #[arg(long)]
        to: String,
    },
}

#[derive(Args, Debug)]
pub struct EditArgs {
    /// The world file (`.strata`), or a shared world's edit link (`http://HOST:PORT/#world=…&key=…`).
    pub path: PathBuf,
    /// A JSON list of strokes (see `core/src/edit/script.rs`).
    #[arg(long)]
    pub edits: PathBuf,
}

#[derive(Args, Debug, Clone)]
pub struct WorldArgs {
    /// Terrain seed [default: 7].
    #[arg(long, global = true)]
    pub seed: Option<u32>,
    /// Density function: `terrain`, `sphere`, `torus`, `gyroid` or `plane`, with parameters, e.g. `sphere:radius=20` [default: terrain].
    #[arg(long, global = true)]
    pub density: Option<String>,
}

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[arg(long, default_value = "frame.png")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 1280)]
    pub width: u32,
    #[arg(long, default_value_t = 720)]
    pub height: u32,
    /// Camera position `x,y,z` in world voxels (default: above the surface at the origin).
    #[arg(long, allow_hyphen_values = true)]
    pub at: Option<String>,
    /// Camera direction `yaw,pitch` in degrees.
    #[arg(long, allow_hyphen_values = true)]
    pub look: Option<String>,
    /// Full-detail chunks in each horizontal direction around the camera.
    #[arg(long, default_value_t = RingLayout::default().radius)]
    pub radius: i32,
    /// Coarser levels of detail beyond them, each twice as coarse and twice as far.
    #[arg(long, default_value_t = RingLayout::default().coarse_levels)]
    pub levels: u32,
    /// Sculpt first: a JSON list of strokes (see `core/src/edit/script.rs`).
    #[arg(long)]
    pub edits: Option<PathBuf>,
    /// Render this world file: its generation, its edits and (without --at/--look) its camera.
    #[arg(long)]
    pub world: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct ExportArgs {
    #[arg(long)]
    pub out: PathBuf,
    /// Chunk range `x0,y0,z0:x1,y1,z1` (inclusive).
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["centre", "radius", "view"])]
    pub chunks: Option<String>,
    /// Camera position `x,y,z` in world voxels: export every chunk a camera there keeps resident,
    /// at every level of detail, seams included.
    #[arg(long, allow_hyphen_values = true, conflicts_with_all = ["centre", "radius"])]
    pub view: Option<String>,
    /// Centre `x,y,z` in world voxels; with `--radius`, in chunks (default 0,0,0 and 2).
    #[arg(long, alias = "center", allow_hyphen_values = true)]
    pub centre: Option<String>,
    #[arg(long)]
    pub radius: Option<i32>,
    /// Sculpt first: a JSON list of strokes (see `core/src/edit/script.rs`).
    #[arg(long)]
    pub edits: Option<PathBuf>,
    /// Export from this world file: its generation and its edits.
    #[arg(long)]
    pub world: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// What to measure.
    #[arg(value_enum)]
    pub what: crate::bench::Benchmark,
    /// End with one JSON object of the figures.
    #[arg(long)]
    pub json: bool,
    /// Chunks per batch.
    #[arg(long, default_value_t = BATCH_CHUNKS)]
    pub batch: usize,
    /// Batches timed (the median is reported).
    #[arg(long, default_value_t = 5)]
    pub batches: usize,
    /// Frames flown or walked (`bench flight`, `bench walk`).
    #[arg(long, default_value_t = 600)]
    pub frames: usize,
    /// Client counts, one run each (`bench serve`).
    #[arg(long, default_value = "2,16,64")]
    pub clients: String,
    /// Seconds each run sends for (`bench serve`).
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// A PostgreSQL database (`postgres://…`) to run each `bench serve` count on as well as on a
    /// fresh SQLite file.
    #[arg(long)]
    pub db: Option<String>,
    /// Server counts sharing the `--db` PostgreSQL database, one run each, the clients dealt
    /// among them (`bench serve`).
    #[arg(long, default_value = "1")]
    pub servers: String,
}

/// Everything a command can fail with, as one sentence each.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    #[error("{0}")]
    Usage(String),
    #[error(transparent)]
    Density(#[from] DensityError),
    #[error(transparent)]
    Gpu(#[from] GpuError),
    #[error(transparent)]
    Build(#[from] BuildError),
    #[error(transparent)]
    World(#[from] WorldError),
    #[error(transparent)]
    Edit(#[from] EditError),
    #[error(transparent)]
    Script(#[from] ScriptError),
    #[error(transparent)]
    Export(#[from] ExportError),
    #[error(transparent)]
    File(#[from] FileError),
    #[error(transparent)]
    Encode(#[from] format::EncodeError),
    #[error("cannot write `{path}`: {reason}")]
    Write { path: String, reason: String },
    #[error("{0}")]
    Window(String),
    #[error("{0}")]
    Share(String),
    /// A benchmark could not finish what it measures.
    #[error("{0}")]
    Bench(String),
}

impl CliError {
    /// 2 for input the person can fix, 1 for everything else.
    pub fn exit_code(&self) -> u8 {
        match self {
            Self::Usage(_)
            | Self::Density(_)
            | Self::Script(_)
            | Self::Export(ExportError::UnknownFormat(_))
            | Self::File(FileError::Format { .. } | FileError::Read { .. } | FileError::TooLarge { .. }) => 2,
            _ => 1,
        }
    }
}

fn usage(msg: String) -> CliError {
    CliError::Usage(msg)
}

/// Parses `N` comma-separated finite numbers within ±`limit`.
fn numbers<const N: usize>(flag: &str, text: &str, what: &str, limit: f64) -> Result<[f64; N], CliError> {
    options::numbers::<N>(text, limit).ok_or_else(|| usage(format!("`--{flag} {text}` is not valid: expected {what}")))
}

/// `--radius` within the view radius limit.
fn radius(r: i32) -> Result<i32, CliError> {
    options::view_radius(r).map_err(|why| usage(format!("`--radius {r}` is not valid: {why}")))
}

impl WorldArgs {
    pub fn density(&self) -> Result<DensityParams, CliError> {
        Ok(DensityParams::parse(self.density.as_deref().unwrap_or("terrain"), self.seed.unwrap_or(7))?)
    }

    /// Whether `--seed` or `--density` was given.
    fn given(&self) -> bool {
        self.seed.is_some() || self.density.is_some()
    }

    /// The world file at `path`, which must agree with `--seed`/`--density` where they are given.
    pub fn open(&self, path: &Path) -> Result<WorldFile, CliError> {
        let file = file::read(path)?;
        if self.given() && self.density()? != file.header.params {
            return Err(usage(format!(
                "`{}` was made with other generation parameters than --seed/--density give; leave them out to use the world's own",
                path.display()
            )));
        }
        Ok(file)
    }
}

/// The camera for `render`: `--at` and `--look`, over a world's saved camera or one above the
/// surface.
pub fn camera(density: &DensityParams, saved: Option<Camera>, at: Option<&str>, look: Option<&str>) -> Result<Camera, CliError> {
    let mut camera = saved.unwrap_or_else(|| start_camera(density, 0.0, 0.0));
    if let Some(at) = at {
        camera.position = options::position(at).map_err(|why| usage(format!("`--at {at}` is not valid: {why}")))?;
    }
    if let Some(look) = look {
        (camera.yaw, camera.pitch) = options::look(look).map_err(|why| usage(format!("`--look {look}` is not valid: {why}")))?;
    }
    Ok(camera)
}

fn render(world: &WorldArgs, args: &RenderArgs) -> Result<(), CliError> {
    let max = 8192;
    if !(1..=max).contains(&args.width) || !(1..=max).contains(&args.height) {
        return Err(usage(format!("the image size {}x{} is not valid: width and height must be from 1 to {max}", args.width, args.height)));
    }
    radius(args.radius)?;
    let layout = RingLayout { radius: args.radius, coarse_levels: args.levels, ..RingLayout::default() };
    layout.check().map_err(|why| usage(format!("`--radius {} --levels {}` is not valid: {why}", args.radius, args.levels)))?;
    let file = args.world.as_deref().map(|p| world.open(p)).transpose()?;
    let density = file.as_ref().map_or_else(|| world.density(), |f| Ok(f.header.params))?;
    let saved = file.as_ref().map(|f| f.header.camera.camera());
    let camera = camera(&density, saved, args.at.as_deref(), args.look.as_deref())?;
    let strokes = args.edits.as_deref().map(strokes::load).transpose()?;
    let gpu = Gpu::headless(false)?;
    let mut scene =
        Scene::new(&gpu, &SceneOptions { density, layout: Some(layout), camera: Some(camera), world: file, ..SceneOptions::default() });
    if let Some(strokes) = &strokes {
        scene.world.apply_strokes(&gpu, strokes)?;
    }
    let rgba = scene.render_headless(&gpu, args.width, args.height)?;
    image::save_buffer(&args.out, &rgba, args.width, args.height, image::ColorType::Rgba8)
        .map_err(|e| CliError::Write { path: args.out.display().to_string(), reason: e.to_string() })?;
    println!(
        "wrote {} ({}x{}, {} chunks drawn, {} triangles) on {}",
        args.out.display(),
        args.width,
        args.height,
        scene.last_frame.chunks_drawn,
        scene.last_frame.triangles_drawn,
        gpu.info.name
    );
    Ok(())
}

/// The chunks an export covers.
pub fn export_region(args: &ExportArgs) -> Result<Vec<ChunkCoord>, CliError> {
    let (lo, hi) = if let Some(range) = &args.chunks {
        let (a, b) =
            range.split_once(':').ok_or_else(|| usage(format!("`--chunks {range}` is not valid: expected `x0,y0,z0:x1,y1,z1`")))?;
        let a = numbers::<3>("chunks", a, "chunk coordinates `x0,y0,z0:x1,y1,z1` within ±312500", WORLD_LIMIT / 32.0)?;
        let b = numbers::<3>("chunks", b, "chunk coordinates `x0,y0,z0:x1,y1,z1` within ±312500", WORLD_LIMIT / 32.0)?;
        let v = |c: [f64; 3]| IVec3::new(c[0] as i32, c[1] as i32, c[2] as i32);
        (v(a).min(v(b)), v(a).max(v(b)))
    } else {
        let centre = match &args.centre {
            Some(c) => options::position(c).map_err(|why| usage(format!("`--centre {c}` is not valid: {why}")))?,
            None => DVec3::ZERO,
        };
        let radius = radius(args.radius.unwrap_or(2))?;
        let c = ChunkCoord::containing(centre).0;
        (c - IVec3::splat(radius), c + IVec3::splat(radius))
    };
    let size = (hi - lo + IVec3::ONE).as_i64vec3();
    let count = size.x * size.y * size.z;
    if count > 4096 {
        return Err(usage(format!("the export region holds {count} chunks; at most 4096 can be exported at once")));
    }
    Ok(ChunkCoord::all_in(lo, hi).collect())
}

fn export(world: &WorldArgs, args: &ExportArgs) -> Result<(), CliError> {
    let file = args.world.as_deref().map(|p| world.open(p)).transpose()?;
    let density = file.as_ref().map_or_else(|| world.density(), |f| Ok(f.header.params))?;
    strata::export::MeshFormat::from_path(&args.out)?;
    let strokes = args.edits.as_deref().map(strokes::load).transpose()?;
    if let Some(view) = &args.view {
        let at = options::position(view).map_err(|why| usage(format!("`--view {view}` is not valid: {why}")))?;
        let camera = Camera { position: at, ..Camera::default() };
        let gpu = Gpu::headless(false)?;
        let mut scene = Scene::new(&gpu, &SceneOptions { density, camera: Some(camera), world: file, ..SceneOptions::default() });
        scene.world.build_all(&gpu, at)?;
        if let Some(strokes) = &strokes {
            scene.world.apply_strokes(&gpu, strokes)?;
            scene.world.build_all(&gpu, at)?;
        }
        let meshes = scene.world.resident_meshes(&gpu)?;
        let mesh = ExportMesh::weld(&meshes);
        mesh.write(&args.out)?;
        let levels = meshes.iter().map(|(k, _)| k.level).max().map_or(0, |l| l + 1);
        println!(
            "wrote {} ({} chunks over {levels} levels, {} vertices, {} triangles, {} open edges inside the view)",
            args.out.display(),
            meshes.len(),
            mesh.positions.len(),
            mesh.indices.len() / 3,
            scene.world.shells().map_or(0, |s| mesh.open_edges_inside(s).len())
        );
        return Ok(());
    }
    let coords = export_region(args)?;
    let gpu = Gpu::headless(false)?;
    let mut editor = Editor::new(&gpu, &density);
    if let Some(file) = file {
        editor.reset(&gpu, &density, EditStore::from_chunks(file.chunks));
    }
    if let Some(strokes) = &strokes {
        script::apply(&gpu, &mut editor, strokes)?;
    }
    let meshes = strata::export::mesh_region(&gpu, &density, &coords, &mut editor)?;
    let mesh = ExportMesh::weld(&meshes);
    mesh.write(&args.out)?;
    println!(
        "wrote {} ({} chunks, {} vertices, {} triangles)",
        args.out.display(),
        coords.len(),
        mesh.positions.len(),
        mesh.indices.len() / 3
    );
    Ok(())
}

/// `strata edit`: opens the world (or makes it), applies the strokes, waits until every edit is
/// in the store, and saves atomically.
fn edit(world: &WorldArgs, args: &EditArgs) -> Result<(), CliError> {
    let strokes = strokes::load(&args.edits)?;
    let file = if args.path.exists() { Some(world.open(&args.path)?) } else { None };
    let density = file.as_ref().map_or_else(|| world.density(), |f| Ok(f.header.params))?;
    let gpu = Gpu::headless(false)?;
    let mut editor = Editor::new(&gpu, &density);
    let (camera, brush) = match file {
        Some(f) => {
            editor.reset(&gpu, &density, EditStore::from_chunks(f.chunks));
            (f.header.camera, f.header.brush)
        }
        None => (CameraPose::of(&start_camera(&density, 0.0, 0.0)), Brush::default()),
    };
    script::apply(&gpu, &mut editor, &strokes)?;
    script::flush_all(&gpu, &mut editor)?;
    let snapshot = Snapshot::new(&density, editor.store(), camera, brush);
    let bytes = snapshot.encode()?;
    file::write_atomic(&args.path, &bytes)?;
    println!("wrote {} ({} edited chunks, {} bytes)", args.path.display(), snapshot.chunks.len(), bytes.len());
    Ok(())
}

/// SHA-256 of a world's edited samples, each as its chunk, index and bits, in order: two files
/// with the same digest hold the same density bit for bit, however their patches were packed.
fn edits_digest(path: &Path, world: &WorldFile) -> Result<String, CliError> {
    use sha2::{Digest, Sha256};
    let mut chunks: Vec<_> = world.chunks.iter().collect();
    chunks.sort_by_key(|(c, _)| c.0.to_array());
    let mut hash = Sha256::new();
    for (c, patch) in chunks {
        let mut entries =
            patch.entries().map_err(|e| FileError::Read { path: path.display().to_string(), reason: format!("chunk {}: {e}", c.0) })?;
        entries.sort_unstable();
        for (i, bits) in entries {
            for v in [c.0.x, c.0.y, c.0.z] {
                hash.update(v.to_le_bytes());
            }
            hash.update(i.to_le_bytes());
            hash.update(bits.to_le_bytes());
        }
    }
    Ok(hash.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

/// `strata world info`.
fn world_info(path: &Path, json: bool) -> Result<(), CliError> {
    let world = file::read(path)?;
    let bytes = std::fs::read(path).map_err(|e| FileError::Read { path: path.display().to_string(), reason: e.to_string() })?;
    let sections = format::sections(&bytes).map_err(|source| FileError::Format { path: path.display().to_string(), source })?;
    let digest = edits_digest(path, &world)?;
    let version = u16::from_le_bytes([bytes[8], bytes[9]]);
    let patch_bytes: usize = world.chunks.iter().map(|(_, p)| p.len()).sum();
    let h = world.header;
    let tag = |t: [u8; 4]| String::from_utf8_lossy(&t).into_owned();
    if json {
        let value = serde_json::json!({
            "path": path.display().to_string(),
            "format": version,
            "bytes": bytes.len(),
            "params": h.params,
            "kind": h.params.kind().name(),
            "edited_chunks": world.chunks.len(),
            "patch_bytes": patch_bytes,
            "sections": sections.iter().map(|s| serde_json::json!({ "tag": tag(s.tag), "bytes": s.length })).collect::<Vec<_>>(),
            "camera": h.camera,
            "brush": h.brush,
            "revision": world.revision,
            "edits_sha256": digest,
        });
        println!("{value}");
        return Ok(());
    }
    let p = h.params;
    println!("{}: Strata world, format {version}, {} bytes", path.display(), bytes.len());
    println!(
        "  generation: {} seed {} (octaves {}, frequency {}, lacunarity {}, gain {}, detail {}, surface {}, height {}, mountains {}, caves {})",
        p.kind().name(),
        p.seed,
        p.octaves,
        p.frequency,
        p.lacunarity,
        p.gain,
        p.detail_amplitude,
        p.surface_level,
        p.height_amplitude,
        p.mountains,
        p.cave_amount
    );
    println!("  edited chunks: {} ({patch_bytes} bytes of patches; edits sha256 {digest})", world.chunks.len());
    if let Some(revision) = world.revision {
        println!("  pulled from a shared world at revision {revision}");
    }
    let list: Vec<String> = sections.iter().map(|s| format!("{} {} bytes", tag(s.tag), s.length)).collect();
    println!("  sections: {}", list.join(", "));
    let c = h.camera;
    println!(
        "  camera: {:.1}, {:.1}, {:.1} looking {:.0}°, {:.0}°",
        c.position[0],
        c.position[1],
        c.position[2],
        c.yaw.to_degrees(),
        c.pitch.to_degrees()
    );
    println!("  brush: {} {} radius {} strength {}", h.brush.mode.name(), h.brush.shape.name(), h.brush.radius, h.brush.strength);
    Ok(())
}

/// Runs a headless command.
pub fn run(cli: &Cli) -> Result<(), CliError> {
    match &cli.command {
        Some(Command::Render(args)) => render(&cli.world, args),
        Some(Command::Export(args)) => export(&cli.world, args),
        Some(Command::Edit(args)) => match args.path.to_str().filter(|p| crate::share::is_link(p)) {
            Some(link) => crate::share::edit(link, &args.edits),
            None => edit(&cli.world, args),
        },
        Some(Command::World(WorldCommand::Info { path, json })) => world_info(path, *json),
        Some(Command::World(WorldCommand::Push { path, server, json })) => crate::share::push(path, server, *json),
        Some(Command::World(WorldCommand::Pull { link, out })) => crate::share::pull(link, out),
        Some(Command::World(WorldCommand::Migrate { from, to })) => crate::share::migrate(from, to),
        Some(Command::Serve(args)) => crate::share::serve(args),
        Some(Command::Bench(args)) => {
            if args.batch == 0 || args.batch > 256 || args.batches == 0 || args.batches > 1000 {
                return Err(usage("`--batch` must be from 1 to 256 chunks and `--batches` from 1 to 1000".into()));
            }
            if !(10..=100_000).contains(&args.frames) {
                return Err(usage("`--frames` must be from 10 to 100000".into()));
            }
            crate::bench::run(&cli.world.density()?, args)
        }
        None => Ok(()),
    }
}
