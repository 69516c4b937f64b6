// The npm package as an embedder meets it: the tarball scripts/package.sh packed into
// target/npm/, installed into a new Vite app (web/tests/vite-app/, copied to target/npm/) and
// type-checked there, run by Vite's dev server and by its production build, and loaded by a page
// of one origin from another, pinned with Subresource Integrity.

import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync, spawnSync } from 'node:child_process';
import { cp, mkdir, readFile, readdir, rm, writeFile } from 'node:fs/promises';
import { createServer } from 'node:http';
import { join } from 'node:path';
import { build, createServer as createViteServer } from 'vite';
import { artifacts, blobBase64, close, contentType, launch, pixels, recordEvents, requestPath, spread, watch } from './harness.mjs';

const root = new URL('../..', import.meta.url).pathname;
const npm = join(root, 'target', 'npm');
const app = join(npm, 'vite-app');
const installed = join(app, 'node_modules', 'strata-terrain');
const tsc = join(root, 'web', 'tests', 'node_modules', 'typescript', 'bin', 'tsc');

let browser;
const servers = [];

before(async () => {
  await mkdir(artifacts, { recursive: true });
  const version = (await readFile(join(root, 'web', 'Cargo.toml'), 'utf8')).match(/^version = "(.+)"$/m)[1];
  const tarball = `strata-terrain-${version}.tgz`;
  assert.ok((await readdir(npm)).includes(tarball), `scripts/package.sh packed target/npm/${tarball}, the web crate's version`);
  const [packed] = JSON.parse(await readFile(join(npm, 'pack.json'), 'utf8'));
  console.log(`${tarball}: ${(packed.size / 1e6).toFixed(2)} MB packed, ${(packed.unpackedSize / 1e6).toFixed(2)} MB unpacked, files ${packed.files.map((f) => f.path).join(' ')}`);
  await rm(app, { recursive: true, force: true });
  await cp(join(root, 'web', 'tests', 'vite-app'), app, { recursive: true });
  execFileSync('npm', ['install', '--offline', '--no-audit', '--no-fund', join(npm, tarball)], { cwd: app, stdio: 'inherit' });
  browser = await launch(true);
});

after(async () => {
  for (const s of servers) s.close();
  if (browser) await close(browser);
});

/**
 * Serves files on 127.0.0.1 (a port, so an origin, of its own): `route(path)` gives the file
 * and the headers to send, or null for a 404. Resolves to its origin.
 */
async function serveFiles(route) {
  const server = createServer(async (req, res) => {
    const path = requestPath(req);
    const found = await route(path);
    if (!found) return res.writeHead(404).end('not found');
    const body = typeof found.body === 'string' || found.body instanceof Buffer ? found.body : await readFile(found.file);
    res.writeHead(200, { 'content-type': contentType(path), ...found.headers }).end(body);
  });
  servers.push(server);
  await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
  return `http://127.0.0.1:${server.address().port}`;
}

const ELEMENTS = ['declared', 'mounted'];

/** Runs `use(url)` against a Vite dev server, which is closed after, whatever happens. */
async function onDevServer(server, use) {
  try {
    await server.listen();
    return await use(server.resolvedUrls.local[0]);
  } finally {
    await server.close();
  }
}

/** The terrain view of element `id`'s instance (an element's own, or the app's `mount()` handle), as pixels. */
async function terrainOf(page, id) {
  const blob = await page.evaluateHandle(async (i) => (await (document.getElementById(i).started ?? window.strataHandle)).screenshot(), id);
  return pixels(browser, Buffer.from(await blobBase64(page, blob), 'base64'));
}

/** The Vite app at `url`: both its instances render and send their events, and a stroke through the handle lands. */
async function twoInstances(url, name) {
  const page = await browser.newPage({ viewport: { width: 980, height: 420 } });
  const errors = watch(page);
  await recordEvents(page);
  // The first detail of each kind of event per element, to check against strata.d.ts's shapes.
  await page.addInitScript(() => {
    window.strataDetails = {};
    for (const type of ['progress', 'ready', 'stats', 'edit']) {
      document.addEventListener(type, (e) => {
        const key = `${e.target.id} ${type}${e.detail.phase ? `:${e.detail.phase}` : ''}`;
        window.strataDetails[key] ??= e.detail;
      }, true);
    }
  });
  try {
    await page.goto(url);
    await page.waitForFunction((ids) => ids.every((id) => document.getElementById(id)?.dataset.strataReady === 'true'),
      ELEMENTS, { timeout: 240_000, polling: 250 });
    const edits = await page.evaluate(async () => {
      const handle = await window.strataHandle;
      const [x, y, z] = handle.stats().position;
      const edited = new Promise((ok) => document.getElementById('mounted').addEventListener('edit', (e) => ok(e.detail.edits), { once: true }));
      await handle.applyStrokes([{ mode: 'dig', centre: [x, y - 30, z - 30], radius: 10, strength: 4, steps: 4 }]);
      return edited;
    });
    assert.ok(edits >= 1, `the stroke through the handle is an edit (${edits})`);
    await writeFile(join(artifacts, `${name}.png`), await page.screenshot());
    for (const id of ELEMENTS) {
      const shot = await terrainOf(page, id);
      assert.ok(spread(shot) > 10, `${name}: #${id} shows terrain (luminance spread ${spread(shot).toFixed(1)})`);
      const kinds = (await page.evaluate(() => window.strataEvents)).filter(([target]) => target === id).map(([, type, phase]) => type + (phase && `:${phase}`));
      for (const kind of ['progress:download', 'progress:build', 'ready', 'stats']) assert.ok(kinds.includes(kind), `${name}: #${id} sent ${kind}: ${kinds.slice(0, 6)}`);
      assert.ok(!kinds.includes('error'), `${name}: #${id} sent no error`);
    }
    const details = await page.evaluate(async () => ({ ...window.strataDetails, 'mounted handle.stats()': (await window.strataHandle).stats() }));
    for (const [key, detail] of Object.entries(details)) {
      const type = key.split(' ').at(-1);
      assert.deepEqual(shapeOf(detail), SHAPES[type], `${name}: ${key} has the shape strata.d.ts gives it`);
    }
    assert.ok(details['mounted edit'], `${name}: an edit event's detail`);
    assert.deepEqual(errors, [], `${name}: no console errors`);
  } finally {
    await page.close();
  }
}

/** Each field's type, as strata.d.ts declares it (`array` for tuples). */
const shapeOf = (detail) => Object.fromEntries(Object.entries(detail).map(([k, v]) => [k, Array.isArray(v) ? 'array' : typeof v]).sort());
const STATS = { frames: 'number', ready: 'boolean', fps: 'number', frameMs: 'number', renderScale: 'number', chunks: 'number', queued: 'number',
  triangles: 'number', position: 'array', yaw: 'number', pitch: 'number', edits: 'number', undoSteps: 'number', redoSteps: 'number', saved: 'boolean' };
const SHAPES = Object.fromEntries(Object.entries({
  'progress:download': { phase: 'string', loaded: 'number', total: 'number' },
  'progress:build': { phase: 'string', chunks: 'number', queued: 'number', triangles: 'number', covered: 'boolean' },
  ready: { chunks: 'number', triangles: 'number', ms: 'number' },
  edit: { edits: 'number', undoSteps: 'number', redoSteps: 'number' },
  stats: STATS,
  'handle.stats()': STATS,
}).map(([k, v]) => [k, Object.fromEntries(Object.entries(v).sort())]));

test('the typed usage file type-checks against the package, and a copy with a misspelt option does not', async () => {
  const check = (config) => spawnSync(process.execPath, [tsc, '-p', join(app, config)], { encoding: 'utf8' });
  for (const config of ['tsconfig.json', 'tsconfig.node16.json']) {
    const good = check(config);
    assert.equal(good.status, 0, `tsc -p ${config}: ${good.stdout}${good.stderr}`);
  }
  const usage = await readFile(join(app, 'usage.ts'), 'utf8');
  assert.match(usage, /memory: 'small'/);
  await writeFile(join(app, 'misspelt.ts'), usage.replace("memory: 'small'", "memroy: 'small'"));
  await writeFile(join(app, 'tsconfig.misspelt.json'), JSON.stringify({ extends: './tsconfig.json', files: ['misspelt.ts'] }));
  const bad = check('tsconfig.misspelt.json');
  assert.notEqual(bad.status, 0, 'tsc refuses the misspelt option');
  assert.match(bad.stdout, /'memroy' does not exist in type 'StrataOptions'/);
});

test("the package in Vite's dev server: two instances render, send their events, and take a stroke", { timeout: 400_000 }, async () => {
  const server = await createViteServer({ root: app, configFile: false, logLevel: 'warn', server: { host: '127.0.0.1', port: 0 } });
  await onDevServer(server, (url) => twoInstances(url, 'vite-dev'));
});

test('in Vite 7, whose pre-bundling moves the module from its wasm, the one setting it needs is said in one sentence, and with it the package runs', { timeout: 400_000 }, async () => {
  const vite7 = await import('vite7');
  const dev = (optimizeDeps) => vite7.createServer({
    root: app, configFile: false, cacheDir: join(app, 'node_modules', '.vite7'), logLevel: 'warn', optimizeDeps,
    server: { host: '127.0.0.1', port: 0 },
  });
  await onDevServer(await dev({}), async (url) => {
    const page = await browser.newPage({ viewport: { width: 980, height: 420 } });
    await page.goto(url);
    const message = await page.waitForFunction(() => document.getElementById('declared')?.dataset.strataError, null, { timeout: 60_000, polling: 100 })
      .then((h) => h.jsonValue());
    assert.equal(message, "Vite's dependency pre-bundling moved strata.js away from its wasm: add optimizeDeps: { exclude: ['strata-terrain'] } to vite.config.js (Vite 8 and later need nothing).");
    await page.close();
  });
  await onDevServer(await dev({ exclude: ['strata-terrain'] }), (url) => twoInstances(url, 'vite7-dev'));
});

test("the package in Vite's production build: the wasm ships with it, and two instances render and take a stroke", { timeout: 400_000 }, async () => {
  const out = join(app, 'dist');
  const pages = { main: join(app, 'index.html'), element: join(app, 'element.html') };
  await build({ root: app, configFile: false, logLevel: 'warn', build: { outDir: out, emptyOutDir: true, rollupOptions: { input: pages } } });
  const assets = await readdir(join(out, 'assets'));
  const shipped = assets.find((f) => f.endsWith('.wasm'));
  assert.ok(shipped, `the build emitted the wasm: ${assets}`);
  assert.deepEqual(await readFile(join(out, 'assets', shipped)), await readFile(join(installed, 'strata-web_bg.wasm')), 'the wasm as packed');
  const origin = await serveFiles(async (path) => ({ file: join(out, path) }));
  await twoInstances(`${origin}/`, 'vite-build');
  const page = await browser.newPage();
  await page.goto(`${origin}/element.html`);
  await page.waitForFunction(() => customElements.get('strata-terrain'), null, { timeout: 30_000 });
  await page.close();
});

test('a page loads the package from another origin with CORS, pinned by Subresource Integrity; a tampered or closed wasm is refused in one sentence', { timeout: 400_000 }, async () => {
  const integrity = JSON.parse(await readFile(join(installed, 'integrity.json'), 'utf8'));
  const wasm = await readFile(join(installed, 'strata-web_bg.wasm'));
  const tampered = Buffer.from(wasm);
  tampered[tampered.length >> 1] ^= 0x55;
  const cors = { 'access-control-allow-origin': '*' };
  // The CDN: the package as installed (/pkg/), copies whose wasm (/tampered/) or glue (/glue/)
  // was changed, and one served without CORS (/closed/).
  const cdn = await serveFiles(async (path) => {
    const [, folder, file] = path.match(/^\/(pkg|tampered|glue|closed)\/([\w.-]+)$/) ?? [];
    if (!file) return null;
    if (folder === 'tampered' && file === 'strata-web_bg.wasm') return { body: tampered, headers: cors };
    if (folder === 'glue' && file === 'strata-web.js') return { body: `${await readFile(join(installed, file), 'utf8')}\n// changed\n`, headers: cors };
    return { file: join(installed, file), headers: folder === 'closed' ? {} : cors };
  });
  const pageOf = (baseUrl, folder = 'pkg') => `<!doctype html><html lang="en"><head><meta charset="utf-8"><title>Strata from a CDN</title><link rel="icon" href="data:,">
<script type="module" src="${cdn}/${folder}/strata.js" integrity="${integrity['strata.js']}" crossorigin="anonymous"></script>
<link rel="modulepreload" href="${cdn}/${folder}/strata-web.js" integrity="${integrity['strata-web.js']}" crossorigin="anonymous">
</head><body><strata-terrain id="t" seed="7" radius="2" levels="0" memory="small" look="60,-40" ${baseUrl ? `base-url="${baseUrl}"` : ''} style="width: 480px; height: 400px"></strata-terrain></body></html>`;
  const site = await serveFiles(async (path) => ({
    '/pinned.html': { body: pageOf(null) },
    '/tampered.html': { body: pageOf(`${cdn}/tampered/`) },
    '/closed.html': { body: pageOf(`${cdn}/closed`) },
    '/glue.html': { body: pageOf(null, 'glue') },
  })[path] ?? null);
  assert.notEqual(new URL(site).origin, new URL(cdn).origin);

  const page = await browser.newPage({ viewport: { width: 500, height: 420 } });
  const errors = watch(page);
  try {
    await page.goto(`${site}/pinned.html`);
    await page.waitForFunction(() => document.getElementById('t')?.dataset.strataReady === 'true', null, { timeout: 240_000, polling: 250 });
    await writeFile(join(artifacts, 'package-cdn.png'), await page.screenshot());
    const shot = await terrainOf(page, 't');
    assert.ok(spread(shot) > 10, `the pinned page shows terrain (luminance spread ${spread(shot).toFixed(1)})`);
    assert.deepEqual(errors, [], 'no console errors');

    for (const [name, why] of [['tampered', /is not the one this strata\.js was built with \(its SHA-384 differs/], ['closed', /does not allow this page with CORS/]]) {
      await page.goto(`${site}/${name}.html`);
      const message = await page.waitForFunction(() => document.getElementById('t')?.dataset.strataError, null, { timeout: 60_000, polling: 100 })
        .then((h) => h.jsonValue());
      assert.match(message, why, `${name}: ${message}`);
      assert.match(message, /^[^\n]+\.$/, `${name}: one sentence`);
      assert.ok(message.includes(`${cdn}/${name}/strata-web_bg.wasm`), `${name}: names the wasm's URL (baseUrl): ${message}`);
      assert.equal(await page.evaluate(() => document.querySelector('#t canvas')), null, `${name}: no instance started`);
      assert.match(await page.locator('#t .strata-message').innerText(), why, `${name}: the element says it`);
    }

    // A changed glue fails its pin: the browser names the integrity check and runs none of it (its
    // module scripts have settled by the load event), so the element is never defined.
    const refused = page.waitForEvent('console', { predicate: (m) => m.type() === 'error' && /integrity/i.test(m.text()), timeout: 60_000 });
    await page.goto(`${site}/glue.html`);
    await refused;
    assert.equal(await page.evaluate(() => customElements.get('strata-terrain') === undefined), true, 'the changed glue did not run');
  } finally {
    await page.close();
  }
});
