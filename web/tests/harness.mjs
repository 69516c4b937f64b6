// What the browser tests share: the Trunk build in dist/ served on 127.0.0.1 under Strata's
// strict Content-Security-Policy, Debian's Chromium (headed under Xvfb: a headless one shows
// the WebGPU canvas blank in screenshots), and reading pixels. Screenshots go to target/browser/.

import { before, after } from 'node:test';
import { createServer } from 'node:http';
import { readFile, mkdir } from 'node:fs/promises';
import { extname, join, normalize } from 'node:path';
import { chromium } from 'playwright-core';

const root = new URL('../..', import.meta.url).pathname;
const dist = join(root, 'dist');
export const artifacts = join(root, 'target', 'browser');
const types = { '.html': 'text/html', '.js': 'text/javascript', '.wasm': 'application/wasm', '.css': 'text/css', '.json': 'application/json' };

/** The content type a test server sends for a file. */
export const contentType = (file) => types[extname(file)] ?? 'application/octet-stream';

/** A request's path, decoded and kept inside the served folder (`/` asks for `/index.html`). */
export function requestPath(req) {
  const path = normalize(decodeURIComponent(new URL(req.url, 'http://x').pathname)).replace(/^(\.\.[/\\])+/, '');
  return path.endsWith('/') ? `${path}index.html` : path;
}

/** The policy a careful host serves Strata under: no inline script, no eval. */
export const CSP = "default-src 'self'; script-src 'self' 'wasm-unsafe-eval'; style-src 'self'; img-src 'self' data: blob:; object-src 'none'; base-uri 'none'";

/** An empty page of the served origin, for tests that build their own (`${base}blank.html`). */
export const BLANK = '/blank.html';

let server;
/** The served build's address, e.g. `http://127.0.0.1:40123/`. */
export let base;

/** Serves dist/ (with the CSP header) for the tests of the calling file. */
export function serve() {
  before(async () => {
    await mkdir(artifacts, { recursive: true });
    server = createServer(async (req, res) => {
      const path = requestPath(req);
      if (path === BLANK) {
        res.writeHead(200, { 'content-type': 'text/html', 'content-security-policy': CSP });
        res.end('<!doctype html><html lang="en"><head><meta charset="utf-8"><title>Strata test</title><link rel="icon" href="data:,"></head><body></body></html>');
        return;
      }
      const file = join(dist, path);
      try {
        const body = await readFile(file);
        res.writeHead(200, { 'content-type': contentType(file), 'content-security-policy': CSP });
        res.end(body);
      } catch {
        res.writeHead(404).end('not found');
      }
    });
    await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
    base = `http://127.0.0.1:${server.address().port}/`;
  });
  after(() => server?.close());
}

const quiet = ['--no-sandbox', '--no-first-run', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--disable-quic', '--disable-default-apps'];

/** Debian's Chromium, with WebGPU (headed) or without; `gc` gives pages `gc()`, to collect now. */
export async function launch(webgpu, { gc = false } = {}) {
  const args = [...quiet, ...(webgpu ? ['--enable-unsafe-webgpu', '--ignore-gpu-blocklist'] : []), ...(gc ? ['--js-flags=--expose-gc'] : [])];
  return chromium.launch({ executablePath: '/usr/bin/chromium', headless: !webgpu, args });
}

/** Closes `browser`; one whose page has locked up may never exit, so the wait is bounded. */
export async function close(browser) {
  await Promise.race([browser.close(), new Promise((ok) => setTimeout(ok, 15_000).unref())]);
}

/** How many frames the instance on element `id` has drawn (its `data-strata-frames`). */
export async function framesOf(page, id = 'strata') {
  return Number(await page.evaluate((i) => document.getElementById(i).dataset.strataFrames, id));
}

/**
 * Waits until the instance on element `id` has drawn `n` frames after `since` (by default,
 * the count now), or has nothing left to draw: an idle instance (`data-strata-idle`) draws
 * again only when something changes. Tests wait on frames, not on wall time: a loaded software
 * GPU may draw one frame in a second or none, so a time says nothing about what the app has
 * seen or done. The browser's next animation frames come first, so that input just sent has
 * reached the app (and woken it) before its idleness counts.
 */
export async function afterFrames(page, n, { id = 'strata', since, timeout = 120_000 } = {}) {
  const from = since ?? await framesOf(page, id);
  await animationFrames(page, 2);
  await page.waitForFunction(([i, m]) => {
    const d = document.getElementById(i)?.dataset;
    return Number(d?.strataFrames) >= m || d?.strataIdle === 'true';
  }, [id, from + n], { timeout, polling: 100 });
}

/**
 * The bytes of a `Blob` in the page (a handle to it, from `page.evaluateHandle`), base64, by the
 * browser's own encoder: spreading a large PNG's bytes into one call overflows the stack.
 */
export async function blobBase64(page, blob) {
  const url = await page.evaluate((b) => new Promise((done) => {
    const r = new FileReader();
    r.onload = () => done(r.result);
    r.readAsDataURL(b);
  }), blob);
  return url.slice(url.indexOf(',') + 1);
}

/**
 * Waits for `n` of the browser's animation frames: the turns the page has had to draw (and to
 * log, or ask for anything) when the app itself may have stopped drawing.
 */
export async function animationFrames(page, n) {
  await page.evaluate((count) => new Promise((done) => {
    let left = count;
    const tick = () => (--left <= 0 ? done() : requestAnimationFrame(tick));
    requestAnimationFrame(tick);
  }), n);
}

/** The page's console errors and uncaught exceptions, as they come. */
export function watch(page) {
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  return errors;
}

/**
 * Echoes the page's `step: …` console lines with the seconds since this call, so that a test
 * whose page stops answering says in the log how far it got. Returns the steps seen so far
 * (their text after `step: `), growing as they come.
 */
export function echoSteps(page) {
  const start = Date.now();
  const steps = [];
  page.on('console', (m) => {
    if (!m.text().startsWith('step: ')) return;
    console.log(`${((Date.now() - start) / 1000).toFixed(1)} s ${m.text()}`);
    steps.push(m.text().slice('step: '.length));
  });
  return steps;
}

/**
 * Loads `url`, collecting console errors, uncaught exceptions and CSP violations. Unless
 * `help` is set, the page's help card counts as seen (it would cover the view).
 */
export async function open(browser, url, { help = false, viewport = { width: 960, height: 540 } } = {}) {
  const page = await browser.newPage({ viewport });
  const errors = watch(page);
  await page.addInitScript((seen) => {
    if (seen) localStorage.setItem('strata.help-seen', 'yes');
    document.addEventListener('securitypolicyviolation', (e) => console.error(`CSP violation: ${e.violatedDirective} ${e.blockedURI}`));
  }, !help);
  await page.goto(url);
  return { page, errors };
}

/** Records the instance events every element sends, in order, as `[element id, type, phase]`. */
export async function recordEvents(page) {
  await page.addInitScript(() => {
    window.strataEvents = [];
    for (const type of ['progress', 'ready', 'stats', 'edit', 'error']) {
      document.addEventListener(type, (e) => {
        if (e instanceof CustomEvent) window.strataEvents.push([e.target.id, type, e.detail?.phase ?? '']);
      }, true);
    }
  });
}

/** Decodes a PNG into RGBA pixels with the browser's own image decoder. */
export async function pixels(browser, png) {
  const page = await browser.newPage();
  const data = await page.evaluate(async (b64) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = new OffscreenCanvas(img.width, img.height);
    const g = c.getContext('2d');
    g.drawImage(img, 0, 0);
    return { width: img.width, height: img.height, rgba: Array.from(g.getImageData(0, 0, img.width, img.height).data) };
  }, png.toString('base64'));
  await page.close();
  return data;
}

/** The standard deviation of luminance: a blank canvas is near 0, a rendered scene is not. */
export function spread({ width, height, rgba }, x0 = 0) {
  const luma = [];
  for (let y = 0; y < height; y += 3) {
    for (let x = x0; x < width; x += 3) {
      const i = (y * width + x) * 4;
      luma.push(0.3 * rgba[i] + 0.59 * rgba[i + 1] + 0.11 * rgba[i + 2]);
    }
  }
  const mean = luma.reduce((a, b) => a + b) / luma.length;
  return Math.sqrt(luma.reduce((a, b) => a + (b - mean) ** 2, 0) / luma.length);
}
