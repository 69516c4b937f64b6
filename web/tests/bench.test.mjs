// The page's own meshing benchmark (`?bench=mesh`) on this machine's software WebGPU: it runs
// the batches `strata bench mesh` runs, shows its figures on the page and hands them to the
// element. The figures go to target/browser/bench.json (and the log) for BENCHMARKS.md; the
// test asserts what must hold, not how fast.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { writeFile } from 'node:fs/promises';
import { join } from 'node:path';
import { animationFrames, artifacts, base, launch, serve, watch } from './harness.mjs';

serve();

test('?bench=mesh measures cells per second on this browser\'s GPU and says so on the page', { timeout: 400_000 }, async () => {
  const browser = await launch(true);
  try {
    const page = await browser.newPage({ viewport: { width: 960, height: 540 } });
    const errors = watch(page);
    await page.addInitScript(() => {
      window.benchEvents = [];
      document.addEventListener('bench', (e) => window.benchEvents.push(e.detail), true);
    });
    await page.goto(`${base}?bench=mesh`);
    // Done, or stopped: a benchmark that fails says why at once instead of timing out.
    await page.waitForFunction(() => /^(\{|failed)/.test(document.getElementById('strata').dataset.strataBench ?? ''), null, { timeout: 360_000, polling: 500 });
    const stopped = await page.evaluate(() => document.getElementById('strata').dataset.strataError);
    assert.equal(stopped, undefined, 'the benchmark ran to the end');
    const figures = JSON.parse(await page.getAttribute('#strata', 'data-strata-bench'));
    console.log(`page benchmark: ${JSON.stringify({ date: new Date().toISOString(), ...figures })}`);
    await writeFile(join(artifacts, 'bench.json'), JSON.stringify({ date: new Date().toISOString(), ...figures }, null, 2));
    await animationFrames(page, 4);
    await writeFile(join(artifacts, 'bench.png'), await page.screenshot());
    assert.ok(figures.adapter.length > 0, 'the adapter is named');
    assert.equal(figures.batch, 64);
    assert.equal(figures.batches, 5);
    assert.equal(figures.chunkCells, 32);
    assert.ok(figures.msPerChunk > 0 && Number.isFinite(figures.msPerChunk), `ms per chunk ${figures.msPerChunk}`);
    const cells = 32 ** 3 / (figures.msPerChunk / 1000);
    assert.ok(Math.abs(figures.cellsPerSecond / cells - 1) < 1e-9, 'cells per second follow from ms per chunk');
    // The same chunks as `strata bench mesh` on lavapipe (3362 triangles per chunk there).
    assert.ok(Math.abs(figures.trianglesPerChunk - 3362) < 34, `triangles per chunk ${figures.trianglesPerChunk}`);
    assert.ok(figures.verticesPerTriangle > 0.5 && figures.verticesPerTriangle < 0.56, `vertices per triangle ${figures.verticesPerTriangle}`);
    const events = await page.evaluate(() => window.benchEvents);
    assert.equal(events.length, 6, `a bench event per finished batch (${events.length})`);
    assert.deepEqual(events.at(-1), { done: 6, of: 6, figures }, 'the last bench event carries the same figures');
    assert.ok(await page.isHidden('#strata .strata-overlay'), 'the loading overlay is gone');
    assert.ok(await page.isVisible('#strata canvas'), 'the figures are drawn on the page');
    const shown = await page.evaluate(() => document.getElementById('strata').dataset.strataError);
    assert.equal(shown, undefined, 'no error');
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});
