// What follows the markers as they move: the current skill's reproduction for them (and the
// comparison's skills' reproductions), or, while the skill plays, the controller's plan from the
// sample reached (its answer carries the reproduction too). At most one request of each in
// flight; the latest state wins: a change while one is in flight only marks the state wanted,
// and the answer's arrival sends the newest state.
import { api } from './api.js';
import { renderWorkspace } from './drawing.js';
import { clearMessage, renderStatus, showError } from './messages.js';
import { clone, defaults, playing, skillId, smoothValue, state } from './state.js';

// Play: the linear quadratic tracking controller's order (2: acceleration control) and control
// cost r, the defaults of `tpgmm reproduce --controller lqt`.
const PLAY_ORDER = 2, PLAY_R = 1e-3;

let reproWanted = false, reproInFlight = false, frameRequested = false;
let controlWanted = false, controlInFlight = false;
// No request of this module wanted, waiting for a frame or under way (studioState.idle).
export const liveIdle = () => !reproWanted && !reproInFlight && !frameRequested && !controlWanted && !controlInFlight;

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
  const body = (s) => ({ skill: s, markers, samples: defaults().samples, smooth: smoothValue() });
  const t0 = performance.now();
  try {
    const jobs = [api('POST', '/api/reproduce', body(skill))];
    const entries = cmp ? cmp.entries.filter((e) => e.key !== 'existing' && e.skill) : [];
    for (const e of entries) jobs.push(api('POST', '/api/reproduce', body(e.skill)));
    const answers = await Promise.all(jobs);
    const roundTrip = performance.now() - t0;
    if (skill === state.skill) {
      state.reproduction = Object.assign(answers[0], { markers, skillId: skillId(skill), roundTrip });
    }
    if (cmp && cmp === state.compare) entries.forEach((e, i) => { e.repro = Object.assign(answers[i + 1], { markers }); });
    if (state.message && state.message.source === 'reproduce') clearMessage();
  } catch (e) {
    if (skill === state.skill) { showError(e.message); state.message.source = 'reproduce'; }
  } finally {
    reproInFlight = false;
    renderWorkspace();
    renderStatus();
    if (reproWanted) requestReproduction();
  }
}

// The body of POST /api/control; `from` ({k0, x0}) asks for the plan from sample k0 in state x0.
export function controlBody(skill, markers, from) {
  const b = { skill, markers, samples: defaults().samples, smooth: smoothValue(), order: PLAY_ORDER, r: PLAY_R };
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
    const a = await api('POST', '/api/control', controlBody(skill, markers, from));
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
