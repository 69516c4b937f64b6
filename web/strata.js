// Strata for any page: `mount(element, options)` starts an infinite, editable terrain inside
// an element and resolves to its handle; `<strata-terrain seed="7" radius="6">` does the same
// declaratively. One script tag loads it:
//
//   <script type="module" src="https://…/strata.js"></script>
//   <strata-terrain seed="7" radius="4" style="height: 400px"></strata-terrain>
//
// Events on the element: `progress` (detail.phase "download", then "build"), `ready`, `stats`,
// `edit`, `error` (detail.message, one sentence); with `bench="mesh"`, `bench` instead of a world. Works under a strict Content-Security-Policy
// (`script-src 'self' 'wasm-unsafe-eval'`): no inline script, no eval, styles set through CSSOM.

import init, * as wasm from './strata-web.js';

/**
 * The SHA-384 of the wasm built beside this file, as Subresource Integrity writes it
 * ("sha384-…"). scripts/wasm-integrity.sh (Trunk's post-build hook) writes it into the built
 * copy; the source keeps null, and a wasm fetched without it is not checked. So a page that
 * pins this script with `integrity` pins the wasm too.
 */
const WASM_INTEGRITY = null;

const downloads = new Set();
/** Elements that show an instance (or are starting one): one each. */
const hosts = new WeakSet();
let loading;

/**
 * Where the wasm is: beside this module (the literal `new URL('./…', import.meta.url)` is also
 * what bundlers look for to ship the file), or in the folder `baseUrl` names (a CDN, or where a
 * bundler put it), relative to the page.
 */
function wasmUrl(baseUrl) {
  if (baseUrl === undefined || baseUrl === null) return new URL('./strata-web_bg.wasm', import.meta.url);
  try {
    const folder = new URL(String(baseUrl), document.baseURI);
    if (!folder.pathname.endsWith('/')) folder.pathname += '/';
    return new URL('strata-web_bg.wasm', folder);
  } catch {
    throw new Error(`option \`baseUrl: ${baseUrl}\` is not valid: expected the URL of the folder that holds strata-web_bg.wasm`);
  }
}

/** SHA-384 in Subresource Integrity's form. */
async function integrityOf(bytes) {
  const digest = new Uint8Array(await crypto.subtle.digest('SHA-384', bytes));
  return `sha384-${btoa(String.fromCharCode(...digest))}`;
}

/**
 * Downloads, checks and starts the WebAssembly once for the page, reporting its progress. It
 * compiles as it arrives, but runs only once its SHA-384 is the one this build carries.
 */
function load(baseUrl) {
  const url = wasmUrl(baseUrl);
  if (!loading) {
    loading = download(url);
    loading.url = url.href;
    // A failed download may be tried again by the next instance (another baseUrl, the network back).
    loading.catch(() => { loading = undefined; });
  } else if (loading.url !== url.href) {
    console.warn(`Strata's WebAssembly is already loading from ${loading.url}: every instance on a page runs the first one's, not ${url.href}.`);
  }
  return loading;
}

async function download(url) {
  const where = `Strata's WebAssembly from ${url}`;
  // Vite's cache of pre-bundled dependencies (node_modules/.vite/deps/ by default), whatever the
  // dev server then answers for the missing file (its fallback page, or a 404).
  if (/\/\.vite[\w-]*\/deps\//.test(url.pathname)) {
    throw new Error("Vite's dependency pre-bundling moved strata.js away from its wasm: add optimizeDeps: { exclude: ['strata-terrain'] } to vite.config.js (Vite 8 and later need nothing).");
  }
  if (WASM_INTEGRITY && !globalThis.crypto?.subtle) {
    throw new Error('Strata needs a secure context (https, or http on localhost) to check its WebAssembly.');
  }
  let response;
  try {
    response = await fetch(url);
  } catch {
    throw new Error(`${where} could not be downloaded: the network failed, or that server (another origin) does not allow this page with CORS (Access-Control-Allow-Origin).`);
  }
  if (!response.ok) {
    const status = `${response.status}${response.statusText ? ` ${response.statusText}` : ''}`;
    throw new Error(`${where} could not be downloaded (${status}); check that strata-web_bg.wasm is served beside strata.js, or set baseUrl to its folder.`);
  }
  const total = Number(response.headers.get('content-length')) || 0;
  // One copy of the stream compiles as it arrives; the other is read whole, for the checks (a
  // compile that fails part way stops reading its copy).
  const [toCompile, toCheck] = response.body ? response.body.tee() : [null, null];
  let compileError;
  const compiled = WebAssembly.compileStreaming(new Response(toCompile, { headers: { 'content-type': 'application/wasm' } }))
    .catch((e) => { compileError = e; });
  const parts = [];
  let loaded = 0;
  try {
    const reader = toCheck?.getReader();
    for (let part = await reader?.read(); part && !part.done; part = await reader.read()) {
      parts.push(part.value);
      loaded += part.value.byteLength;
      for (const report of downloads) report(loaded, total);
    }
  } catch {
    throw new Error(`${where} was cut off while downloading; reload the page to try again.`);
  }
  const bytes = new Uint8Array(loaded);
  let at = 0;
  for (const part of parts) {
    bytes.set(part, at);
    at += part.byteLength;
  }
  // "\0asm": a page or an error served in the wasm's place (a bundler's fallback, a proxy).
  if (String.fromCharCode(...bytes.subarray(0, 4)) !== '\0asm') {
    throw new Error(`${where} is not WebAssembly (it came as ${response.headers.get('content-type') ?? 'no type'}); serve strata-web_bg.wasm beside strata.js, or set baseUrl to its folder.`);
  }
  if (WASM_INTEGRITY && await integrityOf(bytes) !== WASM_INTEGRITY) {
    throw new Error(`${where} is not the one this strata.js was built with (its SHA-384 differs: a changed or damaged file, or another version's), so it was not run.`);
  }
  const module = await compiled;
  if (!module) throw new Error(`${where} could not be compiled by this browser (${String(compileError?.message ?? compileError).replace(/\.$/, '')}).`);
  await init({ module_or_path: module });
}

function style(element, properties) {
  for (const [k, v] of Object.entries(properties)) element.style.setProperty(k, v);
}

/** The loading bar and the message box an instance shows over its view (right of its panel). */
function overlay(element) {
  if (getComputedStyle(element).position === 'static') style(element, { position: 'relative' });
  const box = document.createElement('div');
  box.className = 'strata-overlay';
  style(box, {
    position: 'absolute', inset: '0', display: 'flex', 'flex-direction': 'column', 'align-items': 'center',
    'justify-content': 'center', gap: '0.6em', 'pointer-events': 'none', font: '15px system-ui, sans-serif',
    color: '#e8edf2', 'text-shadow': '0 1px 3px #000a',
  });
  const label = document.createElement('div');
  label.className = 'strata-progress-label';
  label.textContent = 'Downloading Strata…';
  const bar = document.createElement('progress');
  bar.className = 'strata-progress';
  bar.max = 1;
  bar.value = 0;
  style(bar, { height: '0.6em' });
  const message = document.createElement('div');
  message.className = 'strata-message';
  message.setAttribute('role', 'alert');
  style(message, {
    display: 'none', 'max-width': '34em', margin: '1em', padding: '1.2em 1.6em', 'border-radius': '10px',
    background: '#f6efe4', color: '#2a1d12', 'text-shadow': 'none', 'line-height': '1.5', 'pointer-events': 'auto',
    'box-shadow': '0 8px 30px #0006',
  });
  const card = document.createElement('div');
  card.className = 'strata-progress-card';
  style(card, {
    display: 'flex', 'flex-direction': 'column', 'align-items': 'center', gap: '0.6em', padding: '0.9em 1.4em',
    'border-radius': '10px', background: '#101820b3', width: 'min(24em, 80%)',
  });
  style(bar, { width: '100%' });
  card.append(label, bar);
  box.append(card, message);
  element.append(box);

  const show = (fraction, text) => {
    bar.value = Math.max(bar.value, Math.min(1, fraction));
    label.textContent = text;
  };
  // The box starts where the view does: right of the open panel, whose width the instance
  // reports each frame (CSS pixels).
  const place = () => style(box, { left: `${Number(element.dataset.strataPanel) || 0}px` });
  const listeners = {
    progress: ({ detail }) => {
      place();
      if (detail.phase === 'download') {
        const part = detail.total ? detail.loaded / detail.total : 0;
        show(0.3 * part, `Downloading Strata… ${(detail.loaded / 1e6).toFixed(1)} MB`);
      } else {
        const all = detail.chunks + detail.queued;
        show(0.3 + 0.7 * (all ? detail.chunks / all : 0), `Building the terrain… ${detail.chunks} of ${all} chunks`);
      }
    },
    ready: () => style(box, { display: 'none' }),
    bench: () => style(box, { display: 'none' }),
    error: ({ detail }) => {
      place();
      style(box, { display: 'flex' });
      style(card, { display: 'none' });
      message.textContent = detail.message;
      style(message, { display: 'block' });
      if (/device was lost/.test(detail.message)) {
        const reload = document.createElement('button');
        reload.textContent = 'Reload';
        reload.addEventListener('click', () => location.reload());
        message.append(document.createElement('br'), reload);
      }
    },
  };
  for (const [name, f] of Object.entries(listeners)) element.addEventListener(name, f);
  return () => {
    for (const [name, f] of Object.entries(listeners)) element.removeEventListener(name, f);
    box.remove();
  };
}

function fail(element, message) {
  element.setAttribute('data-strata-error', message);
  element.dispatchEvent(new CustomEvent('error', { detail: { message } }));
  return new Error(message);
}

async function start(element, baseUrl, begin) {
  if (!(element instanceof HTMLElement)) throw new TypeError('Strata needs an element to draw in, e.g. mount(document.querySelector("#terrain"))');
  // Refused without an `error` event, which would put an error card over the running instance.
  if (hosts.has(element)) throw new Error('this element already shows Strata: destroy its handle before mounting another');
  hosts.add(element);
  // The element may have shown an instance before (a restart, mount after destroy, or after a
  // failed start, whose message box goes now).
  element.removeAttribute('data-strata-destroyed');
  for (const old of element.querySelectorAll(':scope > .strata-overlay')) old.remove();
  const removeOverlay = overlay(element);
  const report = (loaded, total) => element.dispatchEvent(new CustomEvent('progress', { detail: { phase: 'download', loaded, total } }));
  downloads.add(report);
  try {
    await load(baseUrl);
  } catch (e) {
    hosts.delete(element);
    throw fail(element, e.message);
  } finally {
    downloads.delete(report);
  }
  let handle;
  try {
    handle = await begin();
  } catch (e) {
    // The wasm has said why (an `error` event, a one-sentence Error).
    hosts.delete(element);
    throw e;
  }
  const destroy = handle.destroy.bind(handle);
  handle.destroy = () => {
    removeOverlay();
    destroy();
    hosts.delete(element);
  };
  return handle;
}

/**
 * Starts Strata inside `element`. Options (all optional): seed, density ("terrain",
 * "sphere:radius=20", …), quality ("auto": "fine" on a hardware GPU, "standard" on a software
 * one), radius (full-detail chunks, 0–16, over the quality's), levels (coarser levels of detail
 * beyond them, 0–12; with any, the radius is 3 or more), position ([x, y, z]), look ([yaw, pitch] in
 * degrees), storage ("none", or "browser" to keep the world in this browser), panel (left out,
 * open where the view is 700 px wide or more and collapsed behind a button where it is
 * narrower; true opens it, false hides it), "render-scale" ("auto" or 0.25–1), memory ("normal", about 100 MiB of
 * GPU memory, or "small", about 38 MiB), baseUrl (the folder that holds strata-web_bg.wasm, when
 * not beside this file: a CDN, or where a bundler put it; the page's first instance loads the
 * wasm, for all). A bad option rejects with one sentence and sends an `error` event.
 */
export function mount(element, options = {}) {
  let baseUrl;
  // `baseUrl` is this file's to read (where the wasm is); the rest are the instance's.
  if (options && typeof options === 'object' && 'baseUrl' in options) ({ baseUrl, ...options } = options);
  return start(element, baseUrl, () => wasm.mount(element, options));
}

/** Strata's own page: URL parameters, and the world kept in this browser. */
export function mountPage(element) {
  return start(element, undefined, () => wasm.mountPage(element));
}

/** Whether every edit of the element's instance is in the browser's storage within `ms`. */
async function savedWithin(element, ms) {
  for (const end = Date.now() + ms; Date.now() < end; await new Promise((ok) => setTimeout(ok, 100))) {
    if (element.dataset.strataSaved === 'true') return true;
  }
  return false;
}

const ATTRIBUTES = ['seed', 'density', 'quality', 'radius', 'levels', 'position', 'look', 'storage', 'panel', 'render-scale', 'memory', 'bench', 'world'];
/** Where the wasm is (`mount`'s baseUrl): read as an instance starts, and no reason to restart one. */
const BASE_URL = 'base-url';

/** `<strata-terrain>`: its attributes are `mount`'s options (`base-url` for baseUrl), reflected as properties. */
export class StrataTerrain extends HTMLElement {
  static observedAttributes = ATTRIBUTES;
  #handle = null;
  #mounting = null;
  /** Settles once an instance stopped while starting is gone: the next one waits for it. */
  #stopped = Promise.resolve();
  #restart = false;
  /** The attributes changed since the last restart (see attributeChangedCallback). */
  #changed = new Set();
  /** Set while the element puts back an attribute it refused, so that is not a change. */
  #reverting = false;
  /** Whether the current mount has read its options (see #start). */
  #begun = false;

  /** The instance's handle once it runs (see `mount`), else null. */
  get handle() {
    return this.#handle;
  }

  /** Resolves to the handle once the instance runs (null if it could not start). */
  get started() {
    return this.#mounting ?? Promise.resolve(null);
  }

  connectedCallback() {
    if (getComputedStyle(this).display === 'inline') style(this, { display: 'block' });
    // Moved in the page (taken out and put back in one task): the instance goes on.
    if (!this.#mounting) this.#start();
  }

  disconnectedCallback() {
    queueMicrotask(() => {
      if (!this.isConnected) this.#stop();
    });
  }

  attributeChangedCallback(name, old, value) {
    if (!this.#mounting || old === value || this.#reverting) return;
    if (this.#handle && (name === 'position' || name === 'look') && value !== null) {
      try {
        this.#handle.setCamera({ [name]: value });
      } catch (e) {
        fail(this, e.message);
      }
      return;
    }
    // A mount that has not begun reads the change as it begins.
    if (!this.#begun) return;
    // Seed and density are the world's: applied in place, and refused (the attribute put back)
    // once the world has edits, as setParams is.
    if (this.#handle && (name === 'seed' || name === 'density')) {
      const params = { seed: this.getAttribute('seed') ?? undefined, density: this.getAttribute('density') ?? undefined };
      this.#handle.setParams(params).catch((e) => {
        this.#reverting = true;
        if (old === null) this.removeAttribute(name);
        else this.setAttribute(name, old);
        this.#reverting = false;
        fail(this, e.message);
      });
      return;
    }
    // Other options make a new instance, which the world goes over to unless the change is
    // of which world (a shared one's link) or of no world (the benchmark); several changes in
    // one task make one.
    this.#changed.add(name);
    if (this.#restart) return;
    this.#restart = true;
    queueMicrotask(async () => {
      const carried = await this.#carry();
      this.#changed.clear();
      this.#restart = false;
      this.#stop();
      if (this.isConnected) this.#start(carried);
    });
  }

  /**
   * The world file the next instance opens in place of a new world: none for a change of which
   * world (or of none, the benchmark), or when the browser's storage holds every edit (the
   * next instance opens it from there).
   */
  async #carry() {
    if (!this.#handle || this.#changed.has('world') || this.#changed.has('bench')) return null;
    const stored = this.getAttribute('storage') === 'browser' && !this.#changed.has('storage');
    if (stored && await savedWithin(this, 10_000)) return null;
    return this.#handle.save().catch(() => null);
  }

  /** `carried`: a world file for the new instance to open (see #carry). */
  #start(carried = null) {
    this.removeAttribute('data-strata-error');
    // The options are read as the mount begins, so attributes set in the same task as the
    // element's insertion start one instance with them, not one to throw away.
    const mounting = this.#stopped.then(() => {
      if (this.#mounting !== mounting) return null;
      this.#begun = true;
      const options = {};
      for (const a of ATTRIBUTES) if (this.hasAttribute(a)) options[a] = this.getAttribute(a);
      if (this.hasAttribute(BASE_URL)) options.baseUrl = this.getAttribute(BASE_URL);
      return mount(this, options);
    }).then(
      (handle) => {
        if (this.#mounting !== mounting) {
          handle?.destroy();
          return null;
        }
        this.#handle = handle;
        if (!carried) return handle;
        return handle.load(carried).then(() => handle, (e) => {
          fail(this, e.message);
          return handle;
        });
      },
      () => null,
    );
    this.#begun = false;
    this.#mounting = mounting;
  }

  #stop() {
    const mounting = this.#mounting;
    this.#mounting = null;
    this.#handle?.destroy();
    this.#handle = null;
    // One still starting is destroyed as it arrives (see #start); its overlay goes now.
    if (mounting) {
      this.#stopped = mounting.then(() => undefined);
      for (const o of this.querySelectorAll(':scope > .strata-overlay')) o.remove();
    }
  }
}

for (const a of [...ATTRIBUTES, BASE_URL]) {
  const property = a.replace(/-(\w)/g, (_, c) => c.toUpperCase());
  Object.defineProperty(StrataTerrain.prototype, property, {
    get() {
      return this.getAttribute(a);
    },
    set(v) {
      if (v === null || v === undefined) this.removeAttribute(a);
      else this.setAttribute(a, Array.isArray(v) ? v.join(',') : String(v));
    },
  });
}

if (!customElements.get('strata-terrain')) customElements.define('strata-terrain', StrataTerrain);
