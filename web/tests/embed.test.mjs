// Browser tests of embedding (web/examples/embed.html): two instances on one page, each driven
// through its handle and heard through its events, under the strict CSP; see harness.mjs.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { writeFile } from 'node:fs/promises';
import { join } from 'node:path';
import { afterFrames, animationFrames, artifacts, base, blobBase64, close, echoSteps, framesOf, launch, open, pixels, recordEvents, serve, spread, watch } from './harness.mjs';

serve();

const strata = join(new URL('../..', import.meta.url).pathname, 'target', 'release', 'strata');

const example = () => `${base}examples/embed.html`;

/** Both instances of the example have built their first ring. */
const bothReady = (page) => page.waitForFunction(() => ['left', 'right'].every((id) => document.getElementById(id)?.dataset.strataReady === 'true'),
  null, { timeout: 200_000, polling: 250 });

const data = (page, id) => page.evaluate((i) => ({ ...document.getElementById(i).dataset }), id);

/** A handle's screenshot, as a PNG on disk and as pixels. */
async function shoot(page, browser, which, name) {
  const blob = await page.evaluateHandle(async (w) => {
    const handle = w === 'left' ? await document.getElementById('left').started : await (await import('./embed.js')).rightHandle;
    return handle.screenshot();
  }, which);
  assert.equal(await blob.evaluate((b) => b.type), 'image/png');
  const png = Buffer.from(await blobBase64(page, blob), 'base64');
  await writeFile(join(artifacts, `${name}.png`), png);
  return pixels(browser, png);
}

test('two instances render on one page and report progress, then ready, in order', { timeout: 400_000 }, async () => {
  const browser = await launch(true);
  try {
    const page = await browser.newPage({ viewport: { width: 1000, height: 600 } });
    const errors = watch(page);
    await recordEvents(page);
    await page.goto(example());
    await bothReady(page);
    await Promise.all(['left', 'right'].map((id) => afterFrames(page, 4, { id })));
    await writeFile(join(artifacts, 'embed.png'), await page.screenshot());
    for (const id of ['left', 'right']) {
      const shot = await shoot(page, browser, id, `embed-${id}`);
      assert.ok(spread(shot) > 10, `${id} shows terrain (luminance spread ${spread(shot).toFixed(1)})`);
      const kinds = (await page.evaluate(() => window.strataEvents)).filter(([target, type]) => target === id && type !== 'stats')
        .map(([, type, phase]) => `${type}${phase ? `:${phase}` : ''}`);
      assert.equal(kinds[0], 'progress:download', `${id}: ${kinds.slice(0, 4)}`);
      const readyAt = kinds.indexOf('ready');
      assert.ok(readyAt > 0 && kinds.indexOf('progress:build') < readyAt, `${id}: ${kinds.join(' ')}`);
      assert.ok(kinds.lastIndexOf('progress:build') < readyAt, `${id}: no progress after ready`);
      assert.ok(!kinds.includes('error'), `${id}: no error event`);
    }
    const stats = await page.evaluate(() => window.strataEvents.filter(([, type]) => type === 'stats').length);
    assert.ok(stats >= 2, 'stats events arrive');
    assert.deepEqual(errors, [], 'no console errors (CSP violations included)');
  } finally {
    await browser.close();
  }
});

test('an idle instance draws no frame until its handle or the person wakes it; the other stays idle', { timeout: 400_000 }, async () => {
  const browser = await launch(true);
  try {
    const { page, errors } = await open(browser, example(), { viewport: { width: 1000, height: 600 } });
    await bothReady(page);
    const idle = (id) => page.waitForFunction((i) => document.getElementById(i).dataset.strataIdle === 'true', id, { timeout: 120_000, polling: 100 });
    const frames = async () => Object.fromEntries(await Promise.all(['left', 'right'].map(async (id) => [id, await framesOf(page, id)])));
    // Idle, and egui's own last frame or two after the last change drawn (a dozen browser frames without one).
    const settled = async () => {
      for (let tries = 0; tries < 20; tries++) {
        await Promise.all(['left', 'right'].map(idle));
        const before = await frames();
        await animationFrames(page, 12);
        if (JSON.stringify(await frames()) === JSON.stringify(before)) return before;
      }
      throw new Error('the instances never settled');
    };
    const still = await settled();
    // Sixty of the browser's frames, a second at 60 Hz: neither instance draws one.
    await animationFrames(page, 60);
    assert.deepEqual(await frames(), still, 'idle instances draw no frame');
    // A command wakes its instance alone, which draws the new view and idles again.
    await page.evaluate(async () => (await document.getElementById('left').started).setCamera({ position: [40, 90, 40] }));
    await page.waitForFunction(() => document.getElementById('left').dataset.strataPosition === '40.0,90.0,40.0', null, { timeout: 60_000 });
    await idle('left');
    const after = await frames();
    assert.ok(after.left > still.left, `the left instance drew again (${still.left} → ${after.left})`);
    assert.equal(after.right, still.right, 'the right one stayed idle');
    // The person's input wakes it too: the mouse over the right instance.
    await page.mouse.move(750, 300);
    await page.mouse.move(760, 310);
    await page.waitForFunction((n) => Number(document.getElementById('right').dataset.strataFrames) > n, still.right, { timeout: 60_000 });
    await idle('right');
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await close(browser);
  }
});

test('bad options and attributes give an error event and a rejected promise, and nothing crashes', { timeout: 600_000 }, async () => {
  const browser = await launch(true);
  try {
    const { page, errors } = await open(browser, example(), { viewport: { width: 1000, height: 600 } });
    echoSteps(page);
    await bothReady(page);
    const outcome = await page.evaluate(async () => {
      const step = (s) => console.log(`step: ${s}`);
      const { mount } = await import('../strata.js');
      const tries = [{ radius: 99 }, { seed: 'seven' }, { density: 'cube' }, { colour: 'red' }, { position: [0, 1] }, 'not an object'];
      const results = [];
      for (const options of tries) {
        const div = document.createElement('div');
        document.body.append(div);
        const events = [];
        div.addEventListener('error', (e) => events.push(e.detail.message));
        const rejected = await mount(div, options).then(() => 'mounted', (e) => e.message);
        results.push({ rejected, events, canvas: div.querySelector('canvas') !== null });
        div.remove();
      }
      const element = document.createElement('strata-terrain');
      element.setAttribute('seed', 'minus one');
      const events = [];
      element.addEventListener('error', (e) => events.push(e.detail.message));
      document.body.append(element);
      await element.started;
      results.push({ rejected: await element.started, events, canvas: element.querySelector('canvas') !== null });
      // Attributes are reflected as properties; fixing them starts the instance (once for both).
      element.levels = 0;
      element.radius = 1;
      element.seed = 5;
      const reflected = [element.getAttribute('seed'), element.getAttribute('radius'), element.seed, element.renderScale];
      // Ready, or the instance's own sentence for why not (rather than a silent wait).
      const started = (e) => new Promise((ok, fail) => {
        e.addEventListener('ready', ok, { once: true });
        e.addEventListener('error', (event) => fail(new Error(event.detail.message)), { once: true });
        setTimeout(() => fail(new Error(`not ready after 150 s: ${JSON.stringify({ ...e.dataset })}, ${e.querySelectorAll('canvas').length} canvases`)), 150_000);
      });
      step('the fixed element starts');
      await started(element);
      const restarted = { reflected, canvases: element.querySelectorAll('canvas').length, chunks: element.dataset.strataChunks };
      element.remove();
      // An attribute set in the same task as the insertion: one instance, with it.
      const quick = document.createElement('strata-terrain');
      quick.levels = 0;
      quick.radius = 1;
      document.body.append(quick);
      quick.seed = 3;
      step('the element changed as it is inserted starts once');
      await started(quick);
      restarted.quick = [quick.querySelectorAll('canvas').length, quick.handle?.viewQuery().includes('seed=3')];
      quick.remove();
      // A change once the mount has begun: the instance on its way is dropped as it arrives,
      // and one with the change starts.
      const late = Object.assign(document.createElement('strata-terrain'), { levels: 0, radius: 1, seed: 3 });
      document.body.append(late);
      await new Promise((ok) => setTimeout(ok, 0));
      late.seed = 4;
      step('the element changed while it starts starts again');
      await started(late);
      restarted.late = [late.querySelectorAll('canvas').length, late.handle?.viewQuery().includes('seed=4')];
      late.remove();
      step('mounting twice, strokes and brush');
      // One element shows one instance.
      restarted.twice = await mount(document.getElementById('right'), {}).then(() => 'mounted', (e) => e.message);
      const handle = await (await import('./embed.js')).rightHandle;
      const strokes = await handle.applyStrokes([{ mode: 'dig', centre: [0, 0, 0], radius: 500 }]).then(() => 'applied', (e) => e.message);
      const brush = (() => { try { handle.setBrush({ mode: 'explode' }); return 'set'; } catch (e) { return e.message; } })();
      // A misspelt field is refused, not passed over; one left undefined counts as left out.
      const misspelt = (() => { try { handle.setBrush({ raduis: 8 }); return 'set'; } catch (e) { return e.message; } })();
      const misspeltStroke = await handle.applyStrokes([{ mode: 'dig', centre: [0, 0, 0], radius: 8, stength: 4 }]).then(() => 'applied', (e) => e.message);
      const leftOut = await handle.applyStrokes([{ mode: 'dig', centre: [0, 0, 0], radius: 8, strength: undefined }]).then(() => 'applied', (e) => e.message);
      const spare = document.body.appendChild(document.createElement('div'));
      const undefinedOption = await mount(spare, { seed: undefined, radius: 1, levels: 0, memory: 'small' })
        .then((h) => { h.destroy(); return 'mounted'; }, (e) => e.message);
      spare.remove();
      return { results, strokes, brush, restarted, misspelt, misspeltStroke, leftOut, undefinedOption };
    });
    const expected = ['option `radius: 99` is not valid: expected 0 to 16 chunks', 'option `seed: seven` is not valid', 'unknown density preset `cube`',
      'option `colour: red` is not valid: it is not an option', 'expected three numbers `x,y,z`', 'the options must be a plain object'];
    outcome.results.slice(0, expected.length).forEach((r, i) => {
      assert.ok(r.rejected.includes(expected[i]), `${i}: ${r.rejected}`);
      assert.deepEqual(r.events, [r.rejected], 'one error event with the same sentence');
      assert.equal(r.canvas, false, 'no canvas for an instance that did not start');
      assert.ok(!r.rejected.includes('\n'));
    });
    const element = outcome.results.at(-1);
    assert.equal(element.rejected, null, 'the element did not start');
    assert.equal(element.events.length, 1);
    assert.ok(element.events[0].includes('option `seed: minus one` is not valid'), element.events[0]);
    assert.ok(outcome.strokes.includes('stroke 1 is not valid: it needs a radius from 1 to 32'), outcome.strokes);
    assert.ok(outcome.brush.includes('the brush is not valid'), outcome.brush);
    assert.equal(outcome.misspelt, 'the brush is not valid: unknown field `raduis`, expected one of `mode`, `shape`, `radius`, `strength`, `falloff`, `material`');
    assert.ok(outcome.misspeltStroke.includes('unknown field `stength`'), outcome.misspeltStroke);
    assert.equal(outcome.leftOut, 'applied');
    assert.equal(outcome.undefinedOption, 'mounted', 'an option left undefined is left out');
    assert.deepEqual(outcome.restarted.reflected, ['5', '1', '5', null]);
    assert.equal(outcome.restarted.canvases, 1, 'one instance after the fix');
    assert.equal(outcome.restarted.chunks, String(3 * 3 * 7), 'the radius-1 ring');
    assert.deepEqual(outcome.restarted.quick, [1, true], 'a change as it is inserted starts one instance, with the change');
    assert.deepEqual(outcome.restarted.late, [1, true], 'a change while it starts starts one instance again, with the change');
    assert.ok(outcome.restarted.twice.includes('already shows Strata'), outcome.restarted.twice);
    // The camera moves through the handle, what is left out stays, and a bad value throws.
    const look = (await data(page, 'right')).strataLook;
    const camera = await page.evaluate(async () => {
      const handle = await (await import('./embed.js')).rightHandle;
      handle.setCamera({ position: [10, 80, -10] });
      const bad = (() => { try { handle.setCamera({ look: [0, 120] }); return 'moved'; } catch (e) { return e.message; } })();
      return bad;
    });
    assert.ok(camera.includes('camera look `0,120` is not valid: the pitch must be within ±89 degrees'), camera);
    await page.waitForFunction(() => document.getElementById('right').dataset.strataPosition === '10.0,80.0,-10.0', null, { timeout: 30_000 });
    assert.equal((await data(page, 'right')).strataLook, look, 'the direction stays');
    // The instances on the page go on.
    await afterFrames(page, 4, { id: 'right' });
    assert.deepEqual(errors.filter((e) => !/is not valid|plain object|unknown density|already shows Strata/.test(e)), [],
      'no console errors beyond the refused options, logged once each');
  } finally {
    await browser.close();
  }
});

test('terrains swapped on one page, each asked and removed by its own ready listener and the next made at once, all start and the page goes on', { timeout: 400_000 }, async () => {
  const browser = await launch(true, { gc: true });
  try {
    const { page, errors } = await open(browser, example(), { viewport: { width: 1000, height: 600 } });
    await bothReady(page);
    const steps = echoSteps(page);
    const count = 6;
    const started = () => steps.map((s) => Number(/^instance (\d+) is ready/.exec(s)?.[1]));
    await page.evaluate((last) => {
      const make = (i) => {
        const element = Object.assign(document.createElement('strata-terrain'), { id: `swap-${i}`, seed: 10 + i, radius: 1, levels: 0 });
        // Asked and removed in its own listener, as soon as the instance is ready.
        element.addEventListener('ready', () => {
          let answer;
          try {
            answer = element.handle.viewQuery().includes(`seed=${10 + i}`) ? '' : ' (its view query lacks its seed)';
          } catch (e) {
            answer = ` (its handle threw: ${e.message})`;
          }
          console.log(`step: instance ${i} is ready${answer}`);
          if (i < last) {
            element.remove();
            make(i + 1);
            // The garbage the removed instance leaves, collected at once and over the next
            // seconds: Chromium 156 once locked up here when each instance had its own device.
            for (const ms of [0, 50, 200, 600, 1500]) setTimeout(() => gc(), ms);
          }
        }, { once: true });
        document.body.append(element);
      };
      make(1);
    }, count);
    // A page that has locked up runs no timer of its own, nor answers Playwright: the wait is
    // bounded here.
    const last = page.waitForFunction((id) => document.getElementById(id)?.dataset.strataReady === 'true', `swap-${count}`, { polling: 500, timeout: 0 });
    last.catch(() => {}); // settled by the race below, or by the browser closing
    const limit = new Promise((_, fail) => setTimeout(() => fail(new Error(`the page stopped answering after instances ${started().join(', ') || 'none'} of ${count} started`)), count * 40_000).unref());
    await Promise.race([last, limit]);
    assert.deepEqual(steps, [1, 2, 3, 4, 5, 6].map((i) => `instance ${i} is ready`), 'each started, and its handle answered in its listener');
    await afterFrames(page, 4, { id: 'right' });
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await close(browser);
  }
});

test('a stroke through one handle changes that instance only; another radius keeps the world, another seed on an edited one is refused, a moved element keeps its instance; destroying one leaves the other running, and destroy() rejects what waits on it', { timeout: 600_000 }, async () => {
  const browser = await launch(true);
  try {
    const { page, errors } = await open(browser, example(), { viewport: { width: 1000, height: 600 } });
    await bothReady(page);
    const before = { left: await data(page, 'left'), right: await data(page, 'right') };
    // The same JSON as `strata --edits`: a crater in front of the right instance's camera.
    await page.evaluate(async () => {
      const handle = await (await import('./embed.js')).rightHandle;
      const [x, y, z] = handle.stats().position;
      await handle.applyStrokes([{ mode: 'dig', centre: [x, y - 30, z + 30], radius: 16, strength: 4, steps: 6 }]);
    });
    const after = { left: await data(page, 'left'), right: await data(page, 'right') };
    assert.notEqual(after.right.strataTriangles, before.right.strataTriangles, 'the stroke changed the right terrain');
    assert.equal(after.right.strataEdits, '1');
    assert.equal(after.left.strataTriangles, before.left.strataTriangles, 'the left terrain is untouched');
    assert.equal(after.left.strataEdits, '0');
    // An unedited world takes new parameters.
    await page.evaluate(async () => (await document.getElementById('left').started).setParams({ seed: 8, density: 'terrain:caves=0' }));
    await page.waitForFunction((n) => document.getElementById('left').dataset.strataReady === 'true'
      && document.getElementById('left').dataset.strataTriangles !== n, after.left.strataTriangles, { timeout: 240_000, polling: 250 });
    // The world comes back out of the handle as a .strata file, and opens in the other instance.
    const moved = await page.evaluate(async () => {
      const right = await (await import('./embed.js')).rightHandle;
      const left = await document.getElementById('left').started;
      const file = await right.save();
      const refused = await right.setParams({ seed: 5 }).then(() => 'changed', (e) => e.message);
      const junk = await left.load(new Blob(['not a world'])).then(() => 'opened', (e) => e.message);
      await left.load(file);
      return { size: file.size, refused, junk };
    });
    assert.ok(moved.size > 1000, `the sculpted world saves (${moved.size} bytes)`);
    assert.ok(moved.refused.includes('edit'), `new parameters are refused once edited: ${moved.refused}`);
    assert.ok(moved.junk.includes('not a world Strata can open'), moved.junk);
    await page.waitForFunction((n) => document.getElementById('left').dataset.strataReady === 'true'
      && document.getElementById('left').dataset.strataTriangles === n, after.right.strataTriangles, { timeout: 120_000, polling: 250 });
    assert.equal((await data(page, 'left')).strataPosition, (await data(page, 'right')).strataPosition, 'with its camera');

    // Another radius restarts the instance with the same world, bit for bit.
    const digest = async (name) => {
      const bytes = await page.evaluate(async () => Array.from(new Uint8Array(await (await document.getElementById('left').handle.save()).arrayBuffer())));
      const path = join(artifacts, `${name}.strata`);
      await writeFile(path, Buffer.from(bytes));
      const o = spawnSync(strata, ['world', 'info', path, '--json'], { encoding: 'utf8' });
      assert.equal(o.status, 0, o.stderr);
      return JSON.parse(o.stdout).edits_sha256;
    };
    const beforeRestart = { digest: await digest('embed-left-before-restart'), chunks: (await data(page, 'left')).strataChunks };
    await page.evaluate(async () => {
      const left = document.getElementById('left');
      const old = left.handle;
      left.setAttribute('radius', '2');
      while (left.handle === old || !left.handle) await new Promise((ok) => setTimeout(ok, 100));
      await left.started;
    });
    await page.waitForFunction((n) => document.getElementById('left').dataset.strataReady === 'true'
      && document.getElementById('left').dataset.strataChunks !== n, beforeRestart.chunks, { timeout: 200_000, polling: 250 });
    assert.equal(await digest('embed-left-after-restart'), beforeRestart.digest, 'the restarted instance holds the same edits');
    // An edited world refuses another seed: an error event, the attribute back, the same instance.
    const refused = await page.evaluate(async () => {
      const left = document.getElementById('left');
      const [handle, seed] = [left.handle, left.getAttribute('seed')];
      const said = new Promise((ok) => left.addEventListener('error', (e) => ok(e.detail.message), { once: true }));
      left.setAttribute('seed', '12345');
      return { message: await said, kept: left.getAttribute('seed') === seed, same: left.handle === handle };
    });
    assert.match(refused.message, /edit/, refused.message);
    assert.deepEqual([refused.kept, refused.same], [true, true]);
    // Moved to another place in the page, it is the same instance, still drawing.
    const relocated = await page.evaluate(async () => {
      const left = document.getElementById('left');
      const handle = left.handle;
      const box = document.createElement('div');
      document.body.append(box);
      box.append(left);
      await new Promise((ok) => setTimeout(ok, 500));
      return { same: left.handle === handle, destroyed: left.dataset.strataDestroyed ?? null };
    });
    assert.deepEqual(relocated, { same: true, destroyed: null });
    await afterFrames(page, 3, { id: 'left' });

    // Removing the <strata-terrain> element destroys its instance; the other goes on.
    await page.click('#remove');
    await page.waitForFunction(() => !document.getElementById('left'), null, { timeout: 10_000 });
    await afterFrames(page, 6, { id: 'right' });
    const right = await shoot(page, browser, 'right', 'embed-right-after-destroy');
    assert.ok(spread(right) > 10, 'the right instance still renders');
    // Destroying an instance settles what still waits on it: save(), applyStrokes() and
    // screenshot() reject with one sentence instead of leaving their callers waiting.
    const pending = await page.evaluate(async () => {
      const handle = await (await import('./embed.js')).rightHandle;
      const [x, y, z] = handle.stats().position;
      const waits = [handle.save(), handle.applyStrokes([{ mode: 'raise', centre: [x, y - 30, z + 30], radius: 8, strength: 2, steps: 2 }]), handle.screenshot()];
      handle.destroy();
      const late = new Promise((settle) => setTimeout(() => settle('still waiting 20 s later'), 20_000));
      return Promise.all(waits.map((p) => Promise.race([p.then(() => 'resolved', (e) => e.message), late])));
    });
    assert.deepEqual(pending, Array(3).fill('this Strata instance was destroyed before it answered'));
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});

test('small embeds start with the panel collapsed behind a button that opens it, and the loading card lies over the view; panel="true" or a wide view opens it', { timeout: 400_000 }, async () => {
  const browser = await launch(true);
  try {
    const { page, errors } = await open(browser, `${base}blank.html`, { viewport: { width: 1000, height: 1240 } });
    // id: [left, top, width, attributes, whether the panel starts open]; 400 px high each.
    const embeds = { a: [0, 0, 480, {}, false], b: [500, 0, 480, {}, false], open: [0, 420, 480, { panel: 'true' }, true], wide: [0, 840, 1000, {}, true] };
    await page.evaluate(async (all) => {
      await import('/strata.js');
      window.cards = {};
      for (const [id, [left, top, width, attributes]] of Object.entries(all)) {
        const element = document.createElement('strata-terrain');
        element.id = id;
        element.style.cssText = `position: absolute; left: ${left}px; top: ${top}px; width: ${width}px; height: 400px`;
        for (const [k, v] of Object.entries({ seed: '5', radius: '2', levels: '0', memory: 'small', look: '200,-30', ...attributes })) element.setAttribute(k, v);
        // Where the card lies while the ring builds, once the overlay has heard the same event.
        element.addEventListener('progress', ({ detail }) => detail.phase === 'build' && queueMicrotask(() => {
          const card = element.querySelector('.strata-progress-card').getBoundingClientRect();
          if (card.width) window.cards[id] = { panel: Number(element.dataset.strataPanel), left: card.left - left, right: card.right - left };
        }));
        document.body.append(element);
      }
    }, embeds);
    await page.waitForFunction((ids) => ids.every((id) => document.getElementById(id).dataset.strataReady === 'true'), Object.keys(embeds), { timeout: 240_000, polling: 250 });
    const panel = async (id) => Number(await page.evaluate((i) => document.getElementById(i).dataset.strataPanel, id));
    // Open, the panel is about 230 px (a little more where its figures are wider); collapsed, 0.
    const opened = (w) => w >= 220 && w <= 320;
    const cards = await page.evaluate(() => window.cards);
    for (const [id, [, , width, , open]] of Object.entries(embeds)) {
      const now = await panel(id);
      assert.ok(open ? opened(now) : now === 0, `${id}: the panel is ${open ? 'open' : 'collapsed'} (${now} px)`);
      const card = cards[id];
      assert.ok(card && (open ? opened(card.panel) : card.panel === 0), `${id}: the card was seen while building, beside the panel: ${JSON.stringify(card)}`);
      const view = card.panel + (width - card.panel) / 2;
      assert.ok(card.left >= card.panel && Math.abs((card.left + card.right) / 2 - view) <= 2, `${id}: the card is centred over the view right of the ${card.panel} px panel: ${JSON.stringify(card)}`);
    }

    // The collapsed panel's button, 8 px in from the view's top left, opens it; the click is the
    // button's, not the view's (no pointer lock). A click, not a press held over frames: a frame
    // here may take a second, and egui counts a press of 0.8 s or more as a drag.
    await page.mouse.move(28, 17);
    await afterFrames(page, 2, { id: 'a' });
    await page.mouse.click(28, 17);
    await page.waitForFunction(() => Number(document.getElementById('a').dataset.strataPanel) > 0, null, { timeout: 30_000, polling: 100 });
    assert.ok(opened(await panel('a')), `the button opens it (${await panel('a')} px)`);
    await page.mouse.move(990, 1230);
    await afterFrames(page, 3, { id: 'b' });
    assert.deepEqual([await panel('b'), (await data(page, 'a')).strataLocked], [0, 'false'], 'the other stays collapsed, and the view was not clicked');
    await writeFile(join(artifacts, 'embed-panel.png'), await page.screenshot());
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await close(browser);
  }
});
