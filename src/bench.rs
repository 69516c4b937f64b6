//! The meshing benchmark that `strata bench mesh` and the page's `?bench=mesh` both run: batches
//! of terrain chunks that all contain the surface, generated and meshed by the GPU passes, each
//! timed from its submission until the GPU has finished its last pass. The first batch (lazy
//! driver work) and pipeline creation are reported apart; the figure is the median over the
//! rest. It never blocks: [`MeshBench::step`] advances as far as the GPU has got, so a browser
//! keeps drawing while it runs.

use crate::gpu::Gpu;
use crate::mesh::pool::MeshPool;
use crate::world::build::{BuildError, ChunkBuilder, DensitySource};
use eframe::egui;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use strata_core::density::params::DensityParams;
use strata_core::world::chunk::{CHUNK_CELLS, ChunkCoord};

/// What the benchmark measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "camelCase")]
pub struct MeshBenchReport {
    pub adapter: String,
    pub backend: String,
    pub chunk_cells: u32,
    /// Chunks per batch, and timed batches (the first is not among them).
    pub batch: usize,
    pub batches: usize,
    /// Median over the timed batches of a batch's time over its chunks.
    pub ms_per_chunk: f64,
    /// Cells (`CHUNK_CELLS`³ per chunk) generated and meshed per second at that median.
    pub cells_per_second: f64,
    pub pipeline_create_ms: f64,
    pub first_batch_ms: f64,
    pub triangles_per_chunk: f64,
    pub vertices_per_triangle: f64,
}

/// Where the benchmark is.
#[derive(Clone, Debug, PartialEq)]
pub enum MeshBenchProgress {
    /// Batches finished so far (the first included), of all there will be.
    Running {
        done: usize,
        of: usize,
    },
    Done(MeshBenchReport),
}

enum Phase {
    Idle,
    /// The batch's counts are on their way back.
    Counting {
        started: f64,
    },
    /// Its emit pass is submitted; `finished` is set when the GPU is done with it.
    Emitting {
        started: f64,
        finished: Arc<AtomicBool>,
    },
    Done(MeshBenchReport),
}

/// The benchmark's state: its batch, its builder and pool, and the times so far.
pub struct MeshBench {
    params: DensityParams,
    coords: Vec<ChunkCoord>,
    builder: ChunkBuilder,
    pool: MeshPool,
    clock: Box<dyn Fn() -> f64>,
    pipeline_create_ms: f64,
    first_batch_ms: Option<f64>,
    batch_ms: Vec<f64>,
    batches: usize,
    vertices: u64,
    triangles: u64,
    phase: Phase,
}

/// A square of columns, each at the chunk row that holds its surface: every chunk has triangles.
pub fn surface_chunks(density: &DensityParams, count: usize) -> Vec<ChunkCoord> {
    let side = (count as f64).sqrt().ceil() as i32;
    let cells = CHUNK_CELLS as f32;
    (0..side * side)
        .take(count)
        .map(|i| {
            let (x, z) = (i % side - side / 2, i / side - side / 2);
            let (cx, cz) = ((x as f32 + 0.5) * cells, (z as f32 + 0.5) * cells);
            let ground = density.ground_level(cx, cz).unwrap_or(0);
            ChunkCoord::new(x, ground.div_euclid(CHUNK_CELLS as i32), z)
        })
        .collect()
}

/// Median of a sample (the mean of the middle two for an even count; NaN for none).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 { v[n / 2] } else { (v[n / 2 - 1] + v[n / 2]) / 2.0 }
}

impl MeshBench {
    /// A benchmark of `batches` timed batches of `batch` surface chunks of `params` (plus one
    /// first batch), timed by `clock` (milliseconds from any origin).
    pub fn new(gpu: &Gpu, params: DensityParams, batch: usize, batches: usize, clock: Box<dyn Fn() -> f64>) -> Self {
        let coords = surface_chunks(&params, batch.max(1));
        let start = clock();
        let builder = ChunkBuilder::new(gpu, coords.len());
        let pipeline_create_ms = clock() - start;
        // Room for the batch's meshes many times over: a surface chunk holds a few thousand triangles.
        let pool = MeshPool::new(&gpu.device, 1 << 22, 1 << 24, coords.len() as u32);
        Self {
            params,
            coords,
            builder,
            pool,
            clock,
            pipeline_create_ms,
            first_batch_ms: None,
            batch_ms: Vec::new(),
            batches: batches.max(1),
            vertices: 0,
            triangles: 0,
            phase: Phase::Idle,
        }
    }

    /// Goes on as far as the GPU allows, without waiting for it.
    pub fn step(&mut self, gpu: &Gpu) -> Result<MeshBenchProgress, BuildError> {
        loop {
            match &self.phase {
                Phase::Idle => {
                    let started = (self.clock)();
                    self.builder.submit(
                        gpu,
                        &self.coords.iter().map(|&c| c.into()).collect::<Vec<_>>(),
                        DensitySource::Generate(&self.params),
                    )?;
                    self.phase = Phase::Counting { started };
                }
                &Phase::Counting { started } => {
                    let Some(batch) = self.builder.poll(gpu, &mut self.pool) else { break };
                    let batch = batch?;
                    if let Some(full) = batch.full {
                        return Err(full.into());
                    }
                    (self.vertices, self.triangles) = (0, 0);
                    for mesh in batch.built.into_iter().filter_map(|b| b.mesh) {
                        self.vertices += mesh.vertices.len() as u64;
                        self.triangles += mesh.indices.len() as u64 / 3;
                        // Free for the next batch, which is submitted only once this one is done.
                        self.pool.release(mesh);
                    }
                    let finished = Arc::new(AtomicBool::new(false));
                    let flag = finished.clone();
                    gpu.queue.on_submitted_work_done(move || flag.store(true, Ordering::Release));
                    self.phase = Phase::Emitting { started, finished };
                }
                Phase::Emitting { started, finished } => {
                    if !finished.load(Ordering::Acquire) {
                        break;
                    }
                    let ms = (self.clock)() - started;
                    match self.first_batch_ms {
                        None => self.first_batch_ms = Some(ms),
                        Some(_) => self.batch_ms.push(ms),
                    }
                    self.phase = if self.batch_ms.len() == self.batches { Phase::Done(self.report(gpu)) } else { Phase::Idle };
                }
                Phase::Done(report) => return Ok(MeshBenchProgress::Done(report.clone())),
            }
        }
        Ok(MeshBenchProgress::Running { done: self.batch_ms.len() + usize::from(self.first_batch_ms.is_some()), of: self.batches + 1 })
    }

    /// Runs to the end, waiting for the GPU (native).
    #[cfg(not(target_arch = "wasm32"))]
    pub fn run(&mut self, gpu: &Gpu) -> Result<MeshBenchReport, BuildError> {
        loop {
            if let MeshBenchProgress::Done(report) = self.step(gpu)? {
                gpu.finish()?;
                return Ok(report);
            }
            gpu.wait()?;
        }
    }

    fn report(&self, gpu: &Gpu) -> MeshBenchReport {
        let n = self.coords.len() as f64;
        let ms_per_chunk = median(&self.batch_ms) / n;
        MeshBenchReport {
            adapter: gpu.info.name.clone(),
            backend: format!("{:?}", gpu.info.backend),
            chunk_cells: CHUNK_CELLS,
            batch: self.coords.len(),
            batches: self.batch_ms.len(),
            ms_per_chunk,
            cells_per_second: f64::from(CHUNK_CELLS.pow(3)) / (ms_per_chunk / 1e3),
            pipeline_create_ms: self.pipeline_create_ms,
            first_batch_ms: self.first_batch_ms.unwrap_or(f64::NAN),
            triangles_per_chunk: self.triangles as f64 / n,
            vertices_per_triangle: self.vertices as f64 / self.triangles.max(1) as f64,
        }
    }

    /// The chunks of a batch.
    pub fn chunks(&self) -> &[ChunkCoord] {
        &self.coords
    }
}

/// What the page's benchmark tells its host as it goes: its progress, or why it stopped.
pub type BenchSink = Box<dyn FnMut(Result<&MeshBenchProgress, &str>)>;

/// The page's `?bench=mesh`: runs [`MeshBench`] on the page's GPU instead of a world, shows its
/// progress and figures, and hands both to the host.
pub struct MeshBenchApp {
    gpu: Gpu,
    bench: MeshBench,
    sink: BenchSink,
    progress: Result<MeshBenchProgress, String>,
}

/// Batches of the page's benchmark: `strata bench mesh`'s defaults.
pub const PAGE_BATCH: usize = 64;
pub const PAGE_BATCHES: usize = 5;

impl MeshBenchApp {
    /// `adapter`: the adapter's name as the host knows it, for when the GPU gives none (browsers
    /// often do not). `shared`: the errors of eframe's device when other apps draw with it too.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        params: DensityParams,
        adapter: &str,
        shared: Option<&crate::gpu::DeviceErrors>,
        clock: Box<dyn Fn() -> f64>,
        sink: BenchSink,
    ) -> Result<Self, String> {
        let mut gpu = crate::app::eframe_gpu(cc, shared)?;
        if gpu.info.name.is_empty() {
            gpu.info.name = adapter.to_string();
        }
        log::info!("mesh benchmark on {} ({:?})", gpu.info.name, gpu.info.backend);
        let bench = MeshBench::new(&gpu, params, PAGE_BATCH, PAGE_BATCHES, clock);
        Ok(Self { gpu, bench, sink, progress: Ok(MeshBenchProgress::Running { done: 0, of: PAGE_BATCHES + 1 }) })
    }

    fn advance(&mut self) {
        if !matches!(self.progress, Ok(MeshBenchProgress::Running { .. })) {
            return;
        }
        let next = match self.gpu.errors.check() {
            Err(e) => Err(format!("the benchmark stopped: {e}")),
            Ok(()) => self.bench.step(&self.gpu).map_err(|e| format!("the benchmark stopped: {e}")),
        };
        if next.as_ref().ok() != self.progress.as_ref().ok() || next.is_err() {
            (self.sink)(next.as_ref().map_err(String::as_str));
        }
        self.progress = next;
    }
}

impl eframe::App for MeshBenchApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.advance();
        egui::CentralPanel::default().show(ui, |ui| {
            ui.heading("Strata meshing benchmark");
            ui.label(format!("{} ({:?})", self.gpu.info.name, self.gpu.info.backend));
            ui.label(format!(
                "Batches of {} terrain chunks of {}³ cells, each with the surface in it: density and Marching Cubes on this GPU.",
                self.bench.chunks().len(),
                CHUNK_CELLS
            ));
            ui.add_space(8.0);
            match &self.progress {
                Ok(MeshBenchProgress::Running { done, of }) => {
                    ui.add(egui::ProgressBar::new(*done as f32 / *of as f32).text(format!("batch {} of {of}", done + 1)));
                    ui.ctx().request_repaint();
                }
                Ok(MeshBenchProgress::Done(r)) => {
                    egui::Grid::new("bench figures").num_columns(2).striped(true).show(ui, |ui| {
                        let mut row = |name: &str, value: String| {
                            ui.label(name);
                            ui.monospace(value);
                            ui.end_row();
                        };
                        row("cells per second", format!("{:.1} M", r.cells_per_second / 1e6));
                        row("ms per chunk (median)", format!("{:.3}", r.ms_per_chunk));
                        row("timed batches", format!("{} of {} chunks", r.batches, r.batch));
                        row("triangles per chunk", format!("{:.0}", r.triangles_per_chunk));
                        row("vertices per triangle", format!("{:.3}", r.vertices_per_triangle));
                        row("pipeline creation", format!("{:.0} ms", r.pipeline_create_ms));
                        row("first batch", format!("{:.0} ms", r.first_batch_ms));
                    });
                    ui.add_space(8.0);
                    ui.label("Reload the page to run it again; `strata bench mesh` runs the same benchmark natively.");
                }
                Err(e) => {
                    ui.colored_label(egui::Color32::from_rgb(255, 120, 100), e);
                }
            }
        });
    }
}
