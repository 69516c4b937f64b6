// Strata's own page: the terrain fills the window, the URL says what to show, "Copy link"
// makes a link to this view, and the help card shows once.

import { mountPage } from './strata.js';

const host = document.getElementById('strata');
const copy = document.getElementById('strata-copy-link');
const share = document.getElementById('strata-share');
const shared = document.getElementById('strata-shared');
const help = document.getElementById('strata-help');
const HELP_SEEN = 'strata.help-seen';

function seen() {
  try {
    return localStorage.getItem(HELP_SEEN) === 'yes';
  } catch {
    return true;
  }
}

host.addEventListener('ready', () => {
  copy.hidden = false;
  if (!seen()) help.hidden = false;
  // Share needs a Strata server behind the page (`strata serve --web`); elsewhere it says so.
  if (!location.hash.includes('world=')) share.hidden = false;
}, { once: true });

// Leaving with edits that are not kept yet (by this browser's storage, or by the shared
// world's server) asks first. Browsers show their own words; the page's line says what is at risk.
addEventListener('beforeunload', (e) => {
  const { strataSaved, strataShare } = host.dataset;
  const waiting = strataShare ? JSON.parse(strataShare).waiting : 0;
  if (strataSaved === 'false' || waiting > 0) e.preventDefault();
});

// The shared world's state in words, and who is here.
host.addEventListener('share', (e) => {
  const { state, peers, message } = e.detail;
  shared.hidden = false;
  share.hidden = true;
  shared.querySelector('.state').textContent = message && !e.detail.live ? `${state}: ${message}` : state;
  const list = shared.querySelector('.peers');
  list.replaceChildren(...peers.map((p) => Object.assign(document.createElement('li'), { textContent: p.name })));
});

function showLink(kind, link) {
  const input = shared.querySelector(`input.${kind}`);
  input.value = link;
  input.closest('label').hidden = false;
}

shared.addEventListener('click', async (e) => {
  const kind = e.target.dataset?.copy;
  if (!kind) return;
  const input = shared.querySelector(`input.${kind}`);
  try {
    await navigator.clipboard.writeText(input.value);
    e.target.textContent = 'Copied';
  } catch {
    input.select();
    e.target.textContent = 'Selected';
  }
  setTimeout(() => { e.target.textContent = 'Copy'; }, 2000);
});

help.querySelector('button').addEventListener('click', () => {
  help.hidden = true;
  try {
    localStorage.setItem(HELP_SEEN, 'yes');
  } catch {
    // Storage may be off; the card then shows on each visit.
  }
});

mountPage(host).then((handle) => {
  if (location.hash.includes('world=')) showLink('edit', location.href);
  share.addEventListener('click', async () => {
    share.disabled = true;
    try {
      const links = await handle.share();
      showLink('edit', links.edit);
      showLink('view', links.view);
      share.dataset.strataEdit = links.edit;
      share.dataset.strataView = links.view;
      // A reload comes back to the shared world.
      history.replaceState(null, '', links.edit);
    } catch (e) {
      shared.hidden = false;
      shared.querySelector('.state').textContent = e.message;
    } finally {
      share.disabled = false;
    }
  });
  copy.addEventListener('click', async () => {
    const link = `${location.origin}${location.pathname}?${handle.viewQuery()}`;
    copy.dataset.strataLink = link;
    try {
      await navigator.clipboard.writeText(link);
      copy.textContent = 'Link copied';
    } catch {
      copy.textContent = 'Link in the address bar';
    }
    history.replaceState(null, '', link);
    setTimeout(() => { copy.textContent = 'Copy link'; }, 2000);
  });
}, () => {
  // The reason is already on the page (the overlay) and in the console, once.
});
