// Open and save: the demonstrations and the skill as the files the tpgmm tool and the Python
// package read (tpgmm.demonstrations, tpgmm.skill), downloaded or opened from this computer, or,
// with `tpgmm studio --dir DIR`, saved to and opened from DIR on the server.
import { api } from './api.js';
import { $, button, td } from './dom.js';
import { requestReproduction } from './live.js';
import { clearMessage, showError, showInfo } from './messages.js';
import { renderAll } from './panel.js';
import { filesToSave, markersFor, markersOfDemo, state, taskOfFile } from './state.js';
import { evaluateAll, setSkill } from './teach.js';
import { closeViewer, forTheViewer, openInViewer, renderViewerPanel } from './viewer.js';

function download(filename, object) {
  const blob = new Blob([JSON.stringify(object, null, 1) + '\n'], { type: 'application/json' });
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url; a.download = filename; a.style.display = 'none';
  document.body.appendChild(a); a.click(); a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}
// Save writes what the page shows: in view mode the viewer's files (state.js, filesToSave).
export function downloadDemos() {
  const f = filesToSave();
  if (!f.demos) { showError(f.viewing ? 'no demonstrations on the viewer to save' : 'no demonstrations to save'); return; }
  download('demonstrations.json', f.demos);
}
export function downloadSkill() {
  const f = filesToSave();
  if (!f.skill) { showError(f.viewing ? 'no skill on the viewer to save' : 'no skill to save: learn one first'); return; }
  download('skill.json', f.skill);
}

// A file's content: demonstrations replace the page's, their task (the file's "task", else the
// sweeping task for 3 frames, else P oriented frames) becomes the page's and the markers go to
// the last one's task parameters; a skill becomes the skill (undo goes back). A file of the plane
// taken closes the viewer (the studio's teaching state waited under it); one refused keeps it.
function leaveTheViewer() { closeViewer(); renderViewerPanel(); }
function openObject(obj, source) {
  if (!obj || typeof obj !== 'object') { showError(`${source}: not a JSON object`); return; }
  // The workspace is the plane: the orientation task's files (3-D positions and quaternions, a
  // riemannian skill) open in the viewer (viewer.js) or are refused there with the reason; a
  // file of the plane closes the viewer and opens in the studio.
  if (forTheViewer(obj)) { openInViewer(obj, source); return; }
  if (obj.format === 'tpgmm.demonstrations') {
    if (!Array.isArray(obj.demos)) { showError(`${source}: no 'demos' list`); return; }
    const task = taskOfFile(obj);
    const skillFrames = state.skill && state.skill.model && Array.isArray(state.skill.model.mu) ? state.skill.model.mu.length : null;
    if (skillFrames !== null && skillFrames !== task.frames.length) {
      showError(`${source}: its task has ${task.frames.length} frames, the skill on the page ${skillFrames}; reload the page to open it`);
      return;
    }
    if (state.demos.length && !confirm(`Replace the ${state.demos.length} demonstrations on the page by the ${obj.demos.length} of ${source}?`)) return;
    leaveTheViewer();
    state.demos = obj.demos.slice();
    state.strokes = [];
    state.compare = null;
    const keep = JSON.stringify(task) === JSON.stringify(state.task) ? state.markers : null;
    state.task = task;
    let markers = keep;
    const last = state.demos[state.demos.length - 1];
    if (last && Array.isArray(last.frames) && last.frames.length === task.frames.length) {
      try { markers = markersOfDemo(last, task); } catch (_) { /* the markers the task had */ }
    }
    state.markers = markersFor(task, markers);
    renderAll(); requestReproduction(); evaluateAll();
    showInfo(`opened ${obj.demos.length} demonstrations from ${source}`);
  } else if (obj.format === 'tpgmm.skill') {
    const P = obj.model && Array.isArray(obj.model.mu) ? obj.model.mu.length : null;
    const D = P && Array.isArray(obj.model.mu[0]) && Array.isArray(obj.model.mu[0][0]) ? obj.model.mu[0][0].length - 1 : null;
    if (D !== null && D !== 2) {
      showError(`${source}: a euclidean skill of dimension ${D}: the studio teaches tasks in the plane (dimension 2) and its viewer draws riemannian skills (tpgmm fit --geometry riemannian); tpgmm reproduce, evaluate, add and the Python package read it`);
      return;
    }
    if (P !== null && P !== state.task.frames.length) {
      showError(`${source}: the skill has ${P} frames, the page's task ${state.task.frames.length}: open its demonstrations first (their file carries the task) or make a task of ${P} frames`);
      return;
    }
    const mem = obj.memory && Array.isArray(obj.memory.demos) ? obj.memory.demos.map((d) => d.name) : [];
    leaveTheViewer();
    setSkill(obj, { op: 'open', method: `open ${source}`, demos: mem, ms: null }, null);
    showInfo(`opened the skill ${source}`);
  } else {
    showError(`${source}: not a tpgmm.demonstrations or tpgmm.skill file (format ${JSON.stringify(obj.format)})`);
  }
}
export async function openLocalFile(file) {
  let obj;
  try { obj = JSON.parse(await file.text()); } catch (e) { showError(`${file.name}: not JSON (${e.message})`); return; }
  try { openObject(obj, file.name); } catch (e) { showError(`${file.name}: ${e.message}`); }
}

export async function refreshServerFiles() {
  if (!(state.info && state.info.dir)) return;
  try {
    const r = await api('GET', '/api/files');
    const body = $('server-list'); body.textContent = '';
    for (const f of r.files || []) {
      const tr = document.createElement('tr');
      tr.dataset.testid = `server-file-${f.name}`;
      tr.appendChild(td(f.name));
      tr.appendChild(td(f.format || '', 'small'));
      tr.appendChild(td(`${f.bytes} B`, 'num'));
      tr.appendChild(td(button('open', { testid: `server-open-${f.name}`, 'aria-label': `open ${f.name}` }, async () => {
        clearMessage();
        try { openObject(await api('GET', `/api/files/${encodeURIComponent(f.name)}`), f.name); } catch (e) { showError(e.message); }
      })));
      body.appendChild(tr);
    }
    if (!(r.files || []).length) { const tr = document.createElement('tr'); tr.appendChild(td('no .json files yet', 'small')); body.appendChild(tr); }
  } catch (e) { showError(e.message); }
}

// kind 'skill' or 'demos', under the name in the field; an existing file is replaced only when
// the person says so.
export async function saveToServer(kind) {
  clearMessage();
  const f = filesToSave();
  const object = kind === 'skill' ? f.skill : f.demos;
  if (!object) { showError(`nothing to save: no ${kind === 'skill' ? 'skill' : 'demonstrations'}${f.viewing ? ' on the viewer' : ''}`); return; }
  const name = $('server-name').value.trim() || (kind === 'skill' ? 'skill.json' : 'demonstrations.json');
  const path = `/api/files/${encodeURIComponent(name)}`;
  try {
    try {
      await api('PUT', path, object);
    } catch (e) {
      if (e.status !== 409) throw e;
      if (!confirm(`${name} exists on the server. Overwrite it?`)) { showInfo(`not saved: ${e.message}`); return; }
      await api('PUT', path + '?overwrite=1', object);
    }
    showInfo(`saved ${name} on the server`);
    refreshServerFiles();
  } catch (e) { showError(e.message); }
}
