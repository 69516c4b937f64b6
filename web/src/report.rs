//! An instance's voice in its page: each frame's report becomes `data-strata-*` attributes on
//! its element and, when something changed, DOM `CustomEvent`s there — `progress` while the
//! first ring fills, `ready` once, `stats` twice a second, `edit` after each finished edit,
//! `error` once per distinct failure (also logged once).

use serde::Serialize;
use std::cell::RefCell;
use std::rc::Rc;
use strata::app::{FrameReport, FrameSink};
use strata::bench::{BenchSink, MeshBenchProgress, MeshBenchReport};
use strata::motion::MotionMode;
use wasm_bindgen::JsValue;

/// How often `stats` events go out (ms).
const STATS_EVERY_MS: f64 = 500.0;

/// The figures `stats` events carry and `handle.stats()` returns.
#[derive(Clone, Debug, Default, Serialize)]
#[serde(rename_all = "camelCase")]
pub struct Stats {
    pub frames: u64,
    pub ready: bool,
    pub fps: f32,
    pub frame_ms: f32,
    pub render_scale: f32,
    pub chunks: usize,
    pub queued: usize,
    pub triangles: u64,
    pub position: [f64; 3],
    /// Degrees.
    pub yaw: f32,
    pub pitch: f32,
    pub edits: u64,
    pub undo_steps: usize,
    pub redo_steps: usize,
    pub saved: bool,
}

/// What a `bench` event carries.
#[derive(Serialize)]
struct BenchDetail<'a> {
    done: usize,
    of: usize,
    figures: Option<&'a MeshBenchReport>,
}

#[derive(Default)]
struct State {
    stats: Stats,
    progress: Option<(usize, usize, bool)>,
    ready_sent: bool,
    stats_sent_at: f64,
    /// The error shown last, so it is shown (and logged) once.
    error: Option<String>,
    storage_error: Option<String>,
    /// When the instance started, for the `ready` event's figure (ms since the page opened).
    started_at: f64,
}

/// A value as the page sees it, `None` as `null` (serde-wasm-bindgen's default is `undefined`,
/// which leaves a key out of JSON and breaks `=== null`; strata.d.ts types them `| null`).
pub fn to_js(value: &impl Serialize) -> JsValue {
    value.serialize(&serde_wasm_bindgen::Serializer::new().serialize_missing_as_null(true)).unwrap_or(JsValue::NULL)
}

#[derive(Clone)]
pub struct Reporter {
    element: web_sys::HtmlElement,
    state: Rc<RefCell<State>>,
}

fn now() -> f64 {
    web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now())
}

impl Reporter {
    pub fn new(element: web_sys::HtmlElement) -> Self {
        let state = State { started_at: now(), ..State::default() };
        Self { element, state: Rc::new(RefCell::new(state)) }
    }

    pub fn element(&self) -> &web_sys::HtmlElement {
        &self.element
    }

    /// The latest figures.
    pub fn stats(&self) -> Stats {
        self.state.borrow().stats.clone()
    }

    pub fn set(&self, key: &str, value: &str) {
        let _ = self.element.set_attribute(key, value);
    }

    /// Sends an event once the current frame has returned (a microtask later), so that its
    /// listeners can call the instance's handle, which is busy during the frame.
    pub fn emit(&self, name: &str, detail: &impl Serialize) {
        let detail = to_js(detail);
        let init = web_sys::CustomEventInit::new();
        init.set_detail(&detail);
        if let Ok(event) = web_sys::CustomEvent::new_with_event_init_dict(name, &init) {
            let element = self.element.clone();
            wasm_bindgen_futures::spawn_local(async move {
                let _ = element.dispatch_event(&event);
            });
        }
    }

    /// Shows a failure once: logged, in `data-strata-error`, and as an `error` event. Returns
    /// it as a JS `Error` for a promise to reject with.
    pub fn fail(&self, message: &str) -> JsValue {
        let fresh = self.state.borrow().error.as_deref() != Some(message);
        if fresh {
            self.state.borrow_mut().error = Some(message.to_string());
            log::error!("{message}");
            self.set("data-strata-error", message);
            self.emit("error", &ErrorDetail { message });
        }
        js_sys::Error::new(message).into()
    }

    /// The sink the page's benchmark reports into: a `bench` event at each step, its detail
    /// `{ done, of, figures }` (`figures` once it has finished), and `data-strata-bench`, which
    /// holds `running k/n` and then the figures as JSON; a failure is an `error`.
    pub fn bench_sink(&self) -> BenchSink {
        let me = self.clone();
        Box::new(move |progress| match progress {
            Ok(&MeshBenchProgress::Running { done, of }) => {
                me.set("data-strata-bench", &format!("running {done}/{of}"));
                me.emit("bench", &BenchDetail { done, of, figures: None });
            }
            Ok(MeshBenchProgress::Done(report)) => {
                let json = js_sys::JSON::stringify(&to_js(report)).ok();
                me.set("data-strata-bench", &json.map(String::from).unwrap_or_default());
                me.emit("bench", &BenchDetail { done: report.batches + 1, of: report.batches + 1, figures: Some(report) });
            }
            Err(e) => {
                me.set("data-strata-bench", "failed");
                me.fail(e);
            }
        })
    }

    /// The sink the app reports each frame into.
    pub fn sink(&self) -> FrameSink {
        let me = self.clone();
        Box::new(move |r| me.frame(r))
    }

    fn frame(&self, r: &FrameReport) {
        let p = r.camera.position;
        let stats = Stats {
            frames: r.frames,
            ready: r.ready,
            fps: 1000.0 / r.frame_ms.max(0.1),
            frame_ms: r.frame_ms,
            render_scale: r.render_scale,
            chunks: r.chunks,
            queued: r.queued,
            triangles: r.triangles,
            position: p.to_array(),
            yaw: r.camera.yaw.to_degrees(),
            pitch: r.camera.pitch.to_degrees(),
            edits: r.edits,
            undo_steps: r.undo_steps,
            redo_steps: r.redo_steps,
            saved: r.saved,
        };
        let attributes = [
            ("data-strata-frames", r.frames.to_string()),
            ("data-strata-idle", r.idle.to_string()),
            ("data-strata-position", format!("{:.1},{:.1},{:.1}", p.x, p.y, p.z)),
            ("data-strata-look", format!("{:.1},{:.1}", stats.yaw.rem_euclid(360.0), stats.pitch)),
            ("data-strata-ready", r.ready.to_string()),
            ("data-strata-chunks", r.chunks.to_string()),
            ("data-strata-queued", r.queued.to_string()),
            ("data-strata-triangles", r.triangles.to_string()),
            ("data-strata-undo", r.undo_steps.to_string()),
            ("data-strata-redo", r.redo_steps.to_string()),
            ("data-strata-edits", r.edits.to_string()),
            ("data-strata-hit", r.hit.to_string()),
            ("data-strata-saved", r.saved.to_string()),
            ("data-strata-locked", r.locked.to_string()),
            ("data-strata-motion", if r.motion == MotionMode::Walk { "walk" } else { "fly" }.to_string()),
            ("data-strata-grounded", r.grounded.to_string()),
            ("data-strata-render-scale", format!("{:.2}", r.render_scale)),
            // Where the view begins, in CSS pixels (egui's points): the loading card centres right of it.
            ("data-strata-panel", format!("{:.0}", r.panel_width)),
        ];
        for (k, v) in attributes {
            self.set(k, &v);
        }
        // A storage failure is shown in the panel (the edits stay in memory); pages read it here.
        let storage_error = r.storage_error.map(str::to_string);
        if self.state.borrow().storage_error != storage_error {
            match &storage_error {
                Some(e) => {
                    log::warn!("{e}");
                    self.set("data-strata-storage-error", e);
                }
                None => {
                    let _ = self.element.remove_attribute("data-strata-storage-error");
                }
            }
            self.state.borrow_mut().storage_error = storage_error;
        }
        // Shown, not edited here: another tab or embed edits this world (see the panel's offer).
        match r.read_only {
            Some(why) => self.set("data-strata-read-only", why),
            None => {
                let _ = self.element.remove_attribute("data-strata-read-only");
            }
        }
        if let Some(e) = r.error {
            self.fail(e);
        }
        // Within the click's user activation, so the browser grants it.
        if r.wants_pointer_lock
            && let Ok(Some(canvas)) = self.element.query_selector(":scope > canvas.strata-canvas")
        {
            canvas.request_pointer_lock();
        }
        let (edited, t) = (stats.edits != self.state.borrow().stats.edits, now());
        let progress = (r.chunks, r.queued, r.covered);
        let (send_progress, send_ready, send_stats, started_at) = {
            let mut s = self.state.borrow_mut();
            let send_progress = !s.ready_sent && s.progress != Some(progress);
            s.progress = Some(progress);
            let send_ready = r.ready && !s.ready_sent;
            s.ready_sent |= r.ready;
            let send_stats = t - s.stats_sent_at >= STATS_EVERY_MS;
            if send_stats {
                s.stats_sent_at = t;
            }
            s.stats = stats.clone();
            (send_progress, send_ready, send_stats, s.started_at)
        };
        if send_progress {
            self.emit(
                "progress",
                &Progress { phase: "build", chunks: r.chunks, queued: r.queued, triangles: r.triangles, covered: r.covered },
            );
        }
        if send_ready {
            self.emit("ready", &Ready { chunks: r.chunks, triangles: r.triangles, ms: t - started_at });
        }
        if edited {
            self.emit("edit", &Edit { edits: r.edits, undo_steps: r.undo_steps, redo_steps: r.redo_steps });
        }
        if send_stats {
            self.emit("stats", &stats);
        }
    }
}

#[derive(Serialize)]
struct ErrorDetail<'a> {
    message: &'a str,
}

#[derive(Serialize)]
struct Progress {
    phase: &'static str,
    chunks: usize,
    queued: usize,
    triangles: u64,
    /// The whole view is drawn (coarse first, the detail dissolving in after).
    covered: bool,
}

#[derive(Serialize)]
struct Ready {
    chunks: usize,
    triangles: u64,
    /// Since the instance started (after the wasm arrived).
    ms: f64,
}

#[derive(Serialize)]
#[serde(rename_all = "camelCase")]
struct Edit {
    edits: u64,
    undo_steps: usize,
    redo_steps: usize,
}
