// The viewer: what the studio shows of the orientation task's files (3-D positions and a unit
// quaternion, space R3 × S3; a riemannian skill, `tpgmm fit --geometry riemannian`), which the
// workspace of the plane cannot teach. Opening such a file switches the page into view mode
// (labelled so; teaching and adding are for the plane, the teaching state waits untouched): the
// demonstrations and the skill's reproduction for the selected situation (the frames of one
// demonstration, or of one the skill remembers) drawn on the plane the person chooses, the
// orientation as triads, the frames' origins as markers. Dragging a marker moves that frame in
// the two shown coordinates and reproduces again (POST /api/reproduce with the situation's own
// times, the skill by its key: at most one request in flight, the latest frames winning). A frame
// that moves in time is sent as its track, drawn as the dashed path of its origin, and not dragged.
// With "controller" checked, the skill's linear quadratic tracking controller on the manifold runs
// over the situation's times too (POST /api/control) and its path and orientation are drawn.
// Opening a 2-D file, or Close, returns to the studio.
import { $ } from './dom.js';
import { skillPost } from './live.js';
import { clearMessage, showError, showInfo } from './messages.js';
import { renderFiles } from './panel.js';
import { stopPlay } from './play.js';
import { fitView, frameOrigin, frameOrigins, fromSvg, PLANES, poseParts, toSvg, WORKSPACE } from './projection.js';
import { clone, state } from './state.js';
import { projected, renderViewer, triadSamples } from './viewer_drawing.js';

let teachingSubtitle = '';  // the studio's, while the viewer shows its own

// Whether a file is the viewer's: a riemannian skill, or demonstrations that are not 2-D.
export const forTheViewer = (obj) => (obj.format === 'tpgmm.skill' && obj.geometry === 'riemannian')
  || (obj.format === 'tpgmm.demonstrations' && obj.dim !== 2);

const constant = (f) => !Array.isArray(f.A[0][0]);
const framesOfSkill = (skill) => skill.model.mu.length;
const framesOfDemos = (demos) => (demos.length && Array.isArray(demos[0].frames) ? demos[0].frames.length : null);

// Opens `obj` in the viewer, or says exactly why not (and changes nothing: the viewer's state is
// built as a new object, checked, and only then becomes state.viewer; any exception on the way —
// a malformed file the checks below did not foresee — is the refusal's reason).
export function openInViewer(obj, source) {
  const skill = obj.format === 'tpgmm.skill';
  const what = skill ? 'a riemannian skill' : `demonstrations of dimension ${JSON.stringify(obj.dim)}${Array.isArray(obj.space) ? ` (${obj.space.join(' × ')})` : ''}`;
  const refuse = (why) => { showError(`${source}: ${what}: ${why}`); return false; };
  let next;
  try {
    next = viewerWith(obj, source, skill);
  } catch (e) {
    return refuse(e.message);
  }
  if (typeof next === 'string') return refuse(next);
  stopPlay();  // a play of the teaching skill would go on under the viewer
  generation++;
  state.viewer = next;
  fit();
  if (!document.body.classList.contains('viewing')) teachingSubtitle = $('subtitle').textContent;
  document.body.classList.add('viewing');
  $('subtitle').textContent = `viewer of ${next.parts.name} poses — teaching and adding are for the plane`;
  renderViewerPanel();
  renderFiles();
  renderViewer();
  requestViewerReproduction();
  showInfo(`${source}: opened in the viewer (${what})`);
  return true;
}

// One situation's times and frames, checked: the viewer reproduces for them and draws their origins.
function checkedSituation(d, i, P, dim) {
  const name = d && typeof d.name === 'string' ? d.name : `demonstration ${i + 1}`;
  if (!d || typeof d !== 'object') throw new Error(`${name} is not an object`);
  const t = timesOf(d.t);
  if (!t) throw new Error(`${name} has no times "t" (a list, or {t0, t1, T})`);
  if (!Array.isArray(d.frames) || d.frames.length !== P) throw new Error(`${name} has ${Array.isArray(d.frames) ? d.frames.length : 'no'} frames, not ${P}`);
  for (const f of d.frames) {
    if (!f || !Array.isArray(f.A) || !Array.isArray(f.b) || !f.b.length) throw new Error(`${name}: a frame without A and b`);
    const b = frameOrigin(f);
    if (!Array.isArray(b) || b.length !== dim || !b.every(Number.isFinite)) throw new Error(`${name}: a frame's b is not ${dim} finite numbers`);
  }
  return { name, t, frames: d.frames };
}

// The viewer's state with `obj` opened (a new object; the current viewer is not touched), or the
// reason it cannot be.
function viewerWith(obj, source, skill) {
  const v = state.viewer;
  const parts = poseParts(obj.space);
  if (parts.problem) return `${parts.problem}; the studio teaches tasks in the plane, tpgmm and the Python package read it`;
  if (skill && !(obj.model && Array.isArray(obj.model.mu) && obj.model.mu.length)) return 'no model.mu';
  if (skill && !(obj.model && Array.isArray(obj.model.priors))) return 'no model.priors';
  if (!skill && !(Array.isArray(obj.demos) && obj.demos.length)) return 'no \'demos\' list';
  if (!skill && obj.dim !== parts.dim) return `its dim ${obj.dim} is not its space's ${parts.dim}`;
  const P = skill ? framesOfSkill(obj) : framesOfDemos(obj.demos);
  // the other file the viewer holds must be of the same task: its space and its frames
  const other = v && (skill ? v.demos : v.skill);
  if (other) {
    const otherP = skill ? framesOfDemos(v.demos) : framesOfSkill(v.skill);
    const otherName = skill ? v.sources.demos : v.sources.skill;
    if (parts.name !== v.parts.name) return `its space ${parts.name} is not that of ${otherName} on the viewer (${v.parts.name}): close the viewer first`;
    if (P !== otherP) return `it has ${P} frames, ${otherName} on the viewer ${otherP}: open ${skill ? 'the skill of those demonstrations' : 'the demonstrations of that skill'}, or close the viewer first`;
  }
  const kept = v && other ? v : null;  // the other file stays; everything else starts afresh
  const next = { sources: { demos: null, skill: null }, skill: null, demos: null, demosFile: null, task: null,
                 plane: kept ? kept.plane : 'x-z', triads: kept ? kept.triads : 12, showDemoTriads: kept ? kept.showDemoTriads : true,
                 showEllipses: kept ? kept.showEllipses : true, controller: kept ? kept.controller : false,
                 selected: kept ? kept.selected : null, frames: [], moved: false, reproduction: null };
  if (kept && skill) Object.assign(next, { demos: kept.demos, demosFile: kept.demosFile, task: kept.task, sources: { demos: kept.sources.demos, skill: null } });
  if (kept && !skill) Object.assign(next, { skill: kept.skill, sources: { demos: null, skill: kept.sources.skill } });
  next.parts = parts;
  if (skill) { next.skill = obj; next.sources.skill = source; } else { next.demos = obj.demos; next.demosFile = obj; next.sources.demos = source; next.task = obj.task; }
  next.frameNames = frameNames(next, P);
  for (const d of next.demos || []) {
    if (!d || !Array.isArray(d.y) || !d.y.every((y) => Array.isArray(y) && y.length === parts.dim)) return `${d && d.name ? d.name : 'a demonstration'}'s samples y are not rows of ${parts.dim}`;
  }
  const remembered = next.demos || (next.skill.memory && next.skill.memory.demos);
  if (!Array.isArray(remembered) || !remembered.length) return 'the skill\'s memory holds no demonstrations (memory.demos) to take a situation from: open its demonstrations';
  next.situations = remembered.map((d, i) => checkedSituation(d, i, P, parts.dim));
  if (!next.situations.some((s) => s.name === next.selected)) next.selected = next.situations[0].name;
  selectSituationOf(next, next.selected);
  return next;
}

// A skill's remembered times: a list, or a uniform grid stored as {t0, t1, T} (docs/FORMATS.md),
// rebuilt as the library's reader does, t0 + (t1 - t0) k / (T - 1); null when it is neither (or
// a grid beyond the server's samples_max, which /api/reproduce would refuse anyway).
function timesOf(t) {
  if (Array.isArray(t)) return t.length >= 2 && t.every(Number.isFinite) ? t : null;
  if (!t || !Number.isInteger(t.T) || t.T < 2 || t.T > 100000 || !Number.isFinite(t.t0) || !Number.isFinite(t.t1)) return null;
  return Array.from({ length: t.T }, (_, k) => (t.T === 1 ? t.t0 : t.t0 + (t.t1 - t.t0) * k / (t.T - 1)));
}

// The frames' names: the demonstrations' task when it names them all, else frame1 … frameP.
function frameNames(v, P) {
  const t = v.task;
  if (t && Array.isArray(t.frames) && t.frames.length === P) return t.frames.map((f) => String(f.name));
  return Array.from({ length: P }, (_, i) => `frame${i + 1}`);
}

export function closeViewer() {
  if (!state.viewer) return;
  state.viewer = null;
  document.body.classList.remove('viewing');
  $('subtitle').textContent = teachingSubtitle;
  renderFiles();
  renderViewer();
}

function selectSituation(name) {
  generation++;  // an answer in flight for the situation before is not drawn for this one
  selectSituationOf(state.viewer, name);
}
function selectSituationOf(v, name) {
  const s = v.situations.find((x) => x.name === name);
  v.selected = s.name;
  v.frames = clone(s.frames);
  v.moved = false;
}

// The map of the plane into the workspace: every demonstration, every situation's frame origins
// and the reproduction drawn (while there is no demonstration to show the skill's extent).
function fit() {
  const v = state.viewer, pts = [];
  for (const d of v.demos || []) for (const y of d.y) pts.push(projected(v, y));
  for (const s of v.situations) for (const f of s.frames) for (const b of frameOrigins(f)) pts.push(projected(v, b));
  if (!v.demos && v.reproduction) for (const y of v.reproduction.mean) pts.push(projected(v, y));
  v.map = fitView(pts, WORKSPACE);
  v.fittedWithReproduction = !v.demos && !!v.reproduction;
}

// ------------------------------------------------------------------ the reproduction
let wanted = false, inFlight = false;
// Counts the openings and the situations chosen: an answer that comes back after either is for
// what the viewer showed before, and is not drawn (the loop asks again for what it shows now).
let generation = 0;
export const viewerIdle = () => !wanted && !inFlight && !drag;
export function requestViewerReproduction() {
  wanted = true;
  if (!inFlight) runReproduction();
}
async function runReproduction() {
  inFlight = true;
  while (wanted) {
    wanted = false;
    const v = state.viewer;
    if (!v || !v.skill) break;
    const s = v.situations.find((x) => x.name === v.selected);
    const frames = clone(v.frames), asked = generation;
    try {
      // With the controller on, POST /api/control: the same reproduction and, beside it, the run
      // of the linear quadratic tracking controller on the manifold over the situation's times.
      const route = v.controller ? '/api/control' : '/api/reproduce';
      const a = await skillPost(route, { skill: v.skill, frames, t: s.t, smooth: 1 });
      if (state.viewer !== v || asked !== generation) continue;
      v.reproduction = Object.assign(a, { situation: s.name, frames });
      if (!v.demos && !v.fittedWithReproduction) fit();
      renderViewer();
      renderViewerPanel();
    } catch (e) { if (state.viewer === v && asked === generation) showError(e.message); }
  }
  inFlight = false;
}

// ------------------------------------------------------------------ the side panel's card
export function renderViewerPanel() {
  const v = state.viewer;
  $('card-viewer').classList.toggle('hidden', !v);
  if (!v) return;
  $('viewer-space').textContent = v.parts.name;
  $('viewer-plane').value = v.plane;
  const sel = $('viewer-situation');
  const names = v.situations.map((s) => s.name);
  if ([...sel.options].map((o) => o.value).join() !== names.join()) {
    sel.textContent = '';
    for (const n of names) { const o = document.createElement('option'); o.value = n; o.textContent = n; sel.appendChild(o); }
  }
  sel.value = v.selected;
  $('viewer-triads').value = String(v.triads);
  $('viewer-demo-triads').checked = v.showDemoTriads;
  $('viewer-ellipses').checked = v.showEllipses;
  $('viewer-controller').checked = v.controller;
  $('viewer-controller').disabled = !v.skill;
  const files = [v.sources.demos, v.sources.skill].filter(Boolean).join(' + ');
  const r = v.reproduction;
  const moving = v.frameNames.filter((_, j) => !constant(v.frames[j]));
  $('viewer-status').textContent = [
    `${files}: ${v.demos ? `${v.demos.length} demonstrations` : 'no demonstrations (open them to see them)'}, ${v.skill ? `a riemannian skill of ${v.skill.model.priors.length} components` : 'no skill (open a riemannian skill of these frames to see its reproduction)'}.`,
    r ? `Reproduction for ${r.situation}'s frames${v.moved ? ' (moved)' : ''}: ${r.mean.length} samples, ${triadSamples(r.mean.length, v.triads).length} triads, ${r.ms.toFixed(2)} ms in the server.` : '',
    r && r.lqt ? controllerText(r) : '',
    moving.length ? `${moving.join(' and ')} ${moving.length > 1 ? 'move' : 'moves'} in time (the dashed path; the marker at the first time): reproduced with ${moving.length > 1 ? 'their' : 'its'} motion, not dragged.` : '',
  ].filter(Boolean).join(' ');
  $('viewer-reset').disabled = !v.moved;
}

// How closely the controller's run follows the reproduction: the largest distance of its
// positions and the largest angle between its orientation and the GMR's, 2 acos |q . p| (the
// quaternions are unit; the clamp keeps acos in its domain at rounding).
export function trackingOf(v, r) {
  let pos = 0, deg = 0;
  const o = v.parts.orientation, p = v.parts.position;
  r.lqt.pose.forEach((y, k) => {
    const m = r.mean[k];
    pos = Math.max(pos, Math.hypot(y[p] - m[p], y[p + 1] - m[p + 1], y[p + 2] - m[p + 2]));
    let dot = 0;
    for (let c = 0; c < 4; c++) dot += y[o + c] * m[o + c];
    deg = Math.max(deg, 2 * Math.acos(Math.min(1, Math.abs(dot))) * 180 / Math.PI);
  });
  return { pos, deg };
}
function controllerText(r) {
  const { pos, deg } = trackingOf(state.viewer, r), l = r.lqt;
  return `The controller (linear quadratic tracking on the manifold, order ${l.order}, r = ${l.r}; the magenta path): within ${pos.toPrecision(2)} of the reproduction's positions and ${deg.toFixed(1)}° of its orientation, stiff where the covariance is small.`;
}

function listenToTheCard() {
  $('viewer-plane').addEventListener('change', (e) => { const v = state.viewer; if (!v || !PLANES[e.target.value]) return; v.plane = e.target.value; fit(); renderViewer(); renderViewerPanel(); });
  $('viewer-situation').addEventListener('change', (e) => { if (!state.viewer) return; selectSituation(e.target.value); renderViewer(); renderViewerPanel(); requestViewerReproduction(); });
  $('viewer-triads').addEventListener('change', (e) => {
    const v = state.viewer, n = Number(e.target.value);
    if (!v) return;
    if (!Number.isInteger(n) || n < 2 || n > 100) { showError('triads: a whole number from 2 to 100'); renderViewerPanel(); return; }
    v.triads = n; renderViewer(); renderViewerPanel();
  });
  $('viewer-demo-triads').addEventListener('change', (e) => { if (state.viewer) { state.viewer.showDemoTriads = e.target.checked; renderViewer(); } });
  $('viewer-ellipses').addEventListener('change', (e) => { if (state.viewer) { state.viewer.showEllipses = e.target.checked; renderViewer(); } });
  $('viewer-controller').addEventListener('change', (e) => { const v = state.viewer; if (!v) return; v.controller = e.target.checked; requestViewerReproduction(); });
  $('viewer-reset').addEventListener('click', () => { if (!state.viewer) return; selectSituation(state.viewer.selected); renderViewer(); renderViewerPanel(); requestViewerReproduction(); });
  $('viewer-close').addEventListener('click', () => { clearMessage(); closeViewer(); renderViewerPanel(); });
}

// ------------------------------------------------------------------ dragging a frame's origin
const svg = $('workspace');
let drag = null;  // {j, pointerId} while a frame's marker is held
export function viewerToClient(u, w) {
  const [X, Y] = toSvg(state.viewer.map, u, w);
  const p = new DOMPoint(X, Y).matrixTransform(svg.getScreenCTM());
  return [p.x, p.y];
}
function planePoint(e) {
  const p = new DOMPoint(e.clientX, e.clientY).matrixTransform(svg.getScreenCTM().inverse());
  return fromSvg(state.viewer.map, p.x, p.y);
}
function listenToThePointer() {
  svg.addEventListener('pointerdown', (e) => {
    const el = state.viewer && e.isPrimary && e.button === 0 && e.target.closest ? e.target.closest('[data-viewer-frame]') : null;
    if (!el || drag) return;
    const j = Number(el.dataset.viewerFrame);
    if (!constant(state.viewer.frames[j])) return;  // a frame moving in time keeps its motion
    drag = { j, pointerId: e.pointerId };
    svg.setPointerCapture(e.pointerId);
    e.preventDefault();
  });
  svg.addEventListener('pointermove', (e) => {
    if (!drag || e.pointerId !== drag.pointerId || !state.viewer) return;
    const v = state.viewer, [u, w] = planePoint(e), [i, k] = PLANES[v.plane], o = v.parts.position;
    const f = v.frames[drag.j];
    f.b[o + i] = u; f.b[o + k] = w;  // the frame moves in the two shown coordinates only
    v.moved = true;
    renderViewer();
    requestViewerReproduction();
  });
  const end = (e) => { if (drag && e.pointerId === drag.pointerId) { drag = null; renderViewerPanel(); } };
  svg.addEventListener('pointerup', end);
  svg.addEventListener('pointercancel', end);
}

listenToTheCard();
listenToThePointer();
