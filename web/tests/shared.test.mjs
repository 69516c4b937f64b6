// Shared worlds in the browser, as two people use them: a real `strata serve --web dist` on a
// free loopback port, two browser contexts as two people. One shares the world, the other opens
// its edit link; a stroke by one shows in the other's view and each sees the other's marker; a
// view link watches and cannot edit; the server killed and started again shows reconnecting,
// then live, with the strokes made meanwhile applied (also from a page that went away and came
// back); a reload comes back to the shared world. And the embed: `handle.share()`, the `world`
// attribute, `peer` and `remote-edit` events, undo through the server, and every client's
// density equal to the server's bit for bit.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, spawnSync } from 'node:child_process';
import { createServer } from 'node:net';
import { mkdtemp, readFile, writeFile } from 'node:fs/promises';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { createInterface } from 'node:readline';
import { afterFrames, artifacts, close, framesOf, launch, open, pixels } from './harness.mjs';

const root = new URL('../..', import.meta.url).pathname;
const strata = join(root, 'target', 'release', 'strata');

/** A free loopback port, chosen once so that a restarted server is where the pages look. */
async function freePort() {
  const probe = createServer();
  await new Promise((ok) => probe.listen(0, '127.0.0.1', ok));
  const { port } = probe.address();
  await new Promise((ok) => probe.close(ok));
  return port;
}

/** `strata serve` with the web app (and `more` arguments), once its first line says where it listens. */
async function startServer(db, port, more = []) {
  const child = spawn(strata, ['serve', '--web', join(root, 'dist'), '--db', db, '--addr', `127.0.0.1:${port}`, ...more],
    { stdio: ['ignore', 'pipe', 'inherit'], env: { ...process.env, RUST_LOG: 'warn' } });
  const first = await new Promise((ok, fail) => {
    createInterface({ input: child.stdout }).once('line', ok);
    child.once('exit', (code) => fail(new Error(`strata serve exited with ${code}`)));
  });
  assert.equal(first, `strata serve: listening on http://127.0.0.1:${port}`);
  return child;
}

/**
 * The page's shared-world state (`data-strata-share`) once it matches `want`: any of `live`,
 * `access`, `waiting` (a number), `revision`, `waitingAbove`, `state` (a prefix) and `peerHere` (someone
 * else is here, with a position).
 */
async function share(page, want, what) {
  const handle = await page.waitForFunction((w) => {
    const text = document.getElementById('strata').dataset.strataShare;
    const s = text && JSON.parse(text);
    const fits = s
      && (w.live === undefined || s.live === w.live)
      && (w.access === undefined || s.access === w.access)
      && (w.waiting === undefined || s.waiting === w.waiting)
      && (w.revision === undefined || s.revision === w.revision)
      && (w.revisionAbove === undefined || s.revision > w.revisionAbove)
      && (w.waitingAbove === undefined || s.waiting > w.waitingAbove)
      && (w.state === undefined || s.state.startsWith(w.state))
      && (!w.peerHere || s.peers.some((p) => p.position));
    return fits ? s : null;
  }, want, { timeout: 120_000, polling: 100 }).catch(async (e) => {
    const now = await page.evaluate(() => [document.getElementById('strata').dataset.strataShare, document.getElementById('strata').dataset.strataError]);
    throw new Error(`${what}: ${e.message} (share state ${now[0]}, error ${now[1]})`);
  });
  return handle.jsonValue();
}

/** `strata ARGS…`, which must succeed; its standard output. */
function run(...args) {
  const o = spawnSync(strata, args, { encoding: 'utf8', env: { ...process.env, RUST_LOG: 'warn' } });
  assert.equal(o.status, 0, `strata ${args.join(' ')}: ${o.stderr}`);
  return o.stdout;
}

/** A world file's revision and the digest of its edited samples (`strata world info --json`). */
function worldInfo(path) {
  const info = JSON.parse(run('world', 'info', path, '--json'));
  return { revision: info.revision, edits: info.edits_sha256 };
}

const triangles = (page) => page.evaluate(() => Number(document.getElementById('strata').dataset.strataTriangles));

const ready = (page) => page.waitForFunction(() => document.getElementById('strata').dataset.strataReady === 'true', null, { timeout: 200_000, polling: 250 });

/** Holds the left button on the ground in the lower middle of the view for 12 frames and 1.5 s. */
async function sculpt(page) {
  await page.mouse.move(690, 480);
  await page.waitForFunction(() => document.getElementById('strata').dataset.strataHit === 'true', null, { timeout: 60_000 });
  const frames = await framesOf(page);
  await page.mouse.down();
  await Promise.all([page.waitForTimeout(1500), afterFrames(page, 12, { since: frames })]);
  await page.mouse.up();
}

/** The mean absolute difference (0 to 255) of two screenshots over the terrain view: right of
 * the panel and below the shared world's box. */
async function difference(browser, a, b) {
  const [p, q] = [await pixels(browser, a), await pixels(browser, b)];
  let [sum, n] = [0, 0];
  for (let y = 220; y < p.height; y++) {
    for (let x = 270; x < p.width; x++) {
      const i = (y * p.width + x) * 4;
      sum += Math.abs(p.rgba[i] - q.rgba[i]) + Math.abs(p.rgba[i + 1] - q.rgba[i + 1]) + Math.abs(p.rgba[i + 2] - q.rgba[i + 2]);
      n += 3;
    }
  }
  return sum / n;
}

/** Counts `remote-edit` events on the page's instance, each with its time (ms since 1970). */
async function countRemoteEdits(page) {
  await page.evaluate(() => {
    window.remoteEdits = [];
    document.getElementById('strata').addEventListener('remote-edit', (e) => window.remoteEdits.push([Date.now(), e.detail]));
  });
}

/** Notes when the page first has an edit waiting for the server: when it sent its first drag. */
async function noteFirstSend(page) {
  await page.evaluate(() => {
    const element = document.getElementById('strata');
    new MutationObserver(() => {
      const s = JSON.parse(element.dataset.strataShare ?? '{}');
      if (s.waiting > 0 && !window.firstSend) window.firstSend = Date.now();
    }).observe(element, { attributes: true, attributeFilter: ['data-strata-share'] });
  });
}

test('two people sculpt one shared world, see each other, a view link watches, and a server restart loses nothing', { timeout: 900_000 }, async () => {
  const dir = await mkdtemp(join(tmpdir(), 'strata-shared-'));
  const db = join(dir, 'worlds.sqlite');
  const port = await freePort();
  let server = await startServer(db, port);
  const url = `http://127.0.0.1:${port}/`;
  const browser = await launch(true);
  try {
    // Ann builds a world and shares it.
    const { page: ann, errors: annErrors } = await open(browser, `${url}?radius=2&levels=0&look=0,-55`);
    await ready(ann);
    await ann.waitForSelector('#strata-share:not([hidden])', { timeout: 60_000 });
    await ann.click('#strata-share');
    const links = await (await ann.waitForFunction(() => {
      const d = document.getElementById('strata-share').dataset;
      return d.strataEdit && { edit: d.strataEdit, view: d.strataView };
    }, null, { timeout: 60_000 })).jsonValue();
    assert.match(links.edit, /^http:\/\/127\.0\.0\.1:\d+\/#world=[0-9a-f]{16}&key=[0-9a-f]{32}$/);
    assert.notEqual(links.edit, links.view);
    await share(ann, { live: true }, 'Ann is live');
    // Bo opens the edit link in another browser context (another person).
    const fragment = (link) => link.slice(link.indexOf('#'));
    const { page: bo, errors: boErrors } = await open(browser, `${url}?radius=2&levels=0${fragment(links.edit)}`);
    await ready(bo);
    await share(bo, { live: true, access: 'edit' }, 'Bo is live');
    // Each sees the other: in the page's list and as a marker with a position.
    await share(ann, { peerHere: true }, 'Ann sees Bo');
    await share(bo, { peerHere: true }, 'Bo sees Ann');
    // Bo sculpts; Ann hears of it within a second of Bo sending it, and her mesh and view change.
    await countRemoteEdits(ann);
    await noteFirstSend(bo);
    await afterFrames(ann, 4);
    const annBefore = await ann.screenshot();
    const trianglesBefore = await triangles(ann);
    await sculpt(bo);
    await ann.waitForFunction(() => window.remoteEdits.length > 0, null, { timeout: 60_000, polling: 50 });
    const [sent, seen] = [await bo.evaluate(() => window.firstSend), await ann.evaluate(() => window.remoteEdits[0][0])];
    console.log(`Ann heard of Bo's first drag ${seen - sent} ms after Bo sent it`);
    assert.ok(seen - sent < 1000, `Ann saw Bo's stroke ${seen - sent} ms after it was sent`);
    await share(bo, { waiting: 0 }, 'Bo\'s stroke is acknowledged');
    await ann.waitForFunction((t) => Number(document.getElementById('strata').dataset.strataTriangles) !== t, trianglesBefore, { timeout: 60_000 });
    await afterFrames(ann, 10);
    const annAfter = await ann.screenshot();
    await writeFile(join(artifacts, 'shared-ann-before.png'), annBefore);
    await writeFile(join(artifacts, 'shared-ann.png'), annAfter);
    await writeFile(join(artifacts, 'shared-bo.png'), await bo.screenshot());
    const changed = await difference(browser, annBefore, annAfter);
    assert.ok(changed > 1, `Bo's stroke changed Ann's view (mean difference ${changed.toFixed(2)})`);
    // The server goes away: both say so, and Bo's strokes wait; it comes back: they are applied.
    const annHeld = (await share(ann, { live: true }, 'Ann is live')).revision;
    server.kill('SIGKILL');
    await share(bo, { state: 'reconnecting' }, 'Bo says reconnecting');
    await share(ann, { state: 'reconnecting' }, 'Ann says reconnecting');
    await sculpt(bo);
    const waiting = await share(bo, { waitingAbove: 0 }, 'Bo\'s offline strokes wait');
    assert.match(waiting.state, /edits? waiting/);
    server = await startServer(db, port);
    await share(bo, { live: true, waiting: 0 }, 'Bo is live again with nothing waiting');
    // Ann has them: as an update, or in her reconnection's catch-up if that comes after them.
    await share(ann, { live: true, revisionAbove: annHeld }, 'Ann is live again, with Bo\'s strokes');
    // Strokes still waiting when the page goes away are kept by the tab and sent when it is back.
    const annHad = (await share(ann, { live: true }, 'Ann is live')).revision;
    server.kill('SIGKILL');
    await share(bo, { state: 'reconnecting' }, 'Bo says reconnecting again');
    await sculpt(bo);
    await share(bo, { waitingAbove: 0 }, 'Bo\'s second offline stroke waits');
    await bo.goto('about:blank');
    server = await startServer(db, port);
    await bo.goto(`${url}?radius=2&levels=0${fragment(links.edit)}`);
    await ready(bo);
    await share(bo, { live: true, waiting: 0 }, 'Bo\'s kept strokes are sent');
    // Ann has them: as an update, or in her reconnection's catch-up if that comes after them.
    await share(ann, { live: true, revisionAbove: annHad }, 'Ann has Bo\'s kept strokes');
    // A reload comes back to the shared world, as the server has it.
    const revision = (await share(ann, { live: true }, 'Ann')).revision;
    await ann.close();
    await bo.reload();
    await ready(bo);
    const back = await share(bo, { live: true }, 'Bo is back after a reload');
    assert.ok(back.revision >= revision, `the reloaded page has revision ${back.revision}, the server ${revision}`);
    await bo.close();
    // A view link: it watches, and its strokes are refused in one sentence.
    const { page: cy } = await open(browser, `${url}?radius=2&levels=0${fragment(links.view)}`);
    await ready(cy);
    const watching = await share(cy, { live: true, access: 'view' }, 'Cy watches');
    assert.ok(watching.state.includes('view only'), watching.state);
    await sculpt(cy);
    await cy.waitForFunction(() => (document.getElementById('strata').dataset.strataError ?? '').includes('view link'), null, { timeout: 60_000 });
    const cyRevision = (await share(cy, { live: true }, 'Cy')).revision;
    assert.equal(cyRevision, back.revision, 'the view link changed nothing');
    await cy.close();
    // Left out: the lost connection's own messages, and about:blank refusing the harness's
    // init script its localStorage while Bo's page was away.
    const unexpected = [...annErrors, ...boErrors].filter((e) => !e.includes('WebSocket') && !e.includes("Failed to read the 'localStorage' property"));
    assert.deepEqual(unexpected, [], 'no console errors but the lost connection');
  } finally {
    await close(browser);
    server.kill('SIGKILL');
  }
});

/** An embed on a page of the server's origin (its health check's, emptied: the server has no
 * page with an embed): `mount` with `options`, or `<strata-terrain>` with `attributes`; either
 * way its element is `#strata` and its handle `window.handle`. */
async function embed(browser, url, { options, attributes }) {
  const { page, errors } = await open(browser, `${url}api/health`);
  await page.evaluate(async ({ options, attributes }) => {
    document.body.replaceChildren();
    document.body.style.margin = '0';
    const { mount } = await import('/strata.js');
    const element = document.createElement(attributes ? 'strata-terrain' : 'div');
    element.id = 'strata';
    element.style.cssText = 'display: block; width: 960px; height: 540px';
    for (const [k, v] of Object.entries(attributes ?? {})) element.setAttribute(k, v);
    window.heard = [];
    for (const kind of ['peer', 'remote-edit']) element.addEventListener(kind, (e) => window.heard.push([kind, e.detail]));
    document.body.append(element);
    window.handle = attributes ? element.started : mount(element, options);
  }, { options, attributes });
  await ready(page);
  return { page, errors };
}

/** What the page's instance saves, as a world file on disk: its revision and digest. */
async function saved(page, dir, name) {
  const bytes = await page.evaluate(async () => {
    const blob = await (await window.handle).save();
    return Array.from(new Uint8Array(await blob.arrayBuffer()));
  });
  const path = join(dir, `${name}.strata`);
  await writeFile(path, Buffer.from(bytes));
  return worldInfo(path).edits;
}

/** The world on the server now (`strata world pull`). */
function pulled(link, dir) {
  const path = join(dir, 'pulled.strata');
  run('world', 'pull', link, '--out', path);
  return worldInfo(path);
}

const heard = (page, kind) => page.evaluate((k) => window.heard.filter(([type]) => type === k).map(([, d]) => d), kind);

test('an embed shares its world and hears who comes and goes; undo through the server takes back only your own strokes; what the server refuses is taken back; every density ends equal to the server\'s', { timeout: 900_000 }, async () => {
  const dir = await mkdtemp(join(tmpdir(), 'strata-embed-shared-'));
  const [db, port] = [join(dir, 'worlds.sqlite'), await freePort()];
  let server = await startServer(db, port);
  const url = `http://127.0.0.1:${port}/`;
  const browser = await launch(true);
  try {
    // Dee's embed shares its world: the handle resolves to the two links.
    const { page: dee, errors: deeErrors } = await embed(browser, url, { options: { radius: 2, levels: 0, look: [0, -55] } });
    const links = await dee.evaluate(async () => (await window.handle).share());
    assert.match(links.edit, /^http:\/\/127\.0\.0\.1:\d+\/#world=[0-9a-f]{16}&key=[0-9a-f]{32}$/);
    assert.ok(links.view.includes(`#world=${links.world}&key=`) && links.view !== links.edit, JSON.stringify(links));
    await share(dee, { live: true, access: 'edit' }, 'Dee is live');
    const pristine = pulled(links.edit, dir).edits;
    // Eve's embed opens the edit link from its `world` attribute; Dee hears her come.
    const { page: eve, errors: eveErrors } = await embed(browser, url, { attributes: { world: links.edit, radius: 2, levels: 0 } });
    await share(eve, { live: true, access: 'edit' }, 'Eve is live');
    await dee.waitForFunction(() => window.heard.some(([type, d]) => type === 'peer' && d.kind === 'join'), null, { timeout: 60_000 });
    // Dee sculpts: Eve hears of it, and once it settles both densities are the server's, bit for bit.
    await sculpt(dee);
    await share(dee, { waiting: 0 }, 'Dee\'s stroke is acknowledged');
    await eve.waitForFunction(() => window.heard.some(([type]) => type === 'remote-edit'), null, { timeout: 60_000 });
    const afterDee = pulled(links.edit, dir);
    assert.notEqual(afterDee.edits, pristine, 'Dee\'s stroke is in the world');
    for (const page of [dee, eve]) await share(page, { revision: afterDee.revision }, 'at the server\'s revision');
    assert.equal(await saved(dee, dir, 'dee'), afterDee.edits, 'Dee, who drew the stroke, holds the server\'s density bit for bit');
    assert.equal(await saved(eve, dir, 'eve'), afterDee.edits, 'Eve holds the server\'s density bit for bit');
    // Eve sculpts over the same ground (the world's camera is Dee's): Dee's undo would break her
    // work, so it is refused in one sentence and changes nothing.
    await sculpt(eve);
    await share(eve, { waiting: 0 }, 'Eve\'s stroke is acknowledged');
    const afterEve = pulled(links.edit, dir);
    await dee.keyboard.press('Control+z');
    await dee.waitForFunction(() => (document.getElementById('strata').dataset.strataError ?? '').includes('edited there since'), null, { timeout: 60_000 });
    await share(dee, { waiting: 0 }, 'Dee\'s undo is answered');
    assert.deepEqual(pulled(links.edit, dir), afterEve, 'a refused undo changes nothing');
    // Eve undoes hers; then Dee's undo goes through, and the world is as it was made.
    await eve.keyboard.press('Control+z');
    await share(eve, { waiting: 0, revision: afterEve.revision + 1 }, 'Eve\'s undo is applied');
    await dee.keyboard.press('Control+z');
    await share(dee, { waiting: 0, revision: afterEve.revision + 2 }, 'Dee\'s undo is applied after all');
    await share(eve, { revision: afterEve.revision + 2 }, 'Eve sees both undos');
    assert.equal(pulled(links.edit, dir).edits, pristine, 'both strokes are taken back, bit for bit');
    assert.equal(await saved(eve, dir, 'eve-undone'), pristine);
    assert.equal(await saved(dee, dir, 'dee-undone'), pristine);
    assert.ok((await heard(dee, 'remote-edit')).some((e) => e.by.length > 0), 'Dee heard of Eve\'s edits, by name');
    // Eve leaves; Dee hears her go.
    const eveName = (await heard(dee, 'peer')).find((e) => e.kind === 'join').name;
    await eve.close();
    await dee.waitForFunction((n) => window.heard.some(([type, d]) => type === 'peer' && d.kind === 'leave' && d.name === n), eveName, { timeout: 60_000 });
    // A server that takes one brush step a second from a connection refuses most of Dee's drags:
    // what her page drew of them is taken back (it loads the world from the server again).
    server.kill('SIGKILL');
    server = await startServer(db, port, ['--max-brush-steps', '1']);
    await share(dee, { live: true }, 'Dee is live on the strict server');
    await sculpt(dee);
    await dee.waitForFunction(() => (document.getElementById('strata').dataset.strataError ?? '').includes('brush steps a second'), null, { timeout: 60_000 });
    await share(dee, { live: true, waiting: 0 }, 'Dee has nothing waiting');
    const strict = pulled(links.edit, dir);
    await share(dee, { revision: strict.revision }, 'Dee is at the strict server\'s revision');
    assert.equal(await saved(dee, dir, 'dee-refused'), strict.edits, 'Dee\'s density is the server\'s, without the refused drags');
    await dee.close();
    // Left out: the refused undo's and drags' sentences, the lost connection's own messages, and
    // the browser asking the health check's page for a /favicon.ico that the server lacks.
    const expected = ['edited there since', 'brush steps a second', 'WebSocket', '404 (Not Found)'];
    const unexpected = [...deeErrors, ...eveErrors].filter((e) => !expected.some((x) => e.includes(x)));
    assert.deepEqual(unexpected, [], 'no console errors but the refusals and the lost connection');
  } finally {
    await close(browser);
    server.kill('SIGKILL');
  }
});
