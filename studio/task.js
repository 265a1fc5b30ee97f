// The task card: the frames of the task the person teaches, each with a name and a kind (point,
// oriented, stroke start, stroke end, relative to two others), from a preset (sweeping, the
// paper's and the default; reaching; via-point) or built frame by frame: add, remove, rename,
// choose the kind. The task can change until the first demonstration (or stroke, or skill): their
// frames are the task's, so after that it is fixed, and the card says so. Every change keeps the
// markers (keyed by frame name) in step: a renamed frame keeps its marker, a new one gets a free
// spot, a kind gets its marker's shape.
import { $, button } from './dom.js';
import { MARKER_FILLS } from './drawing.js';
import { clearMessage, showError } from './messages.js';
import { clone, freeSpot, hasMarker, KIND_TEXT, KINDS, markerOfKind, markersFor, MAX_FRAMES, MAX_NAME, oriented,
         PRESETS, presetOf, state, taskFixed, taskProblem } from './state.js';

// What redraws the page after the task changed: the panel's renderAll, handed in by the wiring
// (studio.js, listenToTheTaskPanel), so that this card, which the panel draws, does not import
// the panel back.
let renderPage = () => {};

// The task becomes `task` (checked first: a change that would make it invalid is refused with
// the reason) with `markers`.
function setTask(task, markers) {
  const problem = taskProblem(task);
  if (problem || taskFixed()) {
    showError(problem ? `the task cannot change so: ${problem}` : 'the task is fixed once the page holds demonstrations or a skill');
    drawn = ''; renderTask();  // the controls show the task as it is
    return false;
  }
  clearMessage();
  state.task = task;
  state.markers = markersFor(task, markers);
  state.reproduction = null;
  renderPage();
  return true;
}

export function choosePreset(key) {
  const p = PRESETS[key];
  if (!p) return;
  setTask(clone(p.task), clone(p.markers));
}

export function addFrame() {
  const task = clone(state.task);
  if (task.frames.length >= MAX_FRAMES) { showError(`a task has at most ${MAX_FRAMES} frames`); return; }
  const used = new Set(task.frames.map((f) => f.name));
  let n = task.frames.length + 1;
  while (used.has(`frame${n}`)) n++;
  const name = `frame${n}`;
  task.frames.push({ name, kind: 'point' });
  const markers = clone(state.markers);
  markers[name] = markerOfKind('point', freeSpot(markers));
  setTask(task, markers);
}

export function removeFrame(name) {
  const task = clone(state.task);
  if (task.frames.length <= 1) { showError('a task has at least one frame'); return; }
  const user = task.frames.find((f) => f.kind === 'relative' && (f.of === name || f.towards === name));
  if (user) { showError(`"${name}" cannot go: the relative frame "${user.name}" is made from it`); return; }
  task.frames = task.frames.filter((f) => f.name !== name);
  setTask(task, state.markers);
}

export function renameFrame(name, to) {
  const next = to.trim();
  if (next === name) { drawn = ''; renderTask(); return; }
  const task = clone(state.task);
  const f = task.frames.find((x) => x.name === name);
  if (!f) return;
  f.name = next;
  for (const g of task.frames) {
    if (g.of === name) g.of = next;
    if (g.towards === name) g.towards = next;
  }
  const markers = clone(state.markers);
  if (markers[name]) { markers[next] = markers[name]; delete markers[name]; }
  setTask(task, markers);
}

export function setKind(name, kind) {
  const task = clone(state.task);
  const f = task.frames.find((x) => x.name === name);
  if (!f || !KINDS.includes(kind)) return;
  const markers = clone(state.markers);
  const before = markers[name];
  f.kind = kind;
  delete f.of; delete f.towards;
  if (kind === 'relative') {
    // at the first other frame with a marker, towards the second
    const others = task.frames.filter((g) => g !== f && hasMarker(g)).map((g) => g.name);
    if (others.length < 2) { showError('a relative frame needs two other frames with markers: add them first'); drawn = ''; renderTask(); return; }
    f.of = others[0]; f.towards = others[1];
    delete markers[name];
  } else {
    markers[name] = markerOfKind(kind, before ? before.at : freeSpot(markers), before && oriented(kind) && typeof before.angle === 'number' ? before.angle : 0);
  }
  setTask(task, markers);
}

export function setRelative(name, which, to) {
  const task = clone(state.task);
  const f = task.frames.find((x) => x.name === name);
  if (!f || f.kind !== 'relative') return;
  const other = which === 'of' ? 'towards' : 'of';
  if (f[other] === to) f[other] = f[which];  // the two trade places rather than coincide
  f[which] = to;
  setTask(task, state.markers);
}

const option = (value, text, selected) => {
  const o = document.createElement('option');
  o.value = value; o.textContent = text; o.selected = !!selected;
  return o;
};

// The card from the state (its controls built again only when the task or its being fixed
// changed, so a field being typed in stays).
let drawn = '';
export function renderTask() {
  const fixed = taskFixed();
  const task = state.task;
  const signature = JSON.stringify([task, fixed]);
  if (signature === drawn) return;
  drawn = signature;
  const preset = presetOf(task);
  const sel = $('task-preset');
  sel.textContent = '';
  for (const [key, p] of Object.entries(PRESETS)) sel.appendChild(option(key, p.label, key === preset));
  const custom = option('custom', 'your own', !preset);
  custom.disabled = true;
  sel.appendChild(custom);
  sel.disabled = fixed;
  $('task-count').textContent = `${task.frames.length} frame${task.frames.length === 1 ? '' : 's'}`;
  const body = $('task-frames'); body.textContent = '';
  task.frames.forEach((f, i) => {
    const tr = document.createElement('tr');
    tr.dataset.testid = `task-frame-${i + 1}`;
    const sw = document.createElement('td');
    const dot = document.createElement('span'); dot.className = 'task-swatch';
    dot.style.background = f.kind === 'relative' ? '#ffffff' : MARKER_FILLS[i % MARKER_FILLS.length];
    sw.appendChild(dot); tr.appendChild(sw);
    const nameCell = document.createElement('td');
    const input = document.createElement('input');
    input.type = 'text'; input.value = f.name; input.maxLength = MAX_NAME; input.size = 10;
    input.disabled = fixed;
    input.dataset.testid = `task-name-${i + 1}`;
    input.setAttribute('aria-label', `name of frame ${i + 1}`);
    input.addEventListener('change', () => renameFrame(f.name, input.value));
    nameCell.appendChild(input); tr.appendChild(nameCell);
    const kindCell = document.createElement('td');
    const kind = document.createElement('select');
    for (const k of KINDS) kind.appendChild(option(k, KIND_TEXT[k], k === f.kind));
    kind.disabled = fixed;
    kind.dataset.testid = `task-kind-${i + 1}`;
    kind.setAttribute('aria-label', `kind of frame ${f.name}`);
    kind.addEventListener('change', () => setKind(f.name, kind.value));
    kindCell.appendChild(kind);
    if (f.kind === 'relative') {
      // at frame `of`, its v1 towards frame `towards`
      const names = task.frames.filter((g) => g !== f && hasMarker(g)).map((g) => g.name);
      for (const [which, text] of [['of', 'at'], ['towards', 'towards']]) {
        const label = document.createElement('label');
        label.className = 'relative-of';
        label.append(`${text} `);
        const s = document.createElement('select');
        for (const n of names) s.appendChild(option(n, n, n === f[which]));
        s.disabled = fixed;
        s.dataset.testid = `task-${which}-${i + 1}`;
        s.setAttribute('aria-label', `frame ${f.name} ${which === 'of' ? 'is at frame' : 'points towards frame'}`);
        s.addEventListener('change', () => setRelative(f.name, which, s.value));
        label.appendChild(s);
        kindCell.appendChild(label);
      }
    }
    tr.appendChild(kindCell);
    const rm = document.createElement('td');
    rm.appendChild(button('×', { class: 'icon', title: `remove the frame ${f.name}`, 'aria-label': `remove the frame ${f.name}`,
      testid: `task-remove-${i + 1}` }, () => removeFrame(f.name)));
    rm.firstChild.disabled = fixed || task.frames.length <= 1;
    tr.appendChild(rm);
    body.appendChild(tr);
  });
  $('task-add').disabled = fixed || task.frames.length >= MAX_FRAMES;
  $('task-note').textContent = fixed
    ? 'The task is fixed: the demonstrations and the skill on the page have its frames. Reload the page (or open a demonstrations file) for another task.'
    : 'Choose a preset or build the task frame by frame, place the markers on the workspace, then draw the first demonstration (after it the task is fixed).';
  $('task-note').classList.toggle('fixed', fixed);
  $('card-task').classList.toggle('fixed', fixed);
  const what = task.frames.map((f) => `${f.name} (${KIND_TEXT[f.kind]}${f.kind === 'relative' ? ` at ${f.of} towards ${f.towards}` : ''})`).join(', ');
  $('task-summary').textContent = what;
  // fixed, the card shrinks to the task in one line and the note
  $('task-summary').classList.toggle('hidden', !fixed);
  $('task-table').classList.toggle('hidden', fixed);
  $('task-controls').classList.toggle('hidden', fixed);
  $('subtitle').textContent = `teaching ${preset ? `the ${preset} task` : 'your task'} (${task.frames.map((f) => f.name).join(', ')}): draw demonstrations, learn, move the task parameters, add demonstrations`;
}

export function listenToTheTaskPanel(rerender) {
  renderPage = rerender;
  $('task-preset').addEventListener('change', (e) => choosePreset(e.target.value));
  $('task-add').addEventListener('click', addFrame);
}
