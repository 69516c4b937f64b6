// Browser tests: the Trunk build in dist/ served on 127.0.0.1, driven in Debian's Chromium.
// Run by scripts/test.sh under `xvfb-run -a` (a headed Chromium shows the WebGPU canvas in
// screenshots; a headless one shows it blank). Screenshots are kept in target/browser/.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { createServer } from 'node:http';
import { readFile, mkdir, writeFile } from 'node:fs/promises';
import { extname, join, normalize } from 'node:path';
import { chromium } from 'playwright-core';

const root = new URL('../..', import.meta.url).pathname;
const dist = join(root, 'dist');
const artifacts = join(root, 'target', 'browser');
const types = { '.html': 'text/html', '.js': 'text/javascript', '.wasm': 'application/wasm', '.css': 'text/css' };

let server;
let base;

before(async () => {
  await mkdir(artifacts, { recursive: true });
  server = createServer(async (req, res) => {
    const path = normalize(decodeURIComponent(new URL(req.url, 'http://x').pathname)).replace(/^(\.\.[/\\])+/, '');
    const file = join(dist, path.endsWith('/') ? join(path, 'index.html') : path);
    try {
      const body = await readFile(file);
      res.writeHead(200, { 'content-type': types[extname(file)] ?? 'application/octet-stream' });
      res.end(body);
    } catch {
      res.writeHead(404).end('not found');
    }
  });
  await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
  base = `http://127.0.0.1:${server.address().port}/`;
});

after(() => server?.close());

const quiet = ['--no-sandbox', '--no-first-run', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--disable-quic', '--disable-default-apps'];

async function launch(webgpu) {
  const args = webgpu ? [...quiet, '--enable-unsafe-webgpu', '--ignore-gpu-blocklist'] : quiet;
  return chromium.launch({ executablePath: '/usr/bin/chromium', headless: !webgpu, args });
}

/** Loads `url`, collecting console errors and uncaught exceptions. */
async function open(browser, url) {
  const page = await browser.newPage({ viewport: { width: 960, height: 540 } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  await page.goto(url);
  return { page, errors };
}

/** Decodes a PNG screenshot into RGBA pixels with the browser's own image decoder. */
async function pixels(browser, png) {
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

test('the app renders the terrain on WebGPU with no console errors', { timeout: 240_000 }, async () => {
  const browser = await launch(true);
  try {
    // Radius 4: Chromium's software WebGPU (SwiftShader) fills the default radius-8 ring slowly.
    const { page, errors } = await open(browser, `${base}?radius=4`);
    await page.waitForFunction(() => document.body.dataset.strataReady === 'true' || document.body.dataset.strataError,
      null, { timeout: 200_000, polling: 250 });
    const failure = await page.evaluate(() => document.body.dataset.strataError);
    assert.equal(failure, undefined, `the page reported: ${failure}`);
    const frames = Number(await page.evaluate(() => document.body.dataset.strataFrames));
    await page.waitForFunction((n) => Number(document.body.dataset.strataFrames) > n + 3, frames, { timeout: 60_000 });
    const png = await page.screenshot();
    await writeFile(join(artifacts, 'strata.png'), png);
    const { width, height, rgba } = await pixels(browser, png);
    // The scene fills the page right of the panel: sky above, terrain below.
    const at = (x, y) => rgba.slice((y * width + x) * 4, (y * width + x) * 4 + 3);
    const region = (x0, y0, x1, y1) => {
      const sum = [0, 0, 0];
      let n = 0;
      for (let y = y0; y < y1; y += 4) for (let x = x0; x < x1; x += 4) { at(x, y).forEach((v, i) => { sum[i] += v; }); n++; }
      return sum.map((v) => v / n);
    };
    const sky = region(500, 4, 950, 30);
    const ground = region(420, height - 90, 950, height - 4);
    assert.ok(sky[2] > sky[0] + 20 && sky[2] > 150, `the top of the view is sky blue, got ${sky}`);
    assert.ok(ground[1] > ground[2], `the bottom of the view is terrain, not sky, got ${ground}`);
    // A blank canvas is one flat colour; the rendered terrain has light and shade.
    const luma = [];
    for (let y = 0; y < height; y += 3) for (let x = 420; x < width; x += 3) { const [r, g, b] = at(x, y); luma.push(0.3 * r + 0.59 * g + 0.11 * b); }
    const mean = luma.reduce((a, b) => a + b) / luma.length;
    const spread = Math.sqrt(luma.reduce((a, b) => a + (b - mean) ** 2, 0) / luma.length);
    assert.ok(spread > 15, `the frame is a rendered scene, not a blank canvas (luminance spread ${spread.toFixed(1)})`);
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('flying never freezes and the world follows the camera', { timeout: 240_000 }, async () => {
  const browser = await launch(true);
  try {
    const { page, errors } = await open(browser, `${base}?radius=3`);
    await page.waitForFunction(() => document.body.dataset.strataReady === 'true', null, { timeout: 200_000, polling: 250 });
    const position = async () => (await page.evaluate(() => document.body.dataset.strataPosition)).split(',').map(Number);
    const frames = async () => Number(await page.evaluate(() => document.body.dataset.strataFrames));
    const start = await position();
    await page.mouse.move(640, 270);
    // Level the view (the arrow keys turn it), then fly straight ahead.
    await page.keyboard.down('ArrowUp');
    await page.waitForTimeout(200);
    await page.keyboard.up('ArrowUp');
    // Shift flies 4× faster: frames on software WebGPU take longer than the 0.1 s a frame may
    // move, so at the normal speed a slow machine would not cross the chunk borders in 8 s.
    await page.keyboard.down('Shift');
    await page.keyboard.down('w');
    let last = await frames();
    for (let i = 0; i < 16; i++) {
      await page.waitForTimeout(500);
      const now = await frames();
      assert.ok(now > last, `frames keep coming while flying (${last} then ${now} half a second later)`);
      last = now;
    }
    await page.keyboard.up('w');
    await page.keyboard.up('Shift');
    const end = await position();
    const moved = Math.hypot(end[0] - start[0], end[2] - start[2]);
    assert.ok(moved > 80, `the camera flew ${moved.toFixed(0)} voxels, across chunk borders`);
    // The chunks that entered the ring get built: the world catches up with the camera.
    await page.waitForFunction(() => document.body.dataset.strataReady === 'true', null, { timeout: 120_000 });
    await writeFile(join(artifacts, 'flight.png'), await page.screenshot());
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('a person sculpts with the brush, sees its preview, undoes and redoes the stroke', { timeout: 300_000 }, async () => {
  const browser = await launch(true);
  try {
    const { page, errors } = await open(browser, `${base}?radius=3`);
    const data = (k) => page.evaluate((key) => document.body.dataset[key], k);
    const settled = (undo, redo) => page.waitForFunction(([u, r]) => {
      const d = document.body.dataset;
      return d.strataReady === 'true' && d.strataUndo === u && d.strataRedo === r;
    }, [String(undo), String(redo)], { timeout: 120_000, polling: 250 });
    await settled(0, 0);
    // Point at the ground in the lower middle of the view and wait for the pick to land.
    await page.mouse.move(690, 480);
    await page.waitForFunction(() => document.body.dataset.strataHit === 'true', null, { timeout: 60_000 });
    const frames = Number(await data('strataFrames'));
    await page.waitForFunction((n) => Number(document.body.dataset.strataFrames) > n + 2, frames, { timeout: 60_000 });
    const hover = await page.screenshot();
    await writeFile(join(artifacts, 'brush-preview.png'), hover);
    // The preview's rim is a bright green no terrain colour comes near.
    const { width, rgba } = await pixels(browser, hover);
    let rim = 0;
    for (let y = 300; y < 540; y++) for (let x = 560; x < 820; x++) {
      const i = (y * width + x) * 4;
      if (rgba[i + 1] > 200 && rgba[i + 1] - rgba[i] > 45 && rgba[i + 1] - rgba[i + 2] > 30) rim++;
    }
    assert.ok(rim > 40, `the brush preview shows around the cursor (${rim} rim pixels)`);
    const before = Number(await data('strataTriangles'));
    // Hold the left button: the brush raises the ground for as long as it is held.
    await page.mouse.down();
    await page.waitForTimeout(2500);
    await page.mouse.up();
    await settled(1, 0);
    const sculpted = Number(await data('strataTriangles'));
    assert.notEqual(sculpted, before, 'the stroke changed the terrain');
    await writeFile(join(artifacts, 'sculpt.png'), await page.screenshot());
    await page.keyboard.press('Control+z');
    await settled(0, 1);
    assert.equal(Number(await data('strataTriangles')), before, 'undo restores the terrain');
    await page.keyboard.press('Control+Shift+z');
    await settled(1, 0);
    assert.equal(Number(await data('strataTriangles')), sculpted, 'redo brings the stroke back');
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('bad URL parameters get a one-sentence message in the page', { timeout: 120_000 }, async () => {
  const browser = await launch(true);
  try {
    for (const [query, expected] of [['?density=cube', 'unknown density preset `cube`'], ['?seed=-4', '`seed=-4` is not valid'], ['?radius=99', '`radius=99`']]) {
      const { page } = await open(browser, base + query);
      await page.waitForFunction(() => document.body.dataset.strataError, null, { timeout: 60_000 });
      const text = await page.textContent('#strata-message');
      assert.ok(text.includes(expected), `${query}: ${text}`);
      assert.ok(await page.isVisible('#strata-message'));
      await page.close();
    }
  } finally {
    await browser.close();
  }
});

test('without WebGPU the page says what is missing and which browsers work', { timeout: 120_000 }, async () => {
  const browser = await launch(false);
  try {
    const { page } = await open(browser, base);
    await page.waitForFunction(() => document.body.dataset.strataError, null, { timeout: 60_000 });
    const text = await page.textContent('#strata-message');
    assert.match(text, /WebGPU/);
    assert.match(text, /Chrome|Chromium/);
    assert.ok(await page.isVisible('#strata-message'));
    await writeFile(join(artifacts, 'no-webgpu.png'), await page.screenshot());
  } finally {
    await browser.close();
  }
});
