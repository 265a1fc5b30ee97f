// Play: the skill under the controller. The server plans (POST /api/control: the GMR and the
// linear quadratic tracking controller over it, u_k = -K_k x_k + f_k with x_{k+1} = A x_k + B u_k);
// the page runs that feedback law in closed loop, one control sample per animation frame. A push
// moves the state; it needs no new plan (the law is optimal from any state). Moved markers change
// the frames: live.js asks for the new plan and the loop switches to its gains at the sample it
// has reached.
import { clampToWorld, renderPlayLayer, renderWorkspace } from './drawing.js';
import { adoptPlan, controlBody, skillPost } from './live.js';
import { clearMessage, renderStatus, showError } from './messages.js';
import { renderPlayControls } from './panel.js';
import { clone, defaults, playing, state } from './state.js';

let playSerial = 0, playClockMode = 'frames', playFrame = false;

export async function startPlay() {
  clearMessage();
  if (!state.skill) { showError('learn a skill before playing it'); return; }
  const skill = state.skill, markers = clone(state.markers);
  const id = ++playSerial;
  state.play = { id, status: 'planning', k: 0, T: defaults().samples, x: null, executed: [], held: false,
                 pushed: [], markers, plan: null, plans: 0, requests: 1 };
  renderPlayControls();
  const t0 = performance.now();
  try {
    const a = await skillPost('/api/control', controlBody(skill, markers, null));
    const p = state.play;
    if (!p || p.id !== id || skill !== state.skill) return;
    adoptPlan(a, markers, skill, performance.now() - t0);
    p.x = a.lqt.x[0].slice();  // the default start [yhat_1; 0]
    p.executed = [p.x.slice()];
    p.pushed = [false];
    p.status = 'playing';
    scheduleStep();
  } catch (e) {
    if (state.play && state.play.id === id) { state.play = null; showError(e.message); }
  } finally {
    renderWorkspace(); renderPlayControls(); renderStatus();
  }
}

export function stopPlay() {
  const p = state.play;
  if (!p) return;
  if (p.status === 'planning') { state.play = null; } else if (p.status === 'playing') { p.status = 'stopped'; p.held = false; }
  renderWorkspace(); renderPlayControls();
}

// One control sample: k -> k + 1. Held, the point is where the hand holds it, at rest.
function stepPlay() {
  const p = state.play;
  if (!p || p.status !== 'playing') return false;
  const g = p.plan;
  if (!p.held) {
    const j = p.k - g.k0, K = g.K[j], f = g.f[j], x = p.x, N = x.length;
    const u = f.map((fi, i) => { let v = fi; for (let c = 0; c < N; c++) v -= K[i][c] * x[c]; return v; });
    const next = new Array(N);
    for (let r = 0; r < N; r++) {
      let v = 0;
      for (let c = 0; c < N; c++) v += g.A[r][c] * x[c];
      for (let c = 0; c < u.length; c++) v += g.B[r][c] * u[c];
      next[r] = v;
    }
    p.x = next;
  }
  p.k++;
  p.executed.push(p.x.slice());
  p.pushed.push(p.held);
  if (p.k >= p.T - 1) { p.status = 'done'; p.held = false; }
  return true;
}
function scheduleStep() {
  if (playClockMode !== 'frames' || playFrame || !playing()) return;
  playFrame = true;
  requestAnimationFrame(() => {
    playFrame = false;
    if (playClockMode !== 'frames') return;
    if (stepPlay()) { renderPlayLayer(); renderPlayControls(); }
    scheduleStep();
  });
}

// Play's clock (studioView.playClock): 'frames' (one control sample per animation frame, the
// default) or 'manual' (samples advance only by playStep(n), which returns the sample reached): a
// test or a console steps the loop by sample count, whatever the machine's speed.
export function playClock(mode) {
  playClockMode = mode === 'manual' ? 'manual' : 'frames';
  scheduleStep();
  return playClockMode;
}
export function playStep(n) {
  for (let i = 0; i < (n || 1) && stepPlay(); i++) { /* one sample */ }
  renderPlayLayer(); renderPlayControls();
  return state.play ? state.play.k : -1;
}

// The hand at world point w, `offset` from where it grabbed the point: the position part of the
// state, derivatives 0.
export function hold(w, offset) {
  const p = state.play;
  if (!p || p.status !== 'playing') return;
  const x = new Array(p.x.length).fill(0);
  [x[0], x[1]] = clampToWorld(w[0] + offset[0], w[1] + offset[1]);
  p.x = x;
  p.held = true;
  p.executed[p.k] = x.slice();  // the state at this sample is where the hand put it
  p.pushed[p.k] = true;
  renderPlayLayer(); renderPlayControls();
}
