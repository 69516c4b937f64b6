// Strata's own page: the terrain fills the window, the URL says what to show, "Copy link"
// makes a link to this view, and the help card shows once.

import { mountPage } from './strata.js';

const host = document.getElementById('strata');
const copy = document.getElementById('strata-copy-link');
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
}, { once: true });

help.querySelector('button').addEventListener('click', () => {
  help.hidden = true;
  try {
    localStorage.setItem(HELP_SEEN, 'yes');
  } catch {
    // Storage may be off; the card then shows on each visit.
  }
});

mountPage(host).then((handle) => {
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
