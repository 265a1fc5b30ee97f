// The page's state. The server keeps none: this module holds the demonstrations, the skill (and a
// stack of earlier skills for undo) and what has been computed for them, and answers the
// questions every other module asks of it (which demonstrations are new, the defaults the server
// gave). Nothing here draws or asks the server.
import { $ } from './dom.js';

export const DEFAULT_MARKERS = { start: { at: [-0.8, -0.2], angle: 0.4 }, object: { at: [0.0, 0.25] },
                                 dustpan: { at: [0.85, -0.25], angle: 3.0 } };

export const clone = (v) => (v === undefined ? undefined : JSON.parse(JSON.stringify(v)));

export const state = {
  info: null,
  markers: clone(DEFAULT_MARKERS),
  demos: [],            // demonstrations as the server made them: {name, t, y, frames}
  strokes: [],          // strokes not (yet) demonstrations: {name, stroke, object, status, message}
  skill: null,
  fitReport: null,
  history: [],          // [{op, method, demos, ms}] of the current skill
  stack: [],            // [{skill, fitReport, history}] before each change, for undo
  reproduction: null,   // answer of /api/reproduce for `markers`, plus {markers}
  errors: null,         // {skillId, byName: {name: error}, mean}
  compare: null,        // {baseId, newNames, entries: [{key, label, colour, skill, report, ms, error, errors, repro}]}
  play: null,           // the skill executing under the controller (play.js)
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

// The moving-average window of the toolbar's field (the server's default when it holds no window).
export function smoothValue() {
  const v = Number($('smooth').value);
  return Number.isInteger(v) && v >= 1 ? v : defaults().smooth;
}

export function demonstrationsFile(list) {
  const first = list[0];
  return {
    format: 'tpgmm.demonstrations', version: 1,
    dim: first && first.y && first.y[0] ? first.y[0].length : 2,
    frames: first && first.frames ? first.frames.length : 3,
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
export function markersOfDemo(d) {
  return { start: markerFromFrame(d.frames[0], true), object: markerFromFrame(d.frames[1], false),
           dustpan: markerFromFrame(d.frames[2], true) };
}
