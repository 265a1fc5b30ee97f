// What the page tells the person: the message box under the header (an error stays until
// dismissed or replaced, a note goes after 8 s) and the toolbar's status (what is running, how
// long the last reproduction took).
import { $ } from './dom.js';
import { state } from './state.js';

let infoTimer = null;
function showMessage(kind, text) {
  state.message = { kind, text };
  clearTimeout(infoTimer);
  if (kind === 'info') infoTimer = setTimeout(() => { if (state.message && state.message.text === text) clearMessage(); }, 8000);
  renderMessage();
}
export const showError = (text) => showMessage('error', text);
export const showInfo = (text) => showMessage('info', text);
export function clearMessage() { state.message = null; renderMessage(); }
function renderMessage() {
  const box = $('message');
  if (!state.message) { box.classList.add('hidden'); return; }
  box.classList.remove('hidden');
  box.classList.toggle('info', state.message.kind === 'info');
  box.dataset.kind = state.message.kind;
  $('message-text').textContent = state.message.text;
}

export function renderStatus() {
  const parts = [];
  if (state.busy) parts.push(state.busy);
  $('busy').textContent = parts.join(' ');
  const r = state.reproduction;
  $('repro-ms').textContent = r && typeof r.ms === 'number'
    ? `${r.lqt ? 'control' : 'reproduce'}: ${r.ms.toFixed(2)} ms server, ${r.roundTrip.toFixed(1)} ms round trip` : '';
}
