//! The browser entry point: checks for WebGPU, reads URL parameters, starts the app on the
//! page's canvas, and reports progress and failures in the page itself (never only the console).

use crate::app::{StrataApp, wgpu_options};
use crate::density::params::DensityParams;
use crate::save::SavedMarks;
use crate::save::browser::{self, BrowserStorage};
use crate::scene::SceneOptions;
use wasm_bindgen::JsCast;

const WHERE_IT_WORKS: &str = "Use a recent Chrome or Edge (113 or later), Safari 26, or Firefox 141 \
    on Windows; on Linux, start Chromium with --enable-unsafe-webgpu --ignore-gpu-blocklist.";

/// Whether the browser has WebGPU and will hand out an adapter; `Err` says which is missing.
async fn check_webgpu(window: &web_sys::Window) -> Result<(), String> {
    use js_sys::{Function, Promise, Reflect};
    let gpu = Reflect::get(&window.navigator(), &"gpu".into()).unwrap_or(wasm_bindgen::JsValue::UNDEFINED);
    if gpu.is_undefined() || gpu.is_null() {
        return Err(format!("Strata needs WebGPU, and this browser does not offer it. {WHERE_IT_WORKS}"));
    }
    let no_adapter = || {
        format!(
            "Strata needs WebGPU, and this browser has it but offered no GPU adapter (WebGPU may be switched off for this GPU, or hardware acceleration disabled). {WHERE_IT_WORKS}"
        )
    };
    let request = Reflect::get(&gpu, &"requestAdapter".into()).ok().and_then(|f| f.dyn_into::<Function>().ok()).ok_or_else(no_adapter)?;
    let promise = request.call0(&gpu).ok().and_then(|p| p.dyn_into::<Promise>().ok()).ok_or_else(no_adapter)?;
    let adapter = wasm_bindgen_futures::JsFuture::from(promise).await.map_err(|_| no_adapter())?;
    if adapter.is_null() || adapter.is_undefined() {
        return Err(no_adapter());
    }
    Ok(())
}

pub fn start() {
    console_error_panic_hook::set_once();
    let _ = console_log::init_with_level(log::Level::Info);
    wasm_bindgen_futures::spawn_local(async {
        if let Err(message) = run().await {
            show_message(&message);
        }
    });
}

fn body() -> Option<web_sys::HtmlElement> {
    web_sys::window()?.document()?.body()
}

/// Shows a one-sentence failure over the canvas and exposes it to tests.
pub fn show_message(message: &str) {
    log::error!("{message}");
    let Some(document) = web_sys::window().and_then(|w| w.document()) else { return };
    if let Some(el) = document.get_element_by_id("strata-message") {
        el.set_text_content(Some(message));
        let _ = el.set_attribute("data-visible", "true");
    }
    if let Some(body) = body() {
        let _ = body.set_attribute("data-strata-error", message);
    }
}

/// Called once a frame: lets a page (and the browser tests) see that frames are being drawn.
pub fn report_frame(r: &crate::app::FrameReport) {
    let Some(body) = body() else { return };
    let p = r.position;
    let attributes = [
        ("data-strata-frames", r.frames.to_string()),
        ("data-strata-position", format!("{:.1},{:.1},{:.1}", p.x, p.y, p.z)),
        ("data-strata-ready", r.ready.to_string()),
        ("data-strata-triangles", r.triangles.to_string()),
        ("data-strata-undo", r.undo_steps.to_string()),
        ("data-strata-redo", r.redo_steps.to_string()),
        ("data-strata-hit", r.hit.to_string()),
        ("data-strata-saved", r.saved.to_string()),
    ];
    for (k, v) in attributes {
        let _ = body.set_attribute(k, &v);
    }
    // A storage failure is shown in the panel (the edits stay in memory); tests read it here.
    match r.storage_error {
        Some(e) => {
            if body.get_attribute("data-strata-storage-error").as_deref() != Some(e) {
                log::warn!("{e}");
                let _ = body.set_attribute("data-strata-storage-error", e);
            }
        }
        None => {
            let _ = body.remove_attribute("data-strata-storage-error");
        }
    }
    if let Some(e) = r.error {
        show_message(e);
    }
}

/// `?seed=7&density=sphere:radius=20&radius=4`
fn options_from_url(search: &str) -> Result<SceneOptions, String> {
    let params = web_sys::UrlSearchParams::new_with_str(search).map_err(|_| "the page address could not be read".to_string())?;
    let get = |k: &str| params.get(k);
    let mut options = SceneOptions::default();
    let seed = match get("seed") {
        Some(s) => s
            .trim()
            .parse::<u32>()
            .map_err(|_| format!("URL parameter `seed={s}` is not valid: expected a whole number from 0 to 4294967295"))?,
        None => 7,
    };
    options.density =
        DensityParams::parse(get("density").as_deref().unwrap_or("terrain"), seed).map_err(|e| format!("URL parameter `density`: {e}"))?;
    if let Some(r) = get("radius") {
        options.layout.radius = r
            .trim()
            .parse::<i32>()
            .ok()
            .filter(|r| (0..=16).contains(r))
            .ok_or_else(|| format!("URL parameter `radius={r}` is not valid: expected 0 to 16 chunks"))?;
    }
    let keys = js_sys::Array::from(&params.keys().into());
    for k in keys.iter().filter_map(|k| k.as_string()) {
        if !["seed", "density", "radius"].contains(&k.as_str()) {
            return Err(format!("unknown URL parameter `{k}` (Strata takes seed, density and radius)"));
        }
    }
    Ok(options)
}

/// The world the page opens, and its storage: the world saved last in this browser, unless the
/// URL asks for other generation parameters (then a new world with those).
async fn storage(options: &mut SceneOptions, url_sets_world: bool) -> BrowserStorage {
    let db = match browser::open_database().await {
        Ok(db) => db,
        Err(e) => return BrowserStorage::new(None, None, None, SavedMarks::default(), Some(e)),
    };
    match browser::restore(&db).await {
        Some(Ok((id, name, file))) if !url_sets_world || file.header.params == options.density => {
            let marks = SavedMarks::of_file(&file);
            options.density = file.header.params;
            options.world = Some(file);
            BrowserStorage::new(Some(db), Some(id), Some(name), marks, None)
        }
        Some(Err(e)) => BrowserStorage::new(Some(db), None, None, SavedMarks::default(), Some(format!("{e}; a new world was started"))),
        _ => BrowserStorage::new(Some(db), None, None, SavedMarks::default(), None),
    }
}

async fn run() -> Result<(), String> {
    let window = web_sys::window().ok_or("no browser window is available")?;
    check_webgpu(&window).await?;
    let search = window.location().search().unwrap_or_default();
    let mut options = options_from_url(&search)?;
    let url_sets_world = search.contains("seed=") || search.contains("density=");
    let storage = storage(&mut options, url_sets_world).await;
    let document = window.document().ok_or("the page has no document")?;
    let canvas = document
        .get_element_by_id("strata-canvas")
        .and_then(|e| e.dyn_into::<web_sys::HtmlCanvasElement>().ok())
        .ok_or("the page has no <canvas id=\"strata-canvas\">")?;
    let web_options = eframe::WebOptions { wgpu_options: wgpu_options(), ..Default::default() };
    eframe::WebRunner::new()
        .start(canvas, web_options, Box::new(move |cc| Ok(Box::new(StrataApp::new(cc, &options, Box::new(storage))?))))
        .await
        .map_err(|e| {
            let detail = e.as_string().unwrap_or_else(|| format!("{e:?}"));
            format!("Strata could not start on this browser's WebGPU ({detail}). {WHERE_IT_WORKS}")
        })
}
