// Start-up as a new visitor sees it on this machine's software WebGPU (Chromium, 1280×720, the
// default radius-8 ring): the time from navigation to the download, the first build progress,
// the first terrain drawn, the whole view drawn (coarse: progress.covered) and the full ring,
// and the frame rate while the camera turns. The figures go to target/browser/startup.json (and the
// log) for BENCHMARKS.md; the test asserts what must hold, not how fast.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { writeFile } from 'node:fs/promises';
import { join } from 'node:path';
import { artifacts, base, launch, serve, watch } from './harness.mjs';

serve();

test('start-up at the default radius: first terrain, then the full ring, at a measured frame rate', { timeout: 400_000 }, async () => {
  const browser = await launch(true);
  try {
    const page = await browser.newPage({ viewport: { width: 1280, height: 720 } });
    await page.addInitScript(() => {
      localStorage.setItem('strata.help-seen', 'yes');
      window.startup = { fps: [] };
      const at = () => Math.round(performance.now());
      document.addEventListener('progress', (e) => {
        if (e.detail.phase === 'download') window.startup.downloadMs ??= at();
        if (e.detail.phase === 'build') window.startup.buildMs ??= at();
        if (e.detail.phase === 'build' && e.detail.triangles > 0) window.startup.firstTerrainMs ??= at();
        if (e.detail.phase === 'build' && e.detail.covered) window.startup.wholeViewMs ??= at();
      }, true);
      document.addEventListener('ready', (e) => { window.startup.readyMs = at(); window.startup.chunks = e.detail.chunks; }, true);
      document.addEventListener('stats', (e) => { if (window.startup.turning) window.startup.fps.push([e.detail.fps, e.detail.renderScale]); }, true);
    });
    const errors = watch(page);
    await page.goto(base);
    await page.waitForFunction(() => window.startup.readyMs, null, { timeout: 300_000, polling: 500 });
    // The frame rate while the camera turns (standing still, the page draws nothing).
    await page.mouse.move(700, 360);
    await page.evaluate(() => { window.startup.turning = true; });
    await page.keyboard.down('ArrowLeft');
    await page.waitForFunction(() => window.startup.fps.length >= 12, null, { timeout: 120_000, polling: 500 });
    await page.keyboard.up('ArrowLeft');
    const s = await page.evaluate(() => window.startup);
    const fps = s.fps.map(([f]) => f).sort((a, b) => a - b);
    const figures = {
      date: new Date().toISOString(),
      viewport: '1280x720',
      chunks: s.chunks,
      downloadMs: s.downloadMs,
      buildMs: s.buildMs,
      firstTerrainMs: s.firstTerrainMs,
      wholeViewMs: s.wholeViewMs,
      fullRingMs: s.readyMs,
      medianFpsTurning: fps[Math.floor(fps.length / 2)],
      renderScale: s.fps.at(-1)[1],
    };
    console.log(`start-up: ${JSON.stringify(figures)}`);
    await writeFile(join(artifacts, 'startup.json'), JSON.stringify(figures, null, 2));
    await writeFile(join(artifacts, 'startup.png'), await page.screenshot());
    assert.ok(figures.firstTerrainMs < figures.fullRingMs, 'terrain shows before the ring is full');
    assert.ok(figures.wholeViewMs < figures.fullRingMs, 'the whole view shows, coarse, before its detail is all built');
    assert.ok(figures.chunks > 1500, `the full radius-8 ring (${figures.chunks} chunks)`);
    assert.deepEqual(errors, [], 'no console errors');
  } finally {
    await browser.close();
  }
});
