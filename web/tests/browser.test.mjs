// Browser tests of Strata's own page (index.html): it renders, flies, sculpts, keeps worlds,
// and explains failures; run by scripts/test.sh in Chromium under Xvfb (see harness.mjs).

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { readFile, writeFile } from 'node:fs/promises';
import { join } from 'node:path';
import { afterFrames, animationFrames, artifacts, base, framesOf, launch, open, pixels, recordEvents, serve, spread, watch } from './harness.mjs';

serve();

/** What the native `strata world info --json` (target/release) reads in the world file at `path`. */
const worldInfo = (path) => JSON.parse(execFileSync(new URL('../../target/release/strata', import.meta.url).pathname,
  ['world', 'info', '--json', path], { encoding: 'utf8' }));

/** Waits until the first ring is built. */
const ready = (page) => page.waitForFunction(() => document.getElementById('strata').dataset.strataReady === 'true', null, { timeout: 200_000, polling: 250 });
/** Waits until the page has built its first ring showing `triangles` triangles (a world opened again). */
const readyWith = (page, triangles) => page.waitForFunction((t) => document.getElementById('strata').dataset.strataReady === 'true'
  && document.getElementById('strata').dataset.strataTriangles === t, String(triangles), { timeout: 200_000, polling: 250 });

test('the page renders the terrain on WebGPU under a strict CSP with no console errors', { timeout: 240_000 }, async () => {
  const browser = await launch(true);
  try {
    // Three levels around a radius-3 box: sky, far hills and the sea's shore as the default view
    // has them, in a tenth of its chunks (startup.test.mjs builds the whole default view).
    const { page, errors } = await open(browser, `${base}?radius=3&levels=3`);
    await page.waitForFunction(() => document.getElementById('strata').dataset.strataReady === 'true' || document.getElementById('strata').dataset.strataError,
      null, { timeout: 200_000, polling: 250 });
    const failure = await page.evaluate(() => document.getElementById('strata').dataset.strataError);
    assert.equal(failure, undefined, `the page reported: ${failure}`);
    await afterFrames(page, 4);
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
    // The start view looks over the shore: the bottom is sand, grass and sea, far from the
    // sky's pale blue at the horizon (about 212, 226, 241) and from the fog.
    const horizon = region(500, 190, 950, 200);
    const away = Math.max(...ground.map((v, i) => Math.abs(v - horizon[i])));
    assert.ok(away > 30, `the bottom of the view is ground and sea, not sky or fog, got ${ground} against ${horizon}`);
    // A blank canvas is one flat colour; the rendered terrain has light and shade.
    const s = spread({ width, height, rgba }, 420);
    assert.ok(s > 15, `the frame is a rendered scene, not a blank canvas (luminance spread ${s.toFixed(1)})`);
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('flying never freezes and the world follows the camera', { timeout: 400_000 }, async (t) => {
  const browser = await launch(true);
  try {
    const { page, errors } = await open(browser, `${base}?radius=2&levels=0`);
    await page.waitForFunction(() => document.getElementById('strata').dataset.strataReady === 'true', null, { timeout: 200_000, polling: 250 });
    const position = async () => (await page.evaluate(() => document.getElementById('strata').dataset.strataPosition)).split(',').map(Number);
    const start = await position();
    // When each frame is drawn, as the page sees it (a poll from here would add its own delays).
    await page.evaluate(() => {
      window.frameTimes = [];
      new MutationObserver(() => window.frameTimes.push(performance.now()))
        .observe(document.getElementById('strata'), { attributes: true, attributeFilter: ['data-strata-frames'] });
    });
    await page.mouse.move(640, 270);
    // Level the view (the arrow keys turn it), then fly straight ahead.
    await page.keyboard.down('ArrowUp');
    await page.waitForFunction(() => Number(document.getElementById('strata').dataset.strataLook.split(',')[1]) > -8, null, { timeout: 60_000, polling: 50 });
    await page.keyboard.up('ArrowUp');
    // Shift flies 4× faster; a frame moves the camera by at most 0.1 s of flight, so a slow
    // software GPU needs more frames, not more seconds: fly until the camera is across chunk borders.
    await page.keyboard.down('Shift');
    await page.keyboard.down('w');
    await page.waitForFunction(([x, z]) => {
      const [x1, , z1] = document.getElementById('strata').dataset.strataPosition.split(',').map(Number);
      return Math.hypot(x1 - x, z1 - z) > 80;
    }, [start[0], start[2]], { timeout: 180_000, polling: 100 });
    await page.keyboard.up('w');
    await page.keyboard.up('Shift');
    // No frame may take much longer than the others: a frame blocked on the GPU or a readback
    // would take many. The bound is relative (a loaded software GPU draws slowly throughout),
    // and a second at the least (SwiftShader's frames here take a few hundred milliseconds).
    const { longest, median, count } = await page.evaluate(() => {
      const gaps = window.frameTimes.slice(1).map((t, i) => t - window.frameTimes[i]).sort((a, b) => a - b);
      return { longest: gaps.at(-1), median: gaps[Math.floor(gaps.length / 2)], count: gaps.length };
    });
    const bound = Math.max(1000, 5 * median);
    assert.ok(count >= 8, `frames came while flying (${count})`);
    assert.ok(longest < bound, `frames keep coming while flying: the longest took ${longest.toFixed(0)} ms, the median ${median.toFixed(0)} ms`);
    t.diagnostic(`frames while flying: ${count}, median ${median.toFixed(0)} ms, longest ${longest.toFixed(0)} ms`);
    // The chunks that entered the ring get built: the world catches up with the camera.
    await page.waitForFunction(() => document.getElementById('strata').dataset.strataReady === 'true', null, { timeout: 120_000 });
    await writeFile(join(artifacts, 'flight.png'), await page.screenshot());
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('a person sculpts with the brush, sees its preview, undoes and redoes the stroke, and closes the saved page unasked', { timeout: 300_000 }, async () => {
  const browser = await launch(true);
  try {
    const { page, errors } = await open(browser, `${base}?radius=2&levels=0`);
    const data = (k) => page.evaluate((key) => document.getElementById('strata').dataset[key], k);
    const settled = (undo, redo) => page.waitForFunction(([u, r]) => {
      const d = document.getElementById('strata').dataset;
      return d.strataReady === 'true' && d.strataUndo === u && d.strataRedo === r;
    }, [String(undo), String(redo)], { timeout: 120_000, polling: 250 });
    await settled(0, 0);
    // Point at the ground in the lower middle of the view and wait for the pick to land.
    await page.mouse.move(690, 480);
    await page.waitForFunction(() => document.getElementById('strata').dataset.strataHit === 'true', null, { timeout: 60_000 });
    await afterFrames(page, 3);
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
    await hold(page);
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
    // Once every edit is kept, closing the page asks nothing.
    await settledAndSaved(page, 1);
    let asked = false;
    page.on('dialog', (d) => {
      asked = true;
      d.accept();
    });
    await Promise.all([page.waitForEvent('close'), page.close({ runBeforeUnload: true })]);
    assert.equal(asked, false, 'no question when nothing would be lost');
  } finally {
    await browser.close();
  }
});

/** Waits until the world is built, `undo` strokes are undoable and every edit is saved. */
const settledAndSaved = (page, undo) => page.waitForFunction((u) => {
  const d = document.getElementById('strata').dataset;
  return d.strataReady === 'true' && d.strataUndo === u && d.strataSaved === 'true';
}, String(undo), { timeout: 120_000, polling: 250 });

/**
 * Holds the left button for 2.5 s and at least 12 frames: the brush's rate is per second, but a
 * frame's share is capped at 0.1 s, so on a slow software GPU the frames decide how far it gets.
 */
async function hold(page) {
  const frames = await framesOf(page);
  await page.mouse.down();
  await Promise.all([page.waitForTimeout(2500), afterFrames(page, 12, { since: frames })]);
  await page.mouse.up();
}

/** Holds the left button on the ground in the lower middle of the view (see `hold`). */
async function sculpt(page) {
  await page.mouse.move(690, 480);
  await page.waitForFunction(() => document.getElementById('strata').dataset.strataHit === 'true', null, { timeout: 60_000 });
  await hold(page);
}

/** Drops a file on the canvas, as a person dragging it from their desktop. */
async function dropFile(page, name, bytes) {
  await page.evaluate(async ([n, b64]) => {
    const data = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const transfer = new DataTransfer();
    transfer.items.add(new File([data], n));
    const canvas = document.querySelector('#strata canvas');
    for (const type of ['dragenter', 'dragover', 'drop']) {
      canvas.dispatchEvent(new DragEvent(type, { dataTransfer: transfer, bubbles: true, cancelable: true }));
    }
  }, [name, bytes.toString('base64')]);
}


test('a sculpted world comes back after a reload, and downloads and reopens the same', { timeout: 720_000 }, async (t) => {
  const browser = await launch(true);
  try {
    const context = await browser.newContext({ viewport: { width: 960, height: 540 }, acceptDownloads: true });
    await context.addInitScript(() => localStorage.setItem('strata.help-seen', 'yes'));
    const page = await context.newPage();
    const errors = watch(page);
    // Radius 2: three ring fills on software WebGPU.
    await page.goto(`${base}?radius=2&levels=0`);
    const data = (k) => page.evaluate((key) => document.getElementById('strata').dataset[key], k);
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
    const info = worldInfo(file);
    assert.equal(info.edited_chunks, stored.chunks.length, `the file holds the chunks this browser stored: ${JSON.stringify(info)}`);
    const fresh = await (await browser.newContext({ viewport: { width: 960, height: 540 } })).newPage();
    fresh.on('pageerror', (e) => errors.push(String(e)));
    await fresh.goto(`${base}?radius=2&levels=0`);
    await ready(fresh);
    assert.notEqual(Number(await fresh.evaluate(() => document.getElementById('strata').dataset.strataTriangles)), sculpted, 'a fresh browser starts unsculpted');
    await dropFile(fresh, 'downloaded.strata', bytes);
    await readyWith(fresh, sculpted);
    await writeFile(join(artifacts, 'reopened.png'), await fresh.screenshot());
    // A file that is not a world is refused in one sentence, and the world stays.
    await dropFile(fresh, 'notes.strata', Buffer.from('these are my notes'));
    await fresh.waitForFunction(() => (document.getElementById('strata').dataset.strataStorageError ?? '').includes('not a Strata world'), null, { timeout: 60_000 });
    assert.equal(Number(await fresh.evaluate(() => document.getElementById('strata').dataset.strataTriangles)), sculpted);
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('Copy link on a sculpted world reopens it, edits and all, in this browser, says when it is damaged here, and says so elsewhere', { timeout: 500_000 }, async () => {
  const browser = await launch(true);
  try {
    const context = await browser.newContext({ viewport: { width: 960, height: 540 } });
    await context.addInitScript(() => localStorage.setItem('strata.help-seen', 'yes'));
    const page = await context.newPage();
    const errors = watch(page);
    await page.goto(`${base}?radius=2&levels=0`);
    await ready(page);
    await settledAndSaved(page, 0);
    const before = Number(await page.evaluate(() => document.getElementById('strata').dataset.strataTriangles));
    await sculpt(page);
    await settledAndSaved(page, 1);
    const sculpted = Number(await page.evaluate(() => document.getElementById('strata').dataset.strataTriangles));
    assert.notEqual(sculpted, before);
    await page.click('#strata-copy-link');
    const link = await (await page.waitForFunction(() => document.getElementById('strata-copy-link').dataset.strataLink, null, { timeout: 10_000 })).jsonValue();
    assert.match(link, /[?&]world=w[0-9a-f]{16}(&|$)/, `the link names the world by its random id: ${link}`);
    const shows = (p, n) => p.waitForFunction((t) => document.getElementById('strata').dataset.strataReady === 'true'
      && Number(document.getElementById('strata').dataset.strataTriangles) === t, n, { timeout: 200_000, polling: 250 });
    // Here (the same browser's storage): the sculpted world, at the link's view.
    const here = await context.newPage();
    await here.goto(link);
    await shows(here, sculpted);
    // Two software-GPU pages are enough for two cores: the third waits for them to go.
    await here.close();
    await page.close();
    // Damaged in this browser's storage (its header, changed from a page of the same origin that
    // runs no Strata): the sentence says so, not that the world was made elsewhere.
    const tamper = await context.newPage();
    await tamper.goto(`${base}strata.css`);
    await tamper.evaluate((id) => new Promise((done, fail) => {
      const open = indexedDB.open('strata');
      open.onerror = () => fail(open.error);
      open.onsuccess = () => {
        const tx = open.result.transaction('worlds', 'readwrite');
        const worlds = tx.objectStore('worlds');
        const read = worlds.get(id);
        read.onsuccess = () => worlds.put([read.result[0], new Uint8Array([1, 2, 3]), read.result[2]], id);
        tx.oncomplete = () => done(open.result.close());
        tx.onerror = () => fail(tx.error);
      };
    }), new URL(link).searchParams.get('world'));
    const damaged = await context.newPage();
    await damaged.goto(link);
    const said = await (await damaged.waitForFunction(() => document.getElementById('strata').dataset.strataStorageError, null, { timeout: 120_000, polling: 250 })).jsonValue();
    assert.match(said, /damaged/, said);
    assert.ok(!said.includes('another'), said);
    await damaged.close();
    await tamper.close();
    // Elsewhere: the generation, and a sentence saying the edits live in another browser.
    const elsewhere = await (await browser.newContext({ viewport: { width: 960, height: 540 } })).newPage();
    await elsewhere.goto(link);
    await elsewhere.waitForFunction(() => (document.getElementById('strata').dataset.strataStorageError ?? '').includes('not saved in this browser'),
      null, { timeout: 120_000, polling: 250 });
    await shows(elsewhere, before);
    await writeFile(join(artifacts, 'link-elsewhere.png'), await elsewhere.screenshot());
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('a sculpted world comes back on the next visit even when this browser refuses to note which world it was', { timeout: 300_000 }, async () => {
  const browser = await launch(true);
  try {
    const context = await browser.newContext({ viewport: { width: 960, height: 540 } });
    // localStorage refuses the one key that names the world the page opens.
    await context.addInitScript(() => {
      const setItem = Storage.prototype.setItem;
      Storage.prototype.setItem = function set(key, value) {
        if (key === 'strata.world') throw new DOMException('The quota has been exceeded.', 'QuotaExceededError');
        return setItem.call(this, key, value);
      };
      localStorage.setItem('strata.help-seen', 'yes');
    });
    const page = await context.newPage();
    const errors = watch(page);
    await page.goto(`${base}?radius=2&levels=0`);
    await ready(page);
    await settledAndSaved(page, 0);
    await sculpt(page);
    await settledAndSaved(page, 1);
    const sculpted = await page.evaluate(() => document.getElementById('strata').dataset.strataTriangles);
    await page.reload();
    await readyWith(page, sculpted);
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('a full storage quota is said in one sentence, the edits stay and download, a dropped world is refused, and closing the tab asks first', { timeout: 500_000 }, async () => {
  const browser = await launch(true);
  try {
    const context = await browser.newContext({ viewport: { width: 960, height: 540 }, acceptDownloads: true });
    // Every write to IndexedDB fails as a full quota does.
    await context.addInitScript(() => {
      IDBObjectStore.prototype.put = function put() {
        throw new DOMException('The quota has been exceeded.', 'QuotaExceededError');
      };
    });
    await context.addInitScript(() => localStorage.setItem('strata.help-seen', 'yes'));
    const page = await context.newPage();
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    await page.goto(`${base}?radius=2&levels=0`);
    await ready(page);
    const before = Number(await page.evaluate(() => document.getElementById('strata').dataset.strataTriangles));
    await sculpt(page);
    await page.waitForFunction(() => document.getElementById('strata').dataset.strataStorageError, null, { timeout: 60_000, polling: 250 });
    const message = await page.evaluate(() => document.getElementById('strata').dataset.strataStorageError);
    assert.match(message, /storage for this page is full/);
    assert.match(message, /Download world/);
    assert.ok(!message.includes('\n'), 'one sentence');
    await page.waitForFunction(() => document.getElementById('strata').dataset.strataUndo === '1' && document.getElementById('strata').dataset.strataReady === 'true',
      null, { timeout: 120_000 });
    assert.notEqual(Number(await page.evaluate(() => document.getElementById('strata').dataset.strataTriangles)), before, 'the edit is still there');
    assert.equal(await page.evaluate(() => document.getElementById('strata').dataset.strataSaved), 'false');
    await writeFile(join(artifacts, 'quota.png'), await page.screenshot());
    // The offered way out works.
    await page.mouse.move(690, 480);
    const position = () => page.evaluate(() => document.getElementById('strata').dataset.strataPosition);
    const standing = await position();
    const [download] = await Promise.all([page.waitForEvent('download'), page.keyboard.press('Control+Shift+S')]);
    // S flies back and Shift faster, but with Ctrl they are the shortcut, not a move.
    await afterFrames(page, 2);
    assert.equal(await position(), standing, 'the camera stays while Ctrl+Shift+S downloads');
    const saved = join(artifacts, 'quota.strata');
    await download.saveAs(saved);
    const file = await readFile(saved);
    // An unedited world's file is a header alone (about 180 bytes): this one holds the stroke.
    const info = worldInfo(saved);
    assert.ok(info.edited_chunks >= 1 && info.patch_bytes > 0, `the world downloads with its edits: ${JSON.stringify(info)}`);
    // A world dropped on the page would replace the unsaved one: it is refused in one sentence.
    const sculpted = await page.evaluate(() => document.getElementById('strata').dataset.strataTriangles);
    await dropFile(page, 'again.strata', file);
    await page.waitForFunction(() => (document.getElementById('strata').dataset.strataError ?? '').includes('was not opened'), null, { timeout: 60_000 });
    await afterFrames(page, 6);
    assert.equal(await page.evaluate(() => document.getElementById('strata').dataset.strataTriangles), sculpted, 'the world stays as it was');
    // Closing the tab with the edits in this page's memory only asks first; staying keeps it.
    const asked = new Promise((settle) => page.once('dialog', async (d) => {
      settle(d.type());
      await d.dismiss();
    }));
    await page.close({ runBeforeUnload: true });
    assert.equal(await asked, 'beforeunload');
    await afterFrames(page, 2);
    assert.ok(!page.isClosed(), 'the page stays when the person stays');
    assert.deepEqual(errors, [], 'no uncaught errors');
    // The download is the world the page holds: in a browser whose storage works it opens as
    // the sculpted terrain, triangle for triangle (one software-GPU page at a time).
    await page.close();
    const fresh = await (await browser.newContext({ viewport: { width: 960, height: 540 } })).newPage();
    const freshErrors = watch(fresh);
    await fresh.goto(`${base}?radius=2&levels=0`);
    await ready(fresh);
    await dropFile(fresh, 'quota.strata', file);
    await readyWith(fresh, sculpted);
    assert.deepEqual(freshErrors, [], 'no console errors where it reopens');
  } finally {
    await browser.close();
  }
});

test('the page shows a loading bar, then the terrain, then the help card once', { timeout: 300_000 }, async () => {
  const browser = await launch(true);
  try {
    const page = await browser.newPage({ viewport: { width: 960, height: 540 } });
    const errors = watch(page);
    await recordEvents(page);
    await page.goto(`${base}?radius=2&levels=0`);
    await page.waitForSelector('#strata progress.strata-progress', { state: 'visible', timeout: 30_000 });
    await writeFile(join(artifacts, 'loading.png'), await page.screenshot());
    await ready(page);
    assert.ok(!(await page.isVisible('#strata progress')), 'the loading bar goes once the ring is built');
    await page.waitForSelector('#strata-help', { state: 'visible', timeout: 10_000 });
    await writeFile(join(artifacts, 'help.png'), await page.screenshot());
    const events = (await page.evaluate(() => window.strataEvents)).filter(([, type]) => type !== 'stats');
    const kinds = events.map(([, type, phase]) => `${type}${phase ? `:${phase}` : ''}`);
    assert.equal(kinds[0], 'progress:download', `the download reports first: ${kinds.slice(0, 5)}`);
    const readyAt = kinds.indexOf('ready');
    assert.ok(readyAt > kinds.indexOf('progress:build'), `build progress comes before ready: ${kinds.join(' ')}`);
    assert.equal(kinds.lastIndexOf('progress:build') < readyAt, true, 'no progress after ready');
    assert.equal(kinds.filter((k) => k === 'ready').length, 1, 'ready comes once');
    await page.click('#strata-help button');
    assert.ok(!(await page.isVisible('#strata-help')));
    await page.reload();
    await ready(page);
    await afterFrames(page, 10);
    assert.ok(!(await page.isVisible('#strata-help')), 'the help card shows once');
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

/** The terrain view of the page (right of the panel, below the Copy link button). */
const VIEW = { x: 280, y: 60, width: 660, height: 460 };

/** Mean absolute difference of two same-sized RGBA images, 0 to 255. */
function difference(a, b) {
  let sum = 0;
  for (let i = 0; i < a.rgba.length; i += 4) {
    for (let c = 0; c < 3; c++) sum += Math.abs(a.rgba[i + c] - b.rgba[i + c]);
  }
  return sum / (a.rgba.length / 4 * 3);
}

/** Waits for the first ring and a few frames drawn after it, then shoots the terrain view. */
async function view(page, browser, name) {
  await ready(page);
  await afterFrames(page, 5);
  const png = await page.screenshot({ clip: VIEW });
  await writeFile(join(artifacts, `${name}.png`), png);
  return pixels(browser, png);
}

test('the same URL gives the same image twice, and Copy link reproduces the view', { timeout: 400_000 }, async () => {
  const browser = await launch(true);
  try {
    const url = `${base}?seed=5&radius=2&levels=0&look=200,-30&render-scale=1`;
    const first = await open(browser, url);
    const second = await open(browser, url);
    const a = await view(first.page, browser, 'same-url-1');
    const b = await view(second.page, browser, 'same-url-2');
    assert.ok(spread(a) > 10, 'the view shows terrain');
    const d = difference(a, b);
    assert.ok(d < 1.5, `the same URL renders the same image (mean difference ${d.toFixed(2)})`);
    await second.page.close();

    // Fly and turn a little, then copy the link to this view.
    const { page, errors } = first;
    await page.mouse.move(600, 300);
    const held = await page.evaluate(() => ({ ...document.getElementById('strata').dataset }));
    await page.keyboard.down('d');
    await page.keyboard.down('ArrowLeft');
    // Held until the camera has both moved and turned, and for a few frames at the least.
    await Promise.all([
      afterFrames(page, 4),
      page.waitForFunction(([p, l]) => {
        const d = document.getElementById('strata').dataset;
        return d.strataPosition !== p && d.strataLook !== l;
      }, [held.strataPosition, held.strataLook], { timeout: 120_000, polling: 50 }),
    ]);
    await page.keyboard.up('ArrowLeft');
    await page.keyboard.up('d');
    // The keys' release reaches the app with the next frame; then the camera stands still.
    await afterFrames(page, 3);
    await page.click('#strata-copy-link');
    const link = await page.waitForFunction(() => document.getElementById('strata-copy-link').dataset.strataLink, null, { timeout: 10_000 });
    const href = await link.jsonValue();
    assert.ok(href.startsWith(base) && href.includes('position=') && href.includes('look=') && href.includes('seed=5'), href);
    const here = await page.evaluate(() => ({ ...document.getElementById('strata').dataset }));
    assert.ok(here.strataLook !== "200.0,-30.0", `the camera turned before the link was made (${here.strataLook})`);
    // The view the link was made from, once the chunks the move brought in are built; then the
    // link opens in a page of its own (one software-GPU page at a time builds fastest), at the
    // source's render scale: the link leaves the scale to the device, and a lower one blurs the
    // image as much as a moved camera changes it.
    const original = await view(page, browser, 'link-source');
    await page.close();
    const there = await open(browser, `${href}&render-scale=1`);
    const shown = await view(there.page, browser, 'copied-link');
    const arrived = await there.page.evaluate(() => ({ ...document.getElementById('strata').dataset }));
    const near = (p, q, tol) => p.split(',').every((v, i) => Math.abs(Number(v) - Number(q.split(',')[i])) <= tol);
    assert.ok(near(arrived.strataPosition, here.strataPosition, 0.11), `${arrived.strataPosition} vs ${here.strataPosition}`);
    assert.ok(near(arrived.strataLook, here.strataLook, 0.11), `${arrived.strataLook} vs ${here.strataLook}`);
    // Measured in Chromium on software WebGPU: the link's view differs from its source by a mean
    // of 0.17 (the link rounds to 0.1 voxel and 0.1°); the same link with the camera moved 0.5
    // voxels sideways gives 0.84, turned 0.5° 0.67. (At the adaptive render scale, 0.5 there, the
    // three were 0.55, 0.76 and 0.75: too close to tell apart.)
    const dl = difference(original, shown);
    assert.ok(dl < 0.4, `the link shows the same view (mean difference ${dl.toFixed(2)}; a camera 0.5 voxels or 0.5° off gives 0.67 or more)`);
    assert.deepEqual([...errors, ...there.errors], [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('G walks on the ground: the camera comes down, stands, walks, and flies again', { timeout: 300_000 }, async () => {
  const browser = await launch(true);
  try {
    const page = await browser.newPage({ viewport: { width: 960, height: 540 } });
    const errors = watch(page);
    await page.addInitScript(() => localStorage.setItem('strata.help-seen', 'yes'));
    await page.goto(`${base}?radius=2&levels=0`);
    await ready(page);
    const data = () => page.evaluate(() => ({ ...document.getElementById('strata').dataset }));
    const height = (d) => Number(d.strataPosition.split(',')[1]);
    const flying = await data();
    assert.equal(flying.strataMotion, 'fly');
    await page.mouse.move(640, 300);
    await page.keyboard.press('g');
    await page.waitForFunction(() => {
      const d = document.getElementById('strata').dataset;
      return d.strataMotion === 'walk' && d.strataGrounded === 'true';
    }, null, { timeout: 120_000, polling: 250 });
    const standing = await data();
    assert.ok(height(standing) < height(flying) - 3, `the walker came down: ${flying.strataPosition} → ${standing.strataPosition}`);
    // Walking forward for a dozen frames moves it along the ground.
    await page.keyboard.down('w');
    await afterFrames(page, 12, { since: Number(standing.strataFrames) });
    await page.keyboard.up('w');
    const walked = await data();
    const [x0, , z0] = standing.strataPosition.split(',').map(Number);
    const [x1, , z1] = walked.strataPosition.split(',').map(Number);
    assert.ok(Math.hypot(x1 - x0, z1 - z0) > 0.5, `it walked: ${standing.strataPosition} → ${walked.strataPosition}`);
    await writeFile(join(artifacts, 'walking.png'), await page.screenshot());
    await page.keyboard.press('g');
    await page.waitForFunction(() => document.getElementById('strata').dataset.strataMotion === 'fly', null, { timeout: 60_000 });
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('a click on the terrain asks for pointer lock, and the captured mouse looks around', { timeout: 300_000 }, async (t) => {
  const browser = await launch(true);
  try {
    const page = await browser.newPage({ viewport: { width: 960, height: 540 } });
    await page.addInitScript(() => {
      localStorage.setItem('strata.help-seen', 'yes');
      window.lockRequests = 0;
      const request = Element.prototype.requestPointerLock;
      Element.prototype.requestPointerLock = function lock(...args) {
        window.lockRequests++;
        return request.apply(this, args);
      };
    });
    await page.goto(`${base}?radius=2&levels=0`);
    await ready(page);
    // A click on the panel, or a drag on the view (a brush stroke), does not ask.
    await page.mouse.click(30, 12);
    await page.mouse.move(640, 300);
    await page.mouse.down();
    await page.mouse.move(700, 320, { steps: 8 });
    await page.mouse.up();
    await afterFrames(page, 10);
    assert.equal(await page.evaluate(() => window.lockRequests), 0, 'only a click on the view asks for the mouse');
    await page.mouse.click(640, 300);
    await page.waitForFunction(() => window.lockRequests > 0, null, { timeout: 30_000 });
    const requestedBy = await page.evaluate(() => document.pointerLockElement?.className ?? 'not granted');
    // Under Xvfb the browser may or may not grant it; where it does, the app follows.
    if (requestedBy !== 'not granted') {
      await page.waitForFunction(() => document.getElementById('strata').dataset.strataLocked === 'true', null, { timeout: 30_000 });
      const look = async () => (await page.evaluate(() => document.getElementById('strata').dataset.strataLook)).split(',').map(Number);
      const turn = (from, to) => [((to[0] - from[0] + 540) % 360) - 180, to[1] - from[1]];
      const still = await look();
      await afterFrames(page, 10);
      assert.deepEqual(await look(), still, 'captured, a mouse that does not move does not turn the view');
      // 160 px right and 40 px down from the click, at 0.004 radians a pixel (motion_input in
      // src/app/input.rs): 36.7° of yaw to the right and 9.2° of pitch down.
      await page.mouse.move(800, 340, { steps: 5 });
      await page.waitForFunction((l) => document.getElementById('strata').dataset.strataLook !== l, still.join(','), { timeout: 30_000 });
      await afterFrames(page, 5);
      const turned = await look();
      const [yaw, pitch] = turn(still, turned);
      t.diagnostic(`the captured mouse turned the view by ${yaw.toFixed(1)}° of yaw and ${pitch.toFixed(1)}° of pitch`);
      assert.ok(Math.abs(yaw - 36.7) < 2 && Math.abs(pitch + 9.2) < 1, `the view turns by the mouse's movement: ${still} → ${turned}`);
      await afterFrames(page, 10);
      assert.deepEqual(await look(), turned, 'the view stops turning when the mouse stops');
      // Esc is the browser's own (a synthetic key press does not reach it): release as it does.
      await page.evaluate(() => document.exitPointerLock());
      await page.waitForFunction(() => document.getElementById('strata').dataset.strataLocked === 'false', null, { timeout: 30_000 });
      // Released, the mouse moving over the view no longer turns it.
      await page.mouse.move(700, 260, { steps: 5 });
      await afterFrames(page, 10);
      assert.deepEqual(await look(), turned, 'a released mouse does not turn the view');
    } else {
      t.diagnostic('pointer lock was not granted under this display: the captured mouse was not tried');
    }
    assert.equal(await page.evaluate(() => window.lockRequests), 1, 'one click, one request');
  } finally {
    await browser.close();
  }
});

test('on a touch screen one finger looks around and two fingers move the camera', { timeout: 300_000 }, async () => {
  const browser = await launch(true);
  try {
    const { page, errors } = await open(browser, `${base}?radius=2&levels=0`);
    await ready(page);
    const cdp = await page.context().newCDPSession(page);
    const touch = (type, points) => cdp.send('Input.dispatchTouchEvent', { type, touchPoints: points.map(([x, y], id) => ({ x, y, id })) });
    /** Moves fingers from `from` by (dx, dy) over several frames. */
    async function swipe(from, dx, dy) {
      await touch('touchStart', from);
      for (let i = 1; i <= 8; i++) {
        const n = await framesOf(page);
        await touch('touchMove', from.map(([x, y]) => [x + (dx * i) / 8, y + (dy * i) / 8]));
        await afterFrames(page, 1, { since: n });
      }
      await touch('touchEnd', []);
    }
    const state = () => page.evaluate(() => ({ ...document.getElementById('strata').dataset }));
    const before = await state();
    await swipe([[600, 300]], 160, 0);
    const turned = await state();
    assert.notEqual(turned.strataLook, before.strataLook, 'one finger turned the view');
    assert.equal(turned.strataPosition, before.strataPosition, 'one finger does not move the camera');
    assert.equal(turned.strataEdits, '0', 'nor sculpt');
    await swipe([[560, 360], [660, 360]], 0, -120);
    const moved = await state();
    assert.notEqual(moved.strataPosition, turned.strataPosition, 'two fingers moved the camera');
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('a lost GPU device is said once, with a Reload button, and an instance started after it gets a new one', { timeout: 300_000 }, async () => {
  const browser = await launch(true);
  try {
    const page = await browser.newPage({ viewport: { width: 960, height: 540 } });
    const errors = watch(page);
    // The browser loses a device only when its GPU fails; here the device's `lost` promise is
    // one the test settles, as a GPU reset would.
    await page.addInitScript(() => {
      localStorage.setItem('strata.help-seen', 'yes');
      const request = GPUAdapter.prototype.requestDevice;
      GPUAdapter.prototype.requestDevice = async function requestDevice(...args) {
        const device = await request.apply(this, args);
        window.devicesMade = (window.devicesMade ?? 0) + 1;
        const lost = new Promise((resolve) => { window.loseDevice = () => resolve({ reason: 'unknown', message: 'the GPU process was reset' }); });
        Object.defineProperty(device, 'lost', { value: lost });
        return device;
      };
    });
    await page.goto(`${base}?radius=1&levels=0`);
    await ready(page);
    await page.evaluate(() => window.loseDevice());
    await page.waitForSelector('#strata .strata-message button', { state: 'visible', timeout: 30_000 });
    const text = await page.textContent('#strata .strata-message');
    assert.match(text, /the GPU device was lost/);
    assert.match(text, /Reload/);
    await writeFile(join(artifacts, 'device-lost.png'), await page.screenshot());
    // The app may have stopped drawing: the browser's own frames are its chances to log again.
    await animationFrames(page, 60);
    const logged = errors.filter((e) => e.includes('device was lost'));
    assert.equal(logged.length, 1, `logged once, not every frame: ${logged.length}`);
    assert.equal(await page.locator('#strata .strata-message button').count(), 1, 'one Reload button');
    // An instance started after the loss gets a new device, not the lost one.
    const later = await page.evaluate(async () => {
      const { mount } = await import('./strata.js');
      const div = document.createElement('div');
      Object.assign(div.style, { position: 'fixed', left: '0', top: '0', width: '240px', height: '160px' });
      document.body.append(div);
      const ready = new Promise((ok, fail) => {
        div.addEventListener('ready', () => ok('ready'), { once: true });
        div.addEventListener('error', (e) => fail(new Error(e.detail.message)), { once: true });
        setTimeout(() => fail(new Error('not ready after 120 s')), 120_000);
      });
      await mount(div, { radius: 1, levels: 0 });
      return [await ready.catch((e) => e.message), window.devicesMade];
    });
    assert.deepEqual(later, ['ready', 2], 'ready, on a second device');
  } finally {
    await browser.close();
  }
});

test('bad URL parameters get a one-sentence message in the page', { timeout: 120_000 }, async () => {
  const browser = await launch(true);
  try {
    for (const [query, expected] of [['?density=cube', 'unknown density preset `cube`'], ['?seed=-4', '`seed=-4` is not valid'], ['?radius=99', '`radius=99`'], ['?bench=fast', '`bench=fast` is not valid: expected `mesh`']]) {
      const { page } = await open(browser, base + query);
      await page.waitForFunction(() => document.getElementById('strata').dataset.strataError, null, { timeout: 60_000 });
      const text = await page.textContent('#strata .strata-message');
      assert.ok(text.includes(expected), `${query}: ${text}`);
      assert.ok(await page.isVisible('#strata .strata-message'));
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
    await page.waitForFunction(() => document.getElementById('strata').dataset.strataError, null, { timeout: 60_000 });
    const text = await page.textContent('#strata .strata-message');
    assert.match(text, /WebGPU/);
    assert.match(text, /Chrome|Chromium/);
    assert.ok(await page.isVisible('#strata .strata-message'));
    await writeFile(join(artifacts, 'no-webgpu.png'), await page.screenshot());
  } finally {
    await browser.close();
  }
});
