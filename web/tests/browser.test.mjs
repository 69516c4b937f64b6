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

/** Waits until the world is built, `undo` strokes are undoable and every edit is saved. */
const settledAndSaved = (page, undo) => page.waitForFunction((u) => {
  const d = document.body.dataset;
  return d.strataReady === 'true' && d.strataUndo === u && d.strataSaved === 'true';
}, String(undo), { timeout: 120_000, polling: 250 });

/** Holds the left button on the ground in the lower middle of the view for 2.5 s. */
async function sculpt(page) {
  await page.mouse.move(690, 480);
  await page.waitForFunction(() => document.body.dataset.strataHit === 'true', null, { timeout: 60_000 });
  await page.mouse.down();
  await page.waitForTimeout(2500);
  await page.mouse.up();
}

/** Drops a file on the canvas, as a person dragging it from their desktop. */
async function dropFile(page, name, bytes) {
  await page.evaluate(async ([n, b64]) => {
    const data = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const transfer = new DataTransfer();
    transfer.items.add(new File([data], n));
    const canvas = document.getElementById('strata-canvas');
    for (const type of ['dragenter', 'dragover', 'drop']) {
      canvas.dispatchEvent(new DragEvent(type, { dataTransfer: transfer, bubbles: true, cancelable: true }));
    }
  }, [name, bytes.toString('base64')]);
}

const ready = (page) => page.waitForFunction(() => document.body.dataset.strataReady === 'true', null, { timeout: 200_000, polling: 250 });

test('a sculpted world comes back after a reload, and downloads and reopens the same', { timeout: 720_000 }, async (t) => {
  const browser = await launch(true);
  try {
    const context = await browser.newContext({ viewport: { width: 960, height: 540 }, acceptDownloads: true });
    const page = await context.newPage();
    const errors = [];
    page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
    page.on('pageerror', (e) => errors.push(String(e)));
    // Radius 2: three ring fills on software WebGPU.
    await page.goto(`${base}?radius=2`);
    const data = (k) => page.evaluate((key) => document.body.dataset[key], k);
    await ready(page);
    await settledAndSaved(page, 0);
    const before = Number(await data('strataTriangles'));
    await sculpt(page);
    // The autosave lands within a couple of seconds of the stroke's end.
    const released = Date.now();
    await settledAndSaved(page, 1);
    const sculpted = Number(await data('strataTriangles'));
    assert.notEqual(sculpted, before, 'the stroke changed the terrain');
    const savedAfter = Date.now() - released;
    t.diagnostic(`saved in IndexedDB ${savedAfter} ms after the stroke ended (software WebGPU)`);
    assert.ok(savedAfter < 20_000, `saved ${savedAfter} ms after the stroke`);
    // In IndexedDB: one world, the page's current one, with its edited chunks one record each.
    const stored = await page.evaluate(() => new Promise((ok, fail) => {
      const request = indexedDB.open('strata');
      request.onerror = () => fail(String(request.error));
      request.onsuccess = () => {
        const db = request.result;
        const tx = db.transaction(['worlds', 'chunks']);
        const worlds = tx.objectStore('worlds').getAllKeys();
        const chunks = tx.objectStore('chunks').getAllKeys();
        tx.oncomplete = () => {
          ok({ worlds: worlds.result, chunks: chunks.result, current: localStorage.getItem('strata.world') });
          db.close();
        };
      };
    }));
    assert.equal(stored.worlds.length, 1, `one world stored: ${stored.worlds}`);
    assert.equal(stored.current, stored.worlds[0], 'the page opens it next time');
    assert.ok(stored.chunks.length >= 1 && stored.chunks.every((k) => k[0] === stored.current && k.length === 4),
      `its chunks are keyed [world, x, y, z]: ${JSON.stringify(stored.chunks)}`);
    await page.reload();
    await ready(page);
    assert.equal(Number(await data('strataTriangles')), sculpted, 'after a reload the sculpted terrain is back, triangle for triangle');
    assert.equal(await data('strataSaved'), 'true');
    await writeFile(join(artifacts, 'reloaded.png'), await page.screenshot());
    // Downloaded as a world file, and opened in a browser that has never seen it.
    await page.mouse.move(690, 480);
    const [download] = await Promise.all([page.waitForEvent('download'), page.keyboard.press('Control+Shift+S')]);
    const file = join(artifacts, 'downloaded.strata');
    await download.saveAs(file);
    const bytes = await readFile(file);
    assert.deepEqual([...bytes.subarray(0, 8)], [0x89, 0x53, 0x54, 0x52, 0x41, 0x54, 0x41, 0x0a], 'a Strata world file');
    const fresh = await (await browser.newContext({ viewport: { width: 960, height: 540 } })).newPage();
    fresh.on('pageerror', (e) => errors.push(String(e)));
    await fresh.goto(`${base}?radius=2`);
    await ready(fresh);
    assert.notEqual(Number(await fresh.evaluate(() => document.body.dataset.strataTriangles)), sculpted, 'a fresh browser starts unsculpted');
    await dropFile(fresh, 'downloaded.strata', bytes);
    await fresh.waitForFunction((n) => document.body.dataset.strataReady === 'true'
      && Number(document.body.dataset.strataTriangles) === n, sculpted, { timeout: 200_000, polling: 250 });
    await writeFile(join(artifacts, 'reopened.png'), await fresh.screenshot());
    // A file that is not a world is refused in one sentence, and the world stays.
    await dropFile(fresh, 'notes.strata', Buffer.from('these are my notes'));
    await fresh.waitForFunction(() => (document.body.dataset.strataStorageError ?? '').includes('not a Strata world'), null, { timeout: 60_000 });
    assert.equal(Number(await fresh.evaluate(() => document.body.dataset.strataTriangles)), sculpted);
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('a full storage quota is said in one sentence and the edits stay', { timeout: 300_000 }, async () => {
  const browser = await launch(true);
  try {
    const context = await browser.newContext({ viewport: { width: 960, height: 540 }, acceptDownloads: true });
    // Every write to IndexedDB fails as a full quota does.
    await context.addInitScript(() => {
      IDBObjectStore.prototype.put = function put() {
        throw new DOMException('The quota has been exceeded.', 'QuotaExceededError');
      };
    });
    const page = await context.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.goto(`${base}?radius=2`);
    await ready(page);
    const before = Number(await page.evaluate(() => document.body.dataset.strataTriangles));
    await sculpt(page);
    await page.waitForFunction(() => document.body.dataset.strataStorageError, null, { timeout: 60_000, polling: 250 });
    const message = await page.evaluate(() => document.body.dataset.strataStorageError);
    assert.match(message, /storage for this page is full/);
    assert.match(message, /Download world/);
    assert.ok(!message.includes('\n'), 'one sentence');
    await page.waitForFunction(() => document.body.dataset.strataUndo === '1' && document.body.dataset.strataReady === 'true',
      null, { timeout: 120_000 });
    assert.notEqual(Number(await page.evaluate(() => document.body.dataset.strataTriangles)), before, 'the edit is still there');
    assert.equal(await page.evaluate(() => document.body.dataset.strataSaved), 'false');
    await writeFile(join(artifacts, 'quota.png'), await page.screenshot());
    // The offered way out works.
    await page.mouse.move(690, 480);
    const [download] = await Promise.all([page.waitForEvent('download'), page.keyboard.press('Control+Shift+S')]);
    assert.ok((await readFile(await download.path())).length > 100, 'the world downloads');
    assert.deepEqual(errors, [], 'no uncaught errors');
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
