// One import: it defines <strata-terrain> and gives mount().
import { mount } from 'strata-terrain';

const status = (text) => console.log(`app: ${text}`);
document.getElementById('declared').addEventListener('ready', () => status('declared ready'));
const mounted = document.getElementById('mounted');
mounted.addEventListener('ready', () => status('mounted ready'));
window.strataHandle = mount(mounted, { seed: 99, radius: 2, levels: 0, memory: 'small', look: [200, -40] });
window.strataHandle.catch((e) => status(`mount failed: ${e.message}`));
