// The page's state. The server keeps none: this module holds the task (its frames, each of a
// kind), the markers of its frames, the demonstrations, the skill (and a stack of earlier skills
// for undo) and what has been computed for them, and answers the questions every other module
// asks of it (which demonstrations are new, the defaults the server gave, what a task's frames
// and markers are). Nothing here draws or asks the server.
import { $ } from './dom.js';

export const clone = (v) => (v === undefined ? undefined : JSON.parse(JSON.stringify(v)));

// ------------------------------------------------------------------ tasks
// A task is {frames: [{name, kind, of?, towards?}]}, 1 to 8 frames (the server's contract,
// docs/STUDIO.md): point (a marker {at}: the identity at it), oriented ({at, angle}), stroke-start
// / stroke-end (Appendix A.1 from the stroke's first / last samples in a demonstration, the
// marker {at, angle} in a reproduction), relative (no marker: at frame `of`'s origin, its x axis
// towards frame `towards`'s origin).
export const KINDS = ['point', 'oriented', 'stroke-start', 'stroke-end', 'relative'];
export const KIND_TEXT = { point: 'point', oriented: 'oriented', 'stroke-start': 'stroke start',
                           'stroke-end': 'stroke end', relative: 'relative' };
export const MAX_FRAMES = 8, MAX_NAME = 32;
// The presets and their markers. Via-point: the goal is a stroke end (where the stroke ends,
// oriented along its last samples, as the paper's dustpan), so the person's own end is the goal.
export const PRESETS = {
  sweeping: {
    label: 'sweeping (the paper\'s)',
    task: { frames: [{ name: 'start', kind: 'stroke-start' }, { name: 'object', kind: 'point' }, { name: 'dustpan', kind: 'stroke-end' }] },
    markers: { start: { at: [-0.8, -0.2], angle: 0.4 }, object: { at: [0.0, 0.25] }, dustpan: { at: [0.85, -0.25], angle: 3.0 } },
  },
  reaching: {
    label: 'reaching (start, target)',
    task: { frames: [{ name: 'start', kind: 'stroke-start' }, { name: 'target', kind: 'point' }] },
    markers: { start: { at: [-0.8, -0.3], angle: 0.4 }, target: { at: [0.7, 0.3] } },
  },
  'via-point': {
    label: 'via-point (start, via, goal)',
    task: { frames: [{ name: 'start', kind: 'stroke-start' }, { name: 'via', kind: 'point' }, { name: 'goal', kind: 'stroke-end' }] },
    markers: { start: { at: [-0.9, -0.3], angle: 0.6 }, via: { at: [0.0, 0.4] }, goal: { at: [0.9, -0.3], angle: 2.6 } },
  },
};
export const DEFAULT_MARKERS = PRESETS.sweeping.markers;
export const SWEEPING = PRESETS.sweeping.task;
export const isSweeping = (task) => JSON.stringify(task) === JSON.stringify(SWEEPING);
export const hasMarker = (f) => f.kind !== 'relative';
export const oriented = (kind) => kind === 'oriented' || kind === 'stroke-start' || kind === 'stroke-end';
// The preset a task is, or null.
export function presetOf(task) {
  for (const [key, p] of Object.entries(PRESETS)) if (JSON.stringify(p.task) === JSON.stringify(task)) return key;
  return null;
}

// What is wrong with a task, in one line, or null.
export function taskProblem(task) {
  const fs = task && Array.isArray(task.frames) ? task.frames : null;
  if (!fs || fs.length < 1 || fs.length > MAX_FRAMES) return `a task has 1 to ${MAX_FRAMES} frames`;
  const names = new Set();
  for (const f of fs) {
    if (typeof f.name !== 'string' || f.name.trim() === '') return 'every frame needs a name';
    if (f.name.length > MAX_NAME) return `the frame name "${f.name.slice(0, 12)}…" is longer than ${MAX_NAME} characters`;
    if (names.has(f.name)) return `two frames are named "${f.name}"`;
    names.add(f.name);
    if (!KINDS.includes(f.kind)) return `frame "${f.name}": unknown kind ${JSON.stringify(f.kind)}`;
  }
  for (const f of fs) {
    if (f.kind !== 'relative') continue;
    for (const k of ['of', 'towards']) {
      const g = fs.find((x) => x.name === f[k]);
      if (!g) return `frame "${f.name}": "${k}" must name another frame of the task`;
      if (g.kind === 'relative') return `frame "${f.name}": "${k}" names the relative frame "${g.name}"; it must name a frame with a marker`;
    }
    if (f.of === f.towards) return `frame "${f.name}": "of" and "towards" must be two different frames`;
  }
  if (!fs.some(hasMarker)) return 'a task needs a frame with a marker';
  return null;
}

// A marker for a frame of `kind` at `at` (an angle where the kind has one).
export function markerOfKind(kind, at, angle = 0) {
  if (kind === 'relative') return undefined;
  return oriented(kind) ? { at: at.slice(), angle } : { at: at.slice() };
}
// A free place for a new frame's marker: the first of a few spots no marker is near.
export function freeSpot(markers) {
  const spots = [[0, 0], [-0.4, 0.5], [0.4, 0.5], [-0.4, -0.55], [0.4, -0.55], [0, 0.65], [0, -0.65], [-1, 0.55], [1, 0.55]];
  const taken = Object.values(markers || {}).map((m) => m.at);
  for (const s of spots) if (taken.every((a) => Math.hypot(a[0] - s[0], a[1] - s[1]) > 0.25)) return s.slice();
  return [0, 0];
}
// The frame {A, b} of a relative frame f from the markers (or null when one is missing).
export function relativeFrame(f, markers) {
  const o = markers[f.of], t = markers[f.towards];
  if (!o || !t) return null;
  const angle = Math.atan2(t.at[1] - o.at[1], t.at[0] - o.at[0]);
  return { at: o.at.slice(), angle };
}

export const state = {
  info: null,
  task: clone(SWEEPING),       // the task: {frames: [{name, kind, of?, towards?}]}
  markers: clone(DEFAULT_MARKERS),  // keyed by frame name: {at: [x, y], angle?} of every non-relative frame
  demos: [],            // demonstrations as the server made them: {name, t, y, frames}
  strokes: [],          // strokes not (yet) demonstrations: {name, stroke, task, markers, status, message}
  skill: null,
  fitReport: null,
  history: [],          // [{op, method, demos, ms}] of the current skill
  stack: [],            // [{skill, fitReport, history}] before each change, for undo
  reproduction: null,   // answer of /api/reproduce for `markers`, plus {markers}
  errors: null,         // {skillId, byName: {name: error}, mean}
  compare: null,        // {baseId, newNames, entries: [{key, label, colour, skill, report, ms, error, errors, repro}]}
  play: null,           // the skill executing under the controller (play.js)
  viewer: null,         // the viewer of poses in 3-D (viewer.js) while the page shows one
  jobs: [],             // running addition job ids (cancel)
  busy: '',
  message: null,        // {kind: 'error'|'info', text}
  options: {},          // per technique: {option: value}
  inflight: 0,
  highlight: null,
  nameCounter: 0,
};

// Identifies skill objects (errors, reproductions belong to one).
let skillSerial = 0;
const skillIds = new WeakMap();
export const skillId = (s) => { if (!s) return 0; if (!skillIds.has(s)) skillIds.set(s, ++skillSerial); return skillIds.get(s); };

export const defaults = () => (state.info && state.info.defaults) || { k: 4, reg: 1e-4, samples: 200, smooth: 1 };
export const techniques = () => (state.info && state.info.techniques) || [];
export const playing = () => !!(state.play && state.play.status === 'playing');
// The task is fixed once the page holds a demonstration, a stroke or a skill (their frames are the
// task's).
export const taskFixed = () => state.demos.length > 0 || state.strokes.length > 0 || !!state.skill;
export const frameOf = (name) => state.task.frames.find((f) => f.name === name);

// The moving-average window of the toolbar's field (the server's default when it holds no window).
export function smoothValue() {
  const v = Number($('smooth').value);
  return Number.isInteger(v) && v >= 1 ? v : defaults().smooth;
}

// What the Files card's Save buttons write: in view mode the viewed files as they were opened (the
// teaching state waits hidden under the viewer and is not what the person sees), else the
// studio's skill and demonstrations. Either may be null: nothing of that kind to save.
export function filesToSave() {
  const v = state.viewer;
  if (v) return { skill: v.skill, demos: v.demosFile, viewing: true };
  return { skill: state.skill, demos: state.demos.length ? demonstrationsFile(state.demos) : null, viewing: false };
}

export function demonstrationsFile(list) {
  const first = list[0];
  return {
    format: 'tpgmm.demonstrations', version: 1,
    dim: first && first.y && first.y[0] ? first.y[0].length : 2,
    frames: first && first.frames ? first.frames.length : state.task.frames.length,
    task: clone(state.task),
    demos: list.map((d) => d),
  };
}

// learned (in the skill's fit), added (by a later operation), new (not in the skill)
export function demoStatus(name, skill = state.skill) {
  if (!skill) return 'new';
  const history = Array.isArray(skill.history) ? skill.history : [];
  for (const op of history) {
    if (Array.isArray(op.demos) && op.demos.includes(name)) return op.op === 'fit' ? 'learned' : 'added';
  }
  const mem = skill.memory && Array.isArray(skill.memory.demos) ? skill.memory.demos : [];
  return mem.some((d) => d.name === name) ? 'learned' : 'new';
}
export const newDemos = () => state.demos.filter((d) => demoStatus(d.name) === 'new');

function usedNames() {
  const names = new Set(state.demos.map((d) => d.name));
  for (const s of state.strokes) names.add(s.name);
  const mem = state.skill && state.skill.memory && state.skill.memory.demos;
  if (Array.isArray(mem)) for (const d of mem) names.add(d.name);
  return names;
}
export function nextName() {
  const used = usedNames();
  let name;
  do { state.nameCounter++; name = 'demo' + String(state.nameCounter).padStart(2, '0'); } while (used.has(name));
  return name;
}

// A frame {A, b} (constant, or per sample: the first) as a marker.
export function markerFromFrame(f, oriented) {
  let A = f.A, b = f.b;
  if (Array.isArray(A[0][0])) { A = A[0]; b = b[0]; }
  const m = { at: [b[0], b[1]] };
  if (oriented) m.angle = Math.atan2(A[1][0], A[0][0]);
  return m;
}
// The markers of demonstration d's frames by the task's kinds (point: b; oriented and stroke-*:
// b and the angle of A's first column; relative: none).
export function markersOfDemo(d, task = state.task) {
  const out = {};
  task.frames.forEach((f, i) => {
    if (hasMarker(f) && d.frames[i]) out[f.name] = markerFromFrame(d.frames[i], oriented(f.kind));
  });
  return out;
}
// A demonstrations file's task: its own when it carries a valid one with as many frames as its
// demonstrations, else the sweeping task for 3 frames, else P oriented frames frame1 … frameP.
export function taskOfFile(obj) {
  const P = obj.demos && obj.demos[0] && Array.isArray(obj.demos[0].frames) ? obj.demos[0].frames.length : obj.frames;
  if (obj.task && !taskProblem(obj.task) && obj.task.frames.length === P) {
    return { frames: obj.task.frames.map((f) => (f.kind === 'relative' ? { name: f.name, kind: f.kind, of: f.of, towards: f.towards }
      : { name: f.name, kind: f.kind })) };
  }
  if (P === 3) return clone(SWEEPING);
  return { frames: Array.from({ length: Math.max(1, Math.min(MAX_FRAMES, P || 1)) }, (_, i) => ({ name: `frame${i + 1}`, kind: 'oriented' })) };
}

// The markers of `task` from `markers`: each non-relative frame's own where it has one of its
// kind's shape (an angle added or dropped to fit the kind), else its preset's, else a free spot.
export function markersFor(task, markers, preset = null) {
  const out = {};
  const fallback = preset && PRESETS[preset] ? PRESETS[preset].markers : {};
  for (const f of task.frames) {
    if (!hasMarker(f)) continue;
    const m = (markers && markers[f.name]) || fallback[f.name];
    const at = m && Array.isArray(m.at) ? m.at : freeSpot(out);
    out[f.name] = markerOfKind(f.kind, at, m && typeof m.angle === 'number' ? m.angle : 0);
  }
  return out;
}
