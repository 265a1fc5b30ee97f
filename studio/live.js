// What follows the markers as they move: the current skill's reproduction for them (and the
// comparison's skills' reproductions), or, while the skill plays, the controller's plan from the
// sample reached (its answer carries the reproduction too). At most one request of each in
// flight; the latest state wins: a change while one is in flight only marks the state wanted,
// and the answer's arrival sends the newest state.
//
// The skill travels once: an answer carries its "skill_key" and later bodies send that key
// instead of the skill (about 140 kB with its memory, which the server parsed and checked on every
// move before). A server that does not hold the key (it restarted) answers 410 and the request is
// sent again with the skill. Skill objects are never changed in place (state.js skillId relies on
// that too), so a key is kept per object.
import { api, ApiError } from './api.js';
import { renderReproduction, renderWorkspace } from './drawing.js';
import { clearMessage, renderStatus, showError } from './messages.js';
import { clone, defaults, playing, skillId, smoothValue, state } from './state.js';

// Play: the linear quadratic tracking controller's order (2: acceleration control) and control
// cost r, the defaults of `tpgmm reproduce --controller lqt`.
const PLAY_ORDER = 2, PLAY_R = 1e-3;

let reproWanted = false, reproInFlight = false, frameRequested = false;
let controlWanted = false, controlInFlight = false;
// Where the time of the last answers to the markers went (window.studioLatency, for the latency
// test and the console), in ms from the page's request: stringify, fetch, parse (api's timing),
// roundTrip (the answer parsed), render (drawing it), drawn (request to drawn answer), ms (the
// server's own time), sent/received (characters), byKey (the skill went by its key).
const latency = [];
const LATENCY_KEPT = 2000;
Object.defineProperty(window, 'studioLatency', { get: () => latency.slice(), configurable: false, enumerable: true });
// No request of this module wanted, waiting for a frame or under way (studioState.idle).
export const liveIdle = () => !reproWanted && !reproInFlight && !frameRequested && !controlWanted && !controlInFlight;

const skillKeys = new WeakMap();  // skill object -> the server's "skill_key" for it
// POST `body` (which has the skill in `skill`) to /api/reproduce or /api/control, by the skill's
// key when the server gave one; `timing` as api's.
export async function skillPost(path, body, timing) {
  const skill = body.skill, key = skillKeys.get(skill);
  if (key) {
    const byKey = Object.assign({}, body, { skill: undefined, skill_key: key });
    try {
      const answer = await api('POST', path, byKey, timing);
      if (timing) timing.byKey = true;
      return answer;
    } catch (e) {
      if (!(e instanceof ApiError) || e.status !== 410) throw e;
      skillKeys.delete(skill);  // not held any more: send the skill itself
    }
  }
  const answer = await api('POST', path, body, timing);
  if (timing) timing.byKey = false;
  if (typeof answer.skill_key === 'string') skillKeys.set(skill, answer.skill_key);
  return answer;
}

export function requestReproduction() {
  if (playing()) { requestControl(); return; }  // the control answer carries the reproduction
  reproWanted = true;
  if (!frameRequested) { frameRequested = true; requestAnimationFrame(runReproduction); }
}
async function runReproduction() {
  frameRequested = false;
  if (reproInFlight || !reproWanted) return;
  reproWanted = false;
  const skill = state.skill;
  if (!skill) { state.reproduction = null; renderWorkspace(); return; }
  reproInFlight = true;
  const markers = clone(state.markers);
  const cmp = state.compare;
  const body = (s) => ({ skill: s, markers, task: state.task, samples: defaults().samples, smooth: smoothValue() });
  const t0 = performance.now();
  const timing = {};
  let drawnAnswer = null;
  // an answer for the skill already drawn changes only the reproduction's layers (the markers were
  // drawn as they moved, the demonstrations did not change): only those are redrawn
  const sameSkill = !!state.reproduction && state.reproduction.skillId === skillId(skill);
  try {
    const jobs = [skillPost('/api/reproduce', body(skill), timing)];
    const entries = cmp ? cmp.entries.filter((e) => e.key !== 'existing' && e.skill) : [];
    for (const e of entries) jobs.push(skillPost('/api/reproduce', body(e.skill)));
    const answers = await Promise.all(jobs);
    const roundTrip = performance.now() - t0;
    if (skill === state.skill) {
      state.reproduction = Object.assign(answers[0], { markers, skillId: skillId(skill), roundTrip });
      drawnAnswer = state.reproduction;
      Object.assign(timing, { roundTrip, ms: answers[0].ms });
    }
    if (cmp && cmp === state.compare) entries.forEach((e, i) => { e.repro = Object.assign(answers[i + 1], { markers }); });
    if (state.message && state.message.source === 'reproduce') clearMessage();
  } catch (e) {
    if (skill === state.skill) { showError(e.message); state.message.source = 'reproduce'; }
  } finally {
    reproInFlight = false;
    const t1 = performance.now();
    if (drawnAnswer && sameSkill) renderReproduction(); else renderWorkspace();
    renderStatus();
    if (drawnAnswer && drawnAnswer === state.reproduction) {
      const t2 = performance.now();
      latency.push(Object.assign(timing, { render: t2 - t1, drawn: t2 - t0 }));
      if (latency.length > LATENCY_KEPT) latency.shift();
    }
    if (reproWanted) requestReproduction();
  }
}

// The body of POST /api/control; `from` ({k0, x0}) asks for the plan from sample k0 in state x0.
export function controlBody(skill, markers, from) {
  const b = { skill, markers, task: state.task, samples: defaults().samples, smooth: smoothValue(), order: PLAY_ORDER, r: PLAY_R };
  if (from) { b.k0 = from.k0; b.x0 = from.x0; }
  return b;
}
// The answer's controller becomes the play's (gains from its k0 on) and its reproduction the
// drawn one.
export function adoptPlan(answer, markers, skill, roundTrip) {
  const p = state.play;
  const l = answer.lqt;
  p.plan = { k0: answer.k0, K: l.K, f: l.f, A: answer.A, B: answer.B, x: l.x, mean: answer.mean,
             order: l.order, r: l.r, markers, ms: answer.ms };
  p.T = answer.t.length;
  p.plans++;
  state.reproduction = Object.assign({}, answer, { markers, skillId: skillId(skill), roundTrip });
}

function requestControl() {
  controlWanted = true;
  if (!controlInFlight) sendControl();
}
async function sendControl() {
  const p = state.play;
  if (!controlWanted || !playing()) { controlWanted = false; return; }
  controlWanted = false;
  controlInFlight = true;
  const skill = state.skill, markers = clone(state.markers);
  const from = { k0: Math.min(p.k, p.T - 2), x0: p.x.slice() };
  p.requests++;
  const t0 = performance.now();
  try {
    const a = await skillPost('/api/control', controlBody(skill, markers, from));
    if (state.play === p && p.status === 'playing' && skill === state.skill) adoptPlan(a, markers, skill, performance.now() - t0);
    if (state.message && state.message.source === 'control') clearMessage();
  } catch (e) {
    if (state.play === p) { showError(e.message); state.message.source = 'control'; }
  } finally {
    controlInFlight = false;
    renderWorkspace(); renderStatus();
    if (controlWanted) sendControl();
    else if (!playing()) requestReproduction();  // play ended meanwhile: the markers' own reproduction
  }
}
