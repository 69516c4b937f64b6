//! Strata in the browser. `mount(element, options)` starts an instance inside any element of
//! any page and resolves to its `Handle`; `mountPage(element)` is Strata's own page (URL
//! parameters, worlds kept in the browser's storage). Each instance reports through DOM events
//! on its element (`progress`, `ready`, `stats`, `edit`, `error`) and mirrors its state in
//! `data-strata-*` attributes there; nothing is global or tied to an element id.
//! `web/strata.js` wraps this module for pages, with the `<strata-terrain>` element.
#![cfg(target_arch = "wasm32")]

mod gpu;
mod handle;
mod live;
mod promise;
mod report;

use gpu::{PageGpu, WHERE_IT_WORKS};
use handle::Handle;
use report::Reporter;
use std::rc::Rc;
use strata::app::{Hosting, StrataApp};
use strata::bench::MeshBenchApp;
use strata::options::{HostOptions, Keep};
use strata::save::browser::{self, BrowserStorage, ReadWorld};
use strata::save::{HostStorage, SavedMarks, WorldStorage};
use strata::scene::SceneOptions;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

#[wasm_bindgen(start)]
fn start() {
    console_error_panic_hook::set_once();
    let _ = console_log::init_with_level(log::Level::Info);
}

/// Starts Strata inside `element` (a canvas is added to it). `options` is a plain object with
/// any of `seed`, `density`, `radius`, `levels`, `position`, `look`, `storage`, `panel`, `render-scale`,
/// `memory` and `bench` (strings, numbers, booleans or arrays of numbers). Rejects with one sentence,
/// also sent as an `error` event on the element.
#[wasm_bindgen]
pub async fn mount(element: web_sys::HtmlElement, options: JsValue) -> Result<Handle, JsValue> {
    let report = Reporter::new(element.clone());
    let parsed = option_pairs(&options)
        .and_then(|pairs| HostOptions::parse(pairs.iter().map(|(k, v)| (k.as_str(), v.as_str())), |k, v| format!("option `{k}: {v}`")));
    match parsed {
        Ok(host) => launch(element, host, false, report).await,
        Err(e) => Err(report.fail(&e)),
    }
}

/// Strata's own page: the URL's parameters, and the world saved last in this browser.
#[wasm_bindgen(js_name = mountPage)]
pub async fn mount_page(element: web_sys::HtmlElement) -> Result<Handle, JsValue> {
    let report = Reporter::new(element.clone());
    let search = web_sys::window().and_then(|w| w.location().search().ok()).unwrap_or_default();
    let Ok(params) = web_sys::UrlSearchParams::new_with_str(&search) else {
        return Err(report.fail("the page address could not be read"));
    };
    let mut pairs = vec![("storage".to_string(), "browser".to_string())];
    for key in js_sys::Array::from(&params.keys().into()).iter().filter_map(|k| k.as_string()) {
        let value = params.get(&key).unwrap_or_default();
        pairs.push((key, value));
    }
    // A shared world's link: this page's own server, the world and key in the fragment.
    let hash = web_sys::window().and_then(|w| w.location().hash().ok()).unwrap_or_default();
    if hash.contains("world=") {
        let origin = web_sys::window().and_then(|w| w.location().origin().ok()).unwrap_or_default();
        pairs.push(("world".into(), format!("{origin}/{hash}")));
    }
    let url_sets_world = pairs.iter().any(|(k, _)| k == "seed" || k == "density");
    match HostOptions::parse(pairs.iter().map(|(k, v)| (k.as_str(), v.as_str())), |k, v| format!("URL parameter `{k}={v}`")) {
        Ok(host) => launch(element, host, url_sets_world, report).await,
        Err(e) => Err(report.fail(&e)),
    }
}

/// An options object as `(key, text)` pairs: numbers and booleans as text, arrays of numbers
/// joined with commas (`position: [0, 60, 0]`).
fn option_pairs(options: &JsValue) -> Result<Vec<(String, String)>, String> {
    if options.is_undefined() || options.is_null() {
        return Ok(Vec::new());
    }
    if !options.is_object() || options.is_function() || js_sys::Array::is_array(options) {
        return Err("the options must be a plain object, e.g. { seed: 7, radius: 6 }".into());
    }
    let entries = js_sys::Object::entries(options.unchecked_ref());
    let mut pairs = Vec::new();
    for entry in entries.iter() {
        let entry = js_sys::Array::from(&entry);
        // Left out, as a TypeScript caller's `{ seed: undefined }` means.
        if entry.get(1).is_undefined() || entry.get(1).is_null() {
            continue;
        }
        let key = entry.get(0).as_string().unwrap_or_default();
        let text = option_text(&entry.get(1)).map_err(|why| format!("option `{key}` is not valid: {why}"))?;
        pairs.push((key, text));
    }
    Ok(pairs)
}

/// An option's value as text, for the rules in `strata::options`: strings as they are, numbers
/// and booleans written out, lists of numbers joined with commas (`position: [0, 60, 0]`).
fn option_text(value: &JsValue) -> Result<String, &'static str> {
    if let Some(s) = value.as_string() {
        Ok(s)
    } else if let Some(n) = value.as_f64() {
        Ok(n.to_string())
    } else if let Some(b) = value.as_bool() {
        Ok(b.to_string())
    } else if js_sys::Array::is_array(value) {
        let numbers: Option<Vec<String>> = js_sys::Array::from(value).iter().map(|v| v.as_f64().map(|n| n.to_string())).collect();
        numbers.map(|n| n.join(",")).ok_or("expected a list of numbers")
    } else {
        Err("expected a string, a number or a list of numbers")
    }
}

/// A field of an options object as text (see [`option_text`]); `None` when it is left out.
fn option_field(object: &JsValue, key: &str) -> Result<Option<String>, String> {
    match js_sys::Reflect::get(object, &key.into()) {
        Ok(v) if !v.is_undefined() && !v.is_null() => option_text(&v).map(Some).map_err(|why| format!("`{key}` is not valid: {why}")),
        _ => Ok(None),
    }
}

/// The world the page opens, and its storage: the world a link names, or else the world saved
/// last in this browser unless the URL asks for other generation parameters (then a new world
/// with those).
async fn browser_storage(options: &mut SceneOptions, url_sets_world: bool, linked: Option<&str>) -> BrowserStorage {
    let db = match browser::open_database().await {
        Ok(db) => db,
        Err(e) => return BrowserStorage::new(None, None, None, SavedMarks::default(), Some(e)),
    };
    let fresh = |db, e: Option<String>| BrowserStorage::new(Some(db), None, None, SavedMarks::default(), e);
    match browser::restore(&db, linked).await {
        Some((_, ReadWorld::Missing)) if linked.is_some() => {
            let e = "the world in this link is not saved in this browser (it was made in another one); a new world with the link's generation was started";
            fresh(db, Some(e.into()))
        }
        Some((_, ReadWorld::Unreadable(e))) if linked.is_some() => {
            fresh(db, Some(format!("{e}; a new world with the link's generation was started")))
        }
        Some((id, ReadWorld::World { name, file })) if linked.is_some() || !url_sets_world || file.header.params == options.density => {
            let marks = SavedMarks::of_file(&file);
            options.density = file.header.params;
            // A camera in the URL wins over the saved one.
            options.world = Some(*file);
            BrowserStorage::new(Some(db), Some(id), Some(name), marks, None)
        }
        Some((_, ReadWorld::Missing)) => fresh(db, Some(format!("{}; a new world was started", browser::MISSING))),
        Some((_, ReadWorld::Unreadable(e))) => fresh(db, Some(format!("{e}; a new world was started"))),
        _ => fresh(db, None),
    }
}

async fn launch(element: web_sys::HtmlElement, host: HostOptions, url_sets_world: bool, report: Reporter) -> Result<Handle, JsValue> {
    let gpu = match gpu::page_gpu().await {
        Ok(gpu) => gpu,
        Err(e) => return Err(report.fail(&e)),
    };
    if host.bench {
        return launch_bench(element, host, gpu, report).await;
    }
    let mut scene = host.scene();
    // `quality=auto`: the browser's words for the adapter say whether it is software.
    let adapter = gpu.setup.adapter.get_info();
    scene
        .layout
        .get_or_insert_with(|| strata::world::Quality::for_adapter(&adapter, &gpu.adapter_name, &gpu.setup.device.limits()).layout());
    // A shared world comes from its server; the browser's storage keeps it too, but does not
    // pick which world opens.
    let storage: Box<dyn WorldStorage> = match host.keep {
        Keep::Browser if host.shared.is_some() => Box::new(browser_storage(&mut scene, true, None).await),
        Keep::Browser => Box::new(browser_storage(&mut scene, url_sets_world, host.world.as_deref()).await),
        Keep::Host => Box::new(HostStorage::default()),
    };
    let slot = live::Slot::default();
    let sink = {
        let (mut report_sink, slot) = (report.sink(), slot.clone());
        Box::new(move |r: &strata::app::FrameReport| {
            report_sink(r);
            if let Some(session) = slot.borrow_mut().as_mut() {
                session.frame(r);
            }
        })
    };
    let hosting = Hosting { panel: host.panel, render_scale: host.render_scale, sink: Some(sink), shared_device: Some(gpu.errors.clone()) };
    let app: eframe::AppCreator<'static> = Box::new(move |cc| Ok(Box::new(StrataApp::new(cc, &scene, storage, hosting)?)));
    let mut handle = run_app(element, &gpu, report.clone(), true, app).await?;
    handle.share_through(slot);
    if let Some(link) = host.shared {
        handle.open_shared(link);
    }
    Ok(handle)
}

/// `bench=mesh`: the meshing benchmark on this browser's GPU instead of a world; its progress
/// and figures go to the element as `bench` events and the `data-strata-bench` attribute.
async fn launch_bench(element: web_sys::HtmlElement, host: HostOptions, gpu: Rc<PageGpu>, report: Reporter) -> Result<Handle, JsValue> {
    let params = host.params();
    let sink = report.bench_sink();
    let clock = Box::new(|| web_sys::window().and_then(|w| w.performance()).map_or(0.0, |p| p.now()));
    let (adapter, errors) = (gpu.adapter_name.clone(), gpu.errors.clone());
    let app: eframe::AppCreator<'static> =
        Box::new(move |cc| Ok(Box::new(MeshBenchApp::new(cc, params, &adapter, Some(&errors), clock, sink)?)));
    run_app(element, &gpu, report, false, app).await
}

/// Adds the canvas to `element` and starts `app` in it, on the page's device: a world
/// (`world`) or the benchmark.
async fn run_app(
    element: web_sys::HtmlElement,
    gpu: &PageGpu,
    report: Reporter,
    world: bool,
    app: eframe::AppCreator<'static>,
) -> Result<Handle, JsValue> {
    let canvas = match handle::add_canvas(&element) {
        Ok(c) => c,
        Err(e) => return Err(report.fail(&e)),
    };
    let runner = eframe::WebRunner::new();
    let wgpu_options = eframe::egui_wgpu::WgpuConfiguration {
        wgpu_setup: eframe::egui_wgpu::WgpuSetup::Existing(gpu.setup.clone()),
        ..Default::default()
    };
    let web_options = eframe::WebOptions { wgpu_options, ..Default::default() };
    if let Err(e) = runner.start(canvas.clone(), web_options, app).await {
        canvas.remove();
        let detail = e.as_string().unwrap_or_else(|| format!("{e:?}"));
        return Err(report.fail(&format!("Strata could not start on this browser's WebGPU ({detail}). {WHERE_IT_WORKS}")));
    }
    Handle::new(runner, canvas, report, world).map_err(|e| JsValue::from(js_sys::Error::new(&e)))
}
