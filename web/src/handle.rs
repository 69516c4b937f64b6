//! The handle a page holds on one instance: camera, generation, brush, scripted strokes,
//! screenshots, saving and loading, and `destroy()`. Methods that act on the next frame return
//! promises; bad input rejects (or throws) with one sentence and changes nothing.

use crate::live;
use crate::option_field;
use crate::promise::Settle;
use crate::report::Reporter;
use js_sys::{Promise, Uint8Array};
use strata::app::{Command, Reply, Screenshot, StrataApp};
use strata::density::params::DensityParams;
use strata::edit::brush::{Brush, BrushMode, BrushShape};
use strata::edit::script::{self, ScriptedStroke};
use strata::material::Material;
use strata::options;
use strata::save::WorldRequest;
use strata_core::share::link::ShareLink;
use wasm_bindgen::JsCast;
use wasm_bindgen::prelude::*;

/// Adds the canvas an instance draws on, filling `element`.
pub fn add_canvas(element: &web_sys::HtmlElement) -> Result<web_sys::HtmlCanvasElement, String> {
    let document = element.owner_document().ok_or("the element is not in a document")?;
    let canvas: web_sys::HtmlCanvasElement =
        document.create_element("canvas").ok().and_then(|c| c.dyn_into().ok()).ok_or("a canvas could not be made")?;
    let style = canvas.style();
    for (k, v) in [("display", "block"), ("width", "100%"), ("height", "100%"), ("outline", "none"), ("touch-action", "none")] {
        let _ = style.set_property(k, v);
    }
    canvas.set_class_name("strata-canvas");
    element.append_child(&canvas).map_err(|_| "the canvas could not be added to the element")?;
    Ok(canvas)
}

/// While the mouse is captured (pointer lock, asked for by a click on the view and released
/// by Esc), its movement looks around and the brush works at the centre.
fn follow_captured_mouse(runner: &eframe::WebRunner, canvas: &web_sys::HtmlCanvasElement) -> Result<(), JsValue> {
    let document = canvas.owner_document().ok_or("the canvas is not in a document")?;
    let locked = {
        let (document, canvas) = (document.clone(), canvas.clone());
        move || document.pointer_lock_element().is_some_and(|e| e == **canvas)
    };
    let is_locked = locked.clone();
    runner.add_event_listener(&document, "pointerlockchange", move |_: web_sys::Event, runner| {
        runner.app_mut::<StrataApp>().set_pointer_locked(is_locked());
    })?;
    runner.add_event_listener(&document, "mousemove", move |e: web_sys::MouseEvent, runner| {
        if locked() {
            runner.app_mut::<StrataApp>().look(e.movement_x() as f32, e.movement_y() as f32);
        }
    })?;
    Ok(())
}

/// One running instance.
#[wasm_bindgen]
pub struct Handle {
    runner: Option<eframe::WebRunner>,
    canvas: web_sys::HtmlCanvasElement,
    report: Reporter,
    /// Whether the runner runs a world (a `StrataApp`) and not the benchmark.
    world: bool,
    /// The shared world's live session, once there is one.
    live: live::Slot,
}

/// The app inside a runner, or why there is none.
fn app_of(runner: Option<&eframe::WebRunner>, world: bool) -> Result<std::cell::RefMut<'_, StrataApp>, String> {
    if !world {
        return Err("this Strata instance runs the meshing benchmark, which shows no world".into());
    }
    let runner = runner.ok_or("this Strata instance was destroyed")?;
    runner.app_mut::<StrataApp>().ok_or_else(|| "this Strata instance stopped after an error".into())
}

/// A promise and the reply that settles it; `finish` turns the app's answer into its value.
/// A reply dropped unanswered (the instance destroyed first) rejects it.
fn promise<T: 'static>(finish: impl FnOnce(T) -> Result<JsValue, String> + 'static) -> (Promise, Reply<T>) {
    let (promise, settle) = Settle::new();
    let Some(settle) = settle else {
        return (promise, Box::new(|_| {}));
    };
    let reply: Reply<T> = Box::new(move |answer| match answer.and_then(finish) {
        Ok(v) => settle.resolve(&v),
        Err(e) => settle.reject(&e),
    });
    (promise, reply)
}

fn rejected(message: &str) -> Promise {
    Promise::reject(&js_sys::Error::new(message))
}

/// A brush given in part; the rest is the default brush.
#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct BrushOptions {
    mode: Option<BrushMode>,
    shape: Option<BrushShape>,
    radius: Option<f32>,
    strength: Option<f32>,
    falloff: Option<f32>,
    material: Option<Material>,
}

impl Handle {
    /// `world`: the runner runs a world (a `StrataApp`), not the benchmark, which takes no
    /// commands and no mouse.
    pub fn new(runner: eframe::WebRunner, canvas: web_sys::HtmlCanvasElement, report: Reporter, world: bool) -> Result<Self, String> {
        if world {
            follow_captured_mouse(&runner, &canvas).map_err(|_| "the mouse could not be listened to".to_string())?;
        }
        Ok(Self { runner: Some(runner), canvas, report, world, live: live::Slot::default() })
    }

    /// The slot the frame sink hands the person's frames to.
    pub fn share_through(&mut self, slot: live::Slot) {
        self.live = slot;
    }

    /// Opens a shared world live (its link came with the page or the options).
    pub fn open_shared(&self, link: ShareLink) {
        if let Some(runner) = &self.runner {
            live::start(&self.live, link, runner.clone(), self.report.clone());
        }
    }

    /// Hands a command to the app for its next frame.
    fn send(&self, command: Command) -> Result<(), String> {
        app_of(self.runner.as_ref(), self.world)?.command(command);
        Ok(())
    }

    fn ask<T: 'static>(
        &self,
        command: impl FnOnce(Reply<T>) -> Command,
        finish: impl FnOnce(T) -> Result<JsValue, String> + 'static,
    ) -> Promise {
        let (promise, reply) = promise(finish);
        match self.send(command(reply)) {
            Ok(()) => promise,
            Err(e) => rejected(&e),
        }
    }
}

#[wasm_bindgen]
impl Handle {
    /// Stops the instance: frees its GPU resources and listeners and removes its canvas.
    /// Other instances on the page go on.
    pub fn destroy(&mut self) {
        let Some(runner) = self.runner.take() else {
            return;
        };
        if let Some(session) = self.live.borrow_mut().take() {
            session.close();
        }
        self.canvas.remove();
        let _ = self.report.element().set_attribute("data-strata-destroyed", "true");
        let canvas = self.canvas.clone();
        // A call from inside the instance's frame (a script the app calls out to) would find
        // the runner busy: it stops once that frame has returned. The page's device goes on
        // for the other instances (see gpu.rs); the world's buffers and the canvas let go of
        // it now rather than at the page's next garbage collection.
        wasm_bindgen_futures::spawn_local(async move {
            if let Some(mut app) = runner.app_mut::<StrataApp>() {
                app.destroy_gpu();
            }
            runner.destroy();
            if let Ok(Some(context)) = canvas.get_context("webgpu") {
                let unconfigure =
                    js_sys::Reflect::get(&context, &"unconfigure".into()).ok().and_then(|f| f.dyn_into::<js_sys::Function>().ok());
                if let Some(unconfigure) = unconfigure {
                    let _ = unconfigure.call0(&context);
                }
            }
        });
    }

    /// Moves the camera: `{ position: [x, y, z] or "x,y,z", look: [yaw, pitch] or "yaw,pitch" }`
    /// (degrees; either may be left out). Throws on a bad value.
    #[wasm_bindgen(js_name = setCamera)]
    pub fn set_camera(&self, camera: JsValue) -> Result<(), JsValue> {
        let position = option_field(&camera, "position")
            .map_err(|e| bad(&format!("camera {e}")))?
            .map(|p| options::position(&p).map_err(|why| bad(&format!("camera position `{p}` is not valid: {why}"))))
            .transpose()?;
        let look = option_field(&camera, "look")
            .map_err(|e| bad(&format!("camera {e}")))?
            .map(|l| options::look(&l).map_err(|why| bad(&format!("camera look `{l}` is not valid: {why}"))))
            .transpose()?;
        self.send(Command::Camera { position, look }).map_err(|e| bad(&e))
    }

    /// New generation parameters, `{ seed, density }`; rejects once the world has edits.
    #[wasm_bindgen(js_name = setParams)]
    pub fn set_params(&self, params: JsValue) -> Promise {
        let (seed, spec) = match (option_field(&params, "seed"), option_field(&params, "density")) {
            (Ok(seed), Ok(spec)) => (seed, spec.unwrap_or_else(|| "terrain".into())),
            (Err(e), _) | (_, Err(e)) => return rejected(&e),
        };
        let seed = match seed.map(|s| options::seed(&s)).transpose() {
            Ok(s) => s.unwrap_or(7),
            Err(why) => return rejected(&format!("seed is not valid: {why}")),
        };
        match DensityParams::parse(&spec, seed) {
            Ok(p) => self.ask(|reply| Command::Params(p, reply), |()| Ok(JsValue::UNDEFINED)),
            Err(e) => rejected(&e.to_string()),
        }
    }

    /// Chooses the brush: `{ mode: "raise" | "dig" | "smooth" | "flatten" | "paint", shape:
    /// "sphere" | "cube", radius, strength, falloff, material: "grass" | "rock" | "dirt" | "sand" | "snow"
    /// | "auto" }` (left-out fields take the defaults; a left-out material stays as it was).
    #[wasm_bindgen(js_name = setBrush)]
    pub fn set_brush(&self, brush: JsValue) -> Result<(), JsValue> {
        let given: BrushOptions = plain_data(&brush).map_err(|e| bad(&format!("the brush is not valid: {e}")))?;
        let d = Brush::default();
        let b = Brush {
            mode: given.mode.unwrap_or(d.mode),
            shape: given.shape.unwrap_or(d.shape),
            radius: given.radius.unwrap_or(d.radius),
            strength: given.strength.unwrap_or(d.strength),
            falloff: given.falloff.unwrap_or(d.falloff),
        };
        if let Some(why) = b.problem() {
            return Err(bad(&format!("the brush is not valid: it needs {why}")));
        }
        self.send(Command::Brush(b, given.material)).map_err(|e| bad(&e))
    }

    /// Applies scripted strokes (the same list as `strata --edits`); resolves once they show.
    #[wasm_bindgen(js_name = applyStrokes)]
    pub fn apply_strokes(&self, strokes: JsValue) -> Promise {
        let strokes: Vec<ScriptedStroke> = match plain_data(&strokes) {
            Ok(s) => s,
            Err(e) => return rejected(&format!("the strokes are not a valid list of strokes: {e}")),
        };
        if let Err((index, why)) = script::check(&strokes) {
            return rejected(&format!("stroke {index} is not valid: it needs {why}"));
        }
        // A shared world's strokes are the server's to apply: they come back as its patches.
        if let Some(session) = self.live.borrow_mut().as_mut() {
            return session.strokes(strokes);
        }
        self.ask(|reply| Command::Strokes(strokes, reply), |()| Ok(JsValue::UNDEFINED))
    }

    /// Shares the world through the server this page came from: its file goes there, and the
    /// instance goes on live on it. Resolves to `{ world, edit, view }` (the two links); rejects
    /// with one sentence when the page has no Strata server behind it.
    pub fn share(&self) -> Promise {
        let (runner, world, slot, report) = (self.runner.clone(), self.world, self.live.clone(), self.report.clone());
        let future = async move {
            let (saved, reply) = promise(|bytes: Vec<u8>| Ok(Uint8Array::from(bytes.as_slice()).into()));
            app_of(runner.as_ref(), world).map_err(|e| bad(&e))?.command(Command::Save(reply));
            let bytes = wasm_bindgen_futures::JsFuture::from(saved).await?;
            let window = web_sys::window().ok_or_else(|| bad("there is no window"))?;
            let origin = window.location().origin().map_err(|_| bad("the page's address could not be read"))?;
            let init = web_sys::RequestInit::new();
            init.set_method("POST");
            init.set_body(&bytes);
            let unreachable = "the world could not be shared: this page is not served by a Strata server (start one with `strata serve --web dist`, as scripts/serve.sh does)";
            let response = wasm_bindgen_futures::JsFuture::from(window.fetch_with_str_and_init(&format!("{origin}/api/worlds"), &init))
                .await
                .map_err(|_| bad(unreachable))?;
            let response: web_sys::Response = response.dyn_into().map_err(|_| bad(unreachable))?;
            let text =
                wasm_bindgen_futures::JsFuture::from(response.text().map_err(|_| bad(unreachable))?).await?.as_string().unwrap_or_default();
            if !response.ok() {
                let why = if response.status() == 404 || response.status() == 405 { unreachable.to_string() } else { text };
                return Err(bad(&why));
            }
            let links = js_sys::JSON::parse(&text).map_err(|_| bad(unreachable))?;
            let edit = js_sys::Reflect::get(&links, &"edit".into()).ok().and_then(|v| v.as_string()).unwrap_or_default();
            let link = ShareLink::parse(&edit).map_err(|e| bad(&format!("the server answered a link that {e}")))?;
            // Destroyed while the world was on its way: the world is shared, this instance is not live.
            let runner = runner.filter(|r| r.app_mut::<StrataApp>().is_some()).ok_or_else(|| bad(crate::promise::DESTROYED))?;
            live::start(&slot, link, runner, report);
            Ok(links)
        };
        wasm_bindgen_futures::future_to_promise(future)
    }

    /// The next frame's terrain view as a PNG `Blob`.
    pub fn screenshot(&self) -> Promise {
        self.ask(Command::Screenshot, |shot: Screenshot| png(&shot).map_err(|_| "the screenshot could not be encoded".to_string()))
    }

    /// With `storage: "browser"`, a world another tab (or embed) edits is only shown here (the
    /// element's `data-strata-read-only` says why): this asks that tab to save and hand it over;
    /// the attribute goes once this instance edits it, read again as the other left it.
    #[wasm_bindgen(js_name = takeOver)]
    pub fn take_over(&self) -> Promise {
        self.ask(|reply| Command::Handover(WorldRequest::TakeOver, reply), |()| Ok(JsValue::UNDEFINED))
    }

    /// Goes on with the world as shown here as a new world of its own, which this instance edits.
    #[wasm_bindgen(js_name = openCopy)]
    pub fn open_copy(&self) -> Promise {
        self.ask(|reply| Command::Handover(WorldRequest::OpenCopy, reply), |()| Ok(JsValue::UNDEFINED))
    }

    /// The world as a `.strata` file's bytes, in a `Blob` (every edit included).
    pub fn save(&self) -> Promise {
        self.ask(Command::Save, |bytes: Vec<u8>| blob(&bytes).map_err(|_| "the world could not be packed into a Blob".to_string()))
    }

    /// Opens a world file (a `Blob`, an `ArrayBuffer` or a `Uint8Array`) in place of the world.
    /// While the world has edits that are not saved it refuses, in one sentence, unless
    /// `options` is `{ discard: true }`.
    pub fn load(&self, file: JsValue, options: JsValue) -> Promise {
        let discard_unsaved = match option_field(&options, "discard") {
            Ok(None) => false,
            Ok(Some(d)) if d == "true" || d == "false" => d == "true",
            Ok(Some(d)) => return rejected(&format!("`discard` is not valid: expected true or false, not `{d}`")),
            Err(e) => return rejected(&e),
        };
        let bytes = if let Some(b) = file.dyn_ref::<web_sys::Blob>() {
            b.array_buffer()
        } else if file.is_instance_of::<js_sys::ArrayBuffer>() || file.is_instance_of::<Uint8Array>() {
            Promise::resolve(&file)
        } else {
            return rejected("load takes a Blob, an ArrayBuffer or a Uint8Array holding a .strata file");
        };
        let (this, world) = (self.runner.clone(), self.world);
        let future = async move {
            let buffer = wasm_bindgen_futures::JsFuture::from(bytes).await.map_err(|_| bad("the file could not be read"))?;
            let bytes = Uint8Array::new(&buffer).to_vec();
            let (promise, reply) = promise(|()| Ok(JsValue::UNDEFINED));
            app_of(this.as_ref(), world).map_err(|e| bad(&e))?.command(Command::Open { bytes, discard_unsaved, reply });
            wasm_bindgen_futures::JsFuture::from(promise).await
        };
        wasm_bindgen_futures::future_to_promise(future)
    }

    /// The query string (without `?`) of a link that reproduces this view.
    #[wasm_bindgen(js_name = viewQuery)]
    pub fn view_query(&self) -> Result<String, JsValue> {
        Ok(app_of(self.runner.as_ref(), self.world).map_err(|e| bad(&e))?.view_query())
    }

    /// The latest figures (as the `stats` event carries them).
    pub fn stats(&self) -> JsValue {
        crate::report::to_js(&self.report.stats())
    }
}

/// Plain data from script as `T`, read through JSON as the CLI reads a strokes file: a field
/// `T` does not know (a misspelt one) is refused, where serde-wasm-bindgen would pass over it, and
/// one left `undefined` counts as left out.
fn plain_data<T: serde::de::DeserializeOwned>(value: &JsValue) -> Result<T, String> {
    let text = js_sys::JSON::stringify(value).ok().and_then(|t| t.as_string()).ok_or("expected plain data (an object or a list)")?;
    let data: serde_json::Value = serde_json::from_str(&text).map_err(|_| "expected plain data (an object or a list)")?;
    // From a `Value`, serde_json's errors name the field without a line and column.
    serde_json::from_value(data).map_err(|e| e.to_string())
}

fn bad(message: &str) -> JsValue {
    js_sys::Error::new(message).into()
}

fn blob(bytes: &[u8]) -> Result<JsValue, JsValue> {
    let parts = js_sys::Array::of1(&Uint8Array::from(bytes));
    let options = web_sys::BlobPropertyBag::new();
    options.set_type("application/octet-stream");
    Ok(web_sys::Blob::new_with_u8_array_sequence_and_options(&parts, &options)?.into())
}

/// Encodes RGBA rows as a PNG `Blob` with the browser's own encoder.
fn png(shot: &Screenshot) -> Result<JsValue, JsValue> {
    let data = web_sys::ImageData::new_with_u8_clamped_array_and_sh(wasm_bindgen::Clamped(&shot.rgba), shot.width, shot.height)?;
    let canvas = web_sys::OffscreenCanvas::new(shot.width, shot.height)?;
    let context: web_sys::OffscreenCanvasRenderingContext2d = canvas.get_context("2d")?.ok_or_else(|| bad("no 2D context"))?.dyn_into()?;
    context.put_image_data(&data, 0.0, 0.0)?;
    let options = web_sys::ImageEncodeOptions::new();
    options.set_type("image/png");
    Ok(canvas.convert_to_blob_with_options(&options)?.into())
}
