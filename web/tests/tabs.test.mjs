// Two tabs on one world (two pages of one browser context, sharing its IndexedDB): one edits,
// the other shows it read-only until it takes the world over or opens a copy. Whatever the
// order, every stroke a tab was told was saved is in the world after a reload: the stored
// worlds are compared, patch for patch (`strata world info`'s digest), with worlds that one
// instance built from those strokes alone.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { writeFile } from 'node:fs/promises';
import { join } from 'node:path';
import { artifacts, base, launch, serve, watch } from './harness.mjs';

serve();

const strata = join(new URL('../..', import.meta.url).pathname, 'target', 'release', 'strata');

/** The small embed each tab shows: one chunk around the camera, kept in this browser. */
const ATTRIBUTES = { storage: 'browser', seed: '5', radius: '1', levels: '0', panel: 'false' };

/** Shows the embed on the served origin's blank page (emptied first); its handle is `window.handle`. */
async function show(page, attributes = ATTRIBUTES) {
  await page.evaluate(async (attrs) => {
    document.body.replaceChildren();
    await import('/strata.js');
    const element = document.createElement('strata-terrain');
    element.id = 'strata';
    element.style.cssText = 'display: block; width: 480px; height: 320px';
    for (const [k, v] of Object.entries(attrs)) element.setAttribute(k, v);
    document.body.append(element);
    window.handle = element.started;
  }, attributes);
  await page.waitForFunction(() => document.getElementById('strata')?.dataset.strataReady === 'true', null, { timeout: 200_000, polling: 250 });
}

async function tab(context) {
  const page = await context.newPage();
  const errors = watch(page);
  await page.goto(`${base}blank.html`);
  await show(page);
  return { page, errors };
}

const readOnly = (page) => page.evaluate(() => document.getElementById('strata').dataset.strataReadOnly ?? null);

/** The n-th stroke of the test: craters and mounds in two rows on the ground by the camera,
 * each overlapping the last, so their order counts (placed once the first tab's camera is known). */
const STROKES = Array.from({ length: 8 }, (_, n) => ({ mode: n % 2 ? 'raise' : 'dig', offset: [-12 + 8 * (n % 4), -20 - 8 * Math.floor(n / 4)], radius: 6, strength: 4, steps: 2 }));

/** Applies stroke `n`; resolves to 'applied' or the refusal's sentence. */
const stroke = (page, n) => page.evaluate((s) => window.handle.then((h) => h.applyStrokes([s])).then(() => 'applied', (e) => e.message), STROKES[n]);

/** Waits until the tab says every edit is in the browser's storage. */
const saved = (page) => page.waitForFunction(() => document.getElementById('strata').dataset.strataSaved === 'true', null, { timeout: 60_000, polling: 100 });

/** Digest of every edited sample of what `page`'s instance holds (`handle.save()`). */
async function digest(page, name) {
  const bytes = await page.evaluate(async () => Array.from(new Uint8Array(await (await (await window.handle).save()).arrayBuffer())));
  const path = join(artifacts, `${name}.strata`);
  await writeFile(path, Buffer.from(bytes));
  const o = spawnSync(strata, ['world', 'info', path, '--json'], { encoding: 'utf8' });
  assert.equal(o.status, 0, o.stderr);
  return JSON.parse(o.stdout).edits_sha256;
}

test('two tabs on one world: the second is read-only until it takes over or opens a copy, after a reload every stroke a tab was told was saved is there, and load() keeps unsaved edits unless told', { timeout: 900_000 }, async () => {
  const browser = await launch(true);
  try {
    const context = await browser.newContext({ viewport: { width: 480, height: 320 } });
    await context.addInitScript(() => localStorage.setItem('strata.help-seen', 'yes'));
    const a = await tab(context);
    assert.equal(await readOnly(a.page), null, 'the first tab edits the world');
    // The camera starts 45 voxels above the ground under it.
    const [x, y, z] = await a.page.evaluate(async () => (await window.handle).stats().position);
    for (const s of STROKES) {
      s.centre = [x + s.offset[0], y - 45, z + s.offset[1]];
      delete s.offset;
    }
    // Acknowledged: what the tab said was saved.
    const acknowledged = [];
    assert.equal(await stroke(a.page, 0), 'applied');
    await saved(a.page);
    acknowledged.push(0);
    const world = await a.page.evaluate(() => localStorage.getItem('strata.world'));
    assert.ok(world, 'the world is noted for the next visit');

    const b = await tab(context);
    assert.match(await readOnly(b.page) ?? '', /open for editing in another tab/, 'the second tab only shows it');
    assert.match(await stroke(b.page, 1), /open for editing in another tab/, 'and refuses strokes in one sentence');
    // B takes over: A saves, hands the world over, and is read-only in its turn.
    await b.page.evaluate(async () => (await window.handle).takeOver());
    await b.page.waitForFunction(() => !document.getElementById('strata').dataset.strataReadOnly, null, { timeout: 60_000, polling: 100 });
    await a.page.waitForFunction(() => !!document.getElementById('strata').dataset.strataReadOnly, null, { timeout: 60_000, polling: 100 });
    assert.equal(await stroke(b.page, 2), 'applied');
    await saved(b.page);
    acknowledged.push(2);
    assert.match(await stroke(a.page, 3), /open for editing in another tab/);
    // A takes it back while B's newest stroke is still unsaved: B saves it before it hands over.
    assert.equal(await stroke(b.page, 4), 'applied');
    acknowledged.push(4);
    await a.page.evaluate(async () => (await window.handle).takeOver());
    await a.page.waitForFunction(() => !document.getElementById('strata').dataset.strataReadOnly, null, { timeout: 60_000, polling: 100 });
    assert.equal(await stroke(a.page, 5), 'applied');
    await saved(a.page);
    acknowledged.push(5);
    // B goes on with a copy of the world as it shows it (strokes 0, 2 and 4), as a world of its own.
    await b.page.waitForFunction(() => !!document.getElementById('strata').dataset.strataReadOnly, null, { timeout: 60_000, polling: 100 });
    await b.page.evaluate(async () => (await window.handle).openCopy());
    await b.page.waitForFunction(() => !document.getElementById('strata').dataset.strataReadOnly, null, { timeout: 60_000, polling: 100 });
    assert.equal(await stroke(b.page, 6), 'applied');
    await saved(b.page);
    const copy = await b.page.evaluate(() => localStorage.getItem('strata.world'));
    assert.notEqual(copy, world, 'the copy is a world of its own');
    // The copy's tab leaves; the world's tab goes on, unaffected.
    await b.page.close();
    assert.equal(await stroke(a.page, 7), 'applied');
    await saved(a.page);
    acknowledged.push(7);
    assert.deepEqual(a.errors, [], 'no console errors in the first tab');
    assert.deepEqual(b.errors, [], 'no console errors in the second tab');

    // After a reload, each world holds exactly the strokes acknowledged on it, as one instance
    // that made them alone would (a fresh context: nothing stored).
    const stored = {};
    for (const [name, id] of [['world', world], ['copy', copy]]) {
      await a.page.evaluate((i) => localStorage.setItem('strata.world', i), id);
      await a.page.reload();
      await show(a.page);
      assert.equal(await readOnly(a.page), null);
      stored[name] = await digest(a.page, `tabs-${name}`);
    }
    const alone = await (await browser.newContext({ viewport: { width: 480, height: 320 } })).newPage();
    const aloneErrors = watch(alone);
    await alone.goto(`${base}blank.html`);
    for (const [name, strokes] of [['world', acknowledged], ['copy', [0, 2, 4, 6]]]) {
      await show(alone, { ...ATTRIBUTES, storage: 'none' });
      let last = null;
      for (const n of strokes) {
        assert.equal(await stroke(alone, n), 'applied');
        const now = await digest(alone, `tabs-${name}-alone`);
        assert.notEqual(now, last, `stroke ${n} changes the world`);
        last = now;
      }
      assert.equal(last, stored[name], `the ${name} holds every acknowledged stroke, bit for bit`);
    }
    // An instance with edits that are not saved anywhere (storage "none") keeps them when asked
    // to load a world, unless told to discard them.
    const loads = await alone.evaluate(async () => {
      const handle = await window.handle;
      const file = await handle.save();
      const said = (p) => p.then(() => 'opened', (e) => e.message);
      return [await said(handle.load(file)), await said(handle.load(file, { discard: 'maybe' })), await said(handle.load(file, { discard: true }))];
    });
    assert.match(loads[0], /edits that are not saved, so the world was not opened over them/);
    assert.match(loads[1], /`discard` is not valid/);
    assert.equal(loads[2], 'opened');
    assert.deepEqual(aloneErrors, []);
    assert.deepEqual(a.errors, [], 'no console errors after the reloads');
  } finally {
    await browser.close();
  }
});
