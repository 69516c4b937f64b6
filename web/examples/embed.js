// The embed example: one instance from the <strata-terrain> element, one from mount().
import { mount } from '../strata.js';

const left = document.getElementById('left');
const log = document.getElementById('log');
const say = (text) => { log.textContent = text; };

function status(element, output) {
  element.addEventListener('stats', ({ detail }) => {
    output.textContent = `${detail.fps.toFixed(0)} fps · ${detail.chunks} chunks · ${(detail.triangles / 1000).toFixed(0)} k triangles`;
  });
  element.addEventListener('error', ({ detail }) => say(detail.message));
}
status(left, document.getElementById('left-status'));

const right = document.getElementById('right');
status(right, document.getElementById('right-status'));
export const rightHandle = mount(right, { seed: 99, radius: 3, levels: 0, panel: false, look: [200, -30] });
rightHandle.catch((e) => say(e.message));

document.getElementById('dig').addEventListener('click', async () => {
  const handle = await left.started;
  const [x, y, z] = handle.stats().position;
  await handle.applyStrokes([{ mode: 'dig', centre: [x, y - 40, z - 40], radius: 14, strength: 4, steps: 6 }]);
  say('Dug a crater in the left terrain.');
});

document.getElementById('shot').addEventListener('click', async () => {
  const blob = await (await left.started).screenshot();
  const a = document.createElement('a');
  a.href = URL.createObjectURL(blob);
  a.download = 'strata.png';
  a.click();
});

document.getElementById('remove').addEventListener('click', () => {
  left.remove();
  say('The left terrain was removed; the right one goes on.');
});

document.getElementById('reseed').addEventListener('click', async () => {
  const handle = await rightHandle;
  const seed = Math.floor(Math.random() * 1e6);
  await handle.setParams({ seed });
  say(`The right terrain now has seed ${seed}.`);
});
