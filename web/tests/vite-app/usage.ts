// What an editor checks for an embedder who writes TypeScript: the package's types guide each
// call, option, property and event below, and the lines marked @ts-expect-error must be errors.
import { mount, type StrataHandle, type StrataOptions, type Stroke } from 'strata-terrain';

const options: StrataOptions = { seed: 99, radius: 1, levels: 0, memory: 'small', look: [200, -30], panel: false, baseUrl: '/strata/' };

export async function start(div: HTMLElement): Promise<StrataHandle> {
  const handle = await mount(div, options);
  const dig: Stroke = { mode: 'dig', centre: [0, 10, -40], radius: 12, strength: 4, steps: 4 };
  await handle.applyStrokes([dig]);
  handle.setBrush({ mode: 'paint', material: 'snow', radius: 6 });
  handle.setCamera({ position: [0, 80, 0], look: '90,-30' });
  const png: Blob = await handle.screenshot();
  const world: Blob = await handle.save();
  await handle.load(world, { discard: true });
  const fps: number = handle.stats().fps;
  console.log(png.size, fps, handle.viewQuery());
  return handle;
}

// The element is known by its tag: querySelector gives a StrataTerrain, with typed events.
const terrain = document.querySelector('strata-terrain');
if (terrain) {
  terrain.seed = 9;
  terrain.position = [120, 64, -300];
  terrain.memory = 'normal';
  terrain.baseUrl = 'https://cdn.example/strata-terrain@0.1.0/';
  terrain.addEventListener('progress', (e) => {
    if (e.detail.phase === 'download') console.log(e.detail.loaded, e.detail.total);
    else console.log(e.detail.chunks, e.detail.queued);
  });
  terrain.addEventListener('ready', (e) => console.log(e.detail.ms));
  terrain.addEventListener('stats', (e) => console.log(e.detail.triangles, e.detail.position[1]));
  terrain.addEventListener('edit', (e) => console.log(e.detail.undoSteps));
  terrain.addEventListener('error', (e) => console.log(e.detail.message.length));
  terrain.addEventListener('remote-edit', (e) => console.log(e.detail.by.join(', ')));
  terrain.addEventListener('click', (e) => console.log(e.clientX));
  terrain.started.then((h) => h?.destroy());
  const created: HTMLElementTagNameMap['strata-terrain'] = document.createElement('strata-terrain');
  console.log(created.handle?.stats().edits);
}

// @ts-expect-error: memory is "normal" or "small".
export const tooBig: StrataOptions = { memory: 'huge' };
// @ts-expect-error: a stroke needs its centre.
export const nowhere: Stroke = { mode: 'raise', radius: 4 };
// @ts-expect-error: a ready event carries no message.
terrain?.addEventListener('ready', (e) => console.log(e.detail.message));
