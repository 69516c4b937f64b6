//! The page's one WebGPU device, which every instance on the page draws with. An instance that
//! is destroyed leaves the device running for the others; making and destroying a device per
//! instance cost a second of start-up each and could lock up Chromium's renderer (156) while
//! other instances drew. A device that is lost is replaced for the instances started after.

use eframe::wgpu;
use futures_util::FutureExt;
use futures_util::future::{LocalBoxFuture, Shared};
use js_sys::{Function, Promise, Reflect};
use std::cell::RefCell;
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use strata::gpu::DeviceErrors;
use wasm_bindgen::{JsCast, JsValue};

pub const WHERE_IT_WORKS: &str = "Use a recent Chrome or Edge (113 or later), Safari 26, or Firefox 141 \
    on Windows; on Linux, start Chromium with --enable-unsafe-webgpu --ignore-gpu-blocklist.";

/// The device the page's instances share, with what eframe needs to draw with it.
pub struct PageGpu {
    pub setup: eframe::egui_wgpu::WgpuSetupExisting,
    /// The adapter as the browser describes it (vendor, architecture, description).
    pub adapter_name: String,
    /// Where the device's errors go: each instance subscribes its own log.
    pub errors: DeviceErrors,
    lost: Arc<AtomicBool>,
}

type Starting = Shared<LocalBoxFuture<'static, Result<Rc<PageGpu>, String>>>;

thread_local! {
    static PAGE_GPU: RefCell<Option<Starting>> = const { RefCell::new(None) };
}

/// The page's device, asked for by the first instance and shared by those after (instances
/// that start at once wait for the same one). Fails with one sentence: what is missing, and
/// which browsers work. A failed start, or a device since lost, is asked for again.
pub async fn page_gpu() -> Result<Rc<PageGpu>, String> {
    let starting = PAGE_GPU.with(|slot| {
        let mut slot = slot.borrow_mut();
        let usable = |s: &Starting| match s.peek() {
            Some(Ok(gpu)) => !gpu.lost.load(Ordering::Relaxed),
            Some(Err(_)) => false,
            None => true,
        };
        match slot.as_ref().filter(|s| usable(s)) {
            Some(starting) => starting.clone(),
            None => slot.insert(start().boxed_local().shared()).clone(),
        }
    });
    starting.await
}

async fn start() -> Result<Rc<PageGpu>, String> {
    let adapter_name = check_webgpu().await?;
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::BROWSER_WEBGPU,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let options = wgpu::RequestAdapterOptions { power_preference: wgpu::PowerPreference::HighPerformance, ..Default::default() };
    let adapter = instance.request_adapter(&options).await.map_err(|_| no_adapter())?;
    let (device, queue) = adapter
        .request_device(&strata::gpu::device_descriptor(&adapter))
        .await
        .map_err(|e| format!("Strata could not start on this browser's WebGPU (the GPU refused a device: {e}). {WHERE_IT_WORKS}"))?;
    let errors = DeviceErrors::listen(&device);
    let lost = Arc::new(AtomicBool::new(false));
    let flag = lost.clone();
    device.set_device_lost_callback(move |_, _| flag.store(true, Ordering::Relaxed));
    let setup = eframe::egui_wgpu::WgpuSetupExisting { instance, adapter, device, queue };
    Ok(Rc::new(PageGpu { setup, adapter_name, errors, lost }))
}

fn no_adapter() -> String {
    format!(
        "Strata needs WebGPU, and this browser has it but offered no GPU adapter (WebGPU may be switched off for this GPU, or hardware acceleration disabled). {WHERE_IT_WORKS}"
    )
}

/// Whether the browser has WebGPU and will hand out an adapter; `Ok` names the adapter as the
/// browser describes it (its vendor, architecture and description), `Err` says what is missing.
async fn check_webgpu() -> Result<String, String> {
    let navigator = web_sys::window().ok_or("no browser window is available")?.navigator();
    let gpu = Reflect::get(&navigator, &"gpu".into()).unwrap_or(JsValue::UNDEFINED);
    if gpu.is_undefined() || gpu.is_null() {
        return Err(format!("Strata needs WebGPU, and this browser does not offer it. {WHERE_IT_WORKS}"));
    }
    let request = Reflect::get(&gpu, &"requestAdapter".into()).ok().and_then(|f| f.dyn_into::<Function>().ok()).ok_or_else(no_adapter)?;
    // The adapter the device is asked from (high performance), so its words describe that one.
    let options = js_sys::Object::new();
    Reflect::set(&options, &"powerPreference".into(), &"high-performance".into()).map_err(|_| no_adapter())?;
    let promise = request.call1(&gpu, &options).ok().and_then(|p| p.dyn_into::<Promise>().ok()).ok_or_else(no_adapter)?;
    let adapter = wasm_bindgen_futures::JsFuture::from(promise).await.map_err(|_| no_adapter())?;
    if adapter.is_null() || adapter.is_undefined() {
        return Err(no_adapter());
    }
    let info = Reflect::get(&adapter, &"info".into()).unwrap_or(JsValue::UNDEFINED);
    let field = |k: &str| Reflect::get(&info, &k.into()).ok().and_then(|v| v.as_string()).filter(|v| !v.is_empty());
    Ok(["vendor", "architecture", "description"].iter().filter_map(|k| field(k)).collect::<Vec<_>>().join(" "))
}
