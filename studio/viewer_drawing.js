// The viewer's workspace (viewer.js): poses of 3-D positions and an orientation drawn on the chosen
// plane — a grid in the file's units, the demonstrations, the reproduction for the selected
// situation (and, when asked, the controller's run over it), the orientation as small triads (the rotation's x, y, z axes: red, green, blue,
// projected) at regular samples along the reproduction and the selected demonstration, the
// reproduction's position covariance as 1-sigma ellipses at the triads' samples, and the frames'
// origins as markers that can be dragged. Drawn in the SVG's user units (not in the
// teaching workspace's world group), through the map of projection.js.
import { $ } from './dom.js';
import { ellipseShape, MARKER_FILLS } from './drawing.js';
import { frameOrigin, fromSvg, gridStep, planeAxes, planeCovariance, PLANES, rotationOf, toSvg, WORKSPACE } from './projection.js';
import { state } from './state.js';

const SVGNS = 'http://www.w3.org/2000/svg';
export const TRIAD = 0.07;  // length of a triad's axis in SVG units (a unit axis in the plane)
const AXIS_CLASS = ['triad-x', 'triad-y', 'triad-z'];
const P = (v) => (Math.round(v * 1e6) / 1e6).toString();
function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

// The samples that carry a triad: `count` regular ones, round(k (T - 1) / (count - 1)).
export function triadSamples(T, count) {
  const n = Math.max(2, Math.min(count, T));
  const out = [];
  for (let k = 0; k < n; k++) { const i = Math.round(k * (T - 1) / (n - 1)); if (out.at(-1) !== i) out.push(i); }
  return out;
}

// A pose row y's position projected on the plane: [u, v].
export function projected(v, y) {
  const [i, j] = PLANES[v.plane];
  return [y[v.parts.position + i], y[v.parts.position + j]];
}
const svgOf = (v, y) => toSvg(v.map, ...projected(v, y));
const pathD = (v, rows) => rows.map((y, k) => (k ? 'L' : 'M') + svgOf(v, y).map(P).join(',')).join('');

function triads(v, g, rows, cls, testid) {
  const [i, j] = PLANES[v.plane];
  for (const k of triadSamples(rows.length, v.triads)) {
    const y = rows[k], [X, Y] = svgOf(v, y);
    const R = rotationOf(y.slice(v.parts.orientation, v.parts.orientation + 4));
    const t = el('g', { class: `triad ${cls}`, 'data-testid': `${testid}-${k}`, 'data-sample': k }, g);
    for (let c = 0; c < 3; c++) {
      // the rotated axis c is R's column c; its two shown coordinates (the plane's y up, the SVG's down)
      el('line', { x1: P(X), y1: P(Y), x2: P(X + TRIAD * R[i][c]), y2: P(Y - TRIAD * R[j][c]), class: AXIS_CLASS[c] }, t);
    }
  }
}

// The grid lines at multiples of one step that fall in [lo, hi]: by an integer index, at most
// GRID_LINES_MAX (gridStep gives about 6; for coordinates so large that lo + step rounds back to
// lo, a loop adding the step would never end).
const GRID_LINES_MAX = 50;
function gridLines(lo, hi, step) {
  const first = Math.ceil(lo / step), out = [];
  if (!Number.isFinite(first)) return out;
  for (let n = 0; n < GRID_LINES_MAX; n++) {
    const u = (first + n) * step;
    if (!(u <= hi)) break;
    if (out.length && u === out.at(-1)) break;  // beyond a double's resolution here
    out.push(u);
  }
  return out;
}

function grid(v, g) {
  const box = WORKSPACE, m = v.map;
  const [u0, vb] = fromSvg(m, box.x0, box.y0), [u1, va] = fromSvg(m, box.x1, box.y1);
  const step = gridStep(Math.max(u1 - u0, vb - va));
  const digits = Math.max(0, -Math.floor(Math.log10(step)));
  const [nu, nv] = planeAxes(v.plane);
  for (const u of gridLines(u0, u1, step)) {
    const [X] = toSvg(m, u, 0);
    el('line', { x1: P(X), y1: box.y0, x2: P(X), y2: box.y1, class: 'viewer-grid' }, g);
    el('text', { x: P(X + 0.008), y: box.y1 - 0.012, class: 'viewer-grid-label' }, g).textContent = `${nu} ${u.toFixed(digits)}`;
  }
  for (const w of gridLines(va, vb, step)) {
    const [, Y] = toSvg(m, 0, w);
    el('line', { x1: box.x0, y1: P(Y), x2: box.x1, y2: P(Y), class: 'viewer-grid' }, g);
    el('text', { x: box.x0 + 0.01, y: P(Y - 0.01), class: 'viewer-grid-label' }, g).textContent = `${nv} ${w.toFixed(digits)}`;
  }
}

// Everything, from state.viewer (nothing when the page is not viewing).
export function renderViewer() {
  const g = $('viewer-layer');
  while (g.firstChild) g.removeChild(g.firstChild);
  const v = state.viewer;
  if (!v) return;
  grid(v, g);
  const demos = el('g', { class: 'viewer-demos' }, g);
  for (const d of v.demos || []) {
    const sel = d.name === v.selected;
    el('path', { d: pathD(v, d.y), class: `viewer-demo${sel ? ' selected' : ''}`, 'data-testid': `viewer-demo-${d.name}` }, demos);
  }
  const r = v.reproduction;
  const selectedDemo = (v.demos || []).find((d) => d.name === v.selected);
  if (selectedDemo && v.showDemoTriads) triads(v, el('g', { class: 'viewer-demo-triads' }, g), selectedDemo.y, 'demo', 'viewer-demo-triad');
  if (r && v.showEllipses && Array.isArray(r.sigma)) {
    // the positions' 1-sigma ellipse on the plane at each triad's sample, under the path
    const ge = el('g', { class: 'viewer-ellipses' }, g);
    for (const k of triadSamples(r.mean.length, v.triads)) {
      const [X, Y] = svgOf(v, r.mean[k]).map(P), e = ellipseShape(planeCovariance(v.parts, v.plane, v.map, r.sigma[k]));
      el('ellipse', { cx: X, cy: Y, rx: P(e.rx), ry: P(e.ry), transform: `rotate(${e.deg.toFixed(3)} ${X} ${Y})`,
                      class: 'viewer-ellipse', 'data-testid': `viewer-ellipse-${k}`, 'data-sample': k }, ge);
    }
  }
  if (r) {
    el('path', { d: pathD(v, r.mean), class: 'viewer-repro', 'data-testid': 'viewer-repro' }, g);
    triads(v, el('g', { class: 'viewer-repro-triads' }, g), r.mean, 'repro', 'viewer-triad');
  }
  if (r && r.lqt) {  // the controller's run (POST /api/control): its poses, over the reproduction
    el('path', { d: pathD(v, r.lqt.pose), class: 'viewer-ctl', 'data-testid': 'viewer-ctl' }, g);
    triads(v, el('g', { class: 'viewer-ctl-triads' }, g), r.lqt.pose, 'ctl', 'viewer-ctl-triad');
  }
  const markers = el('g', { class: 'viewer-frames' }, g);
  v.frames.forEach((f, j) => {
    const moving = Array.isArray(f.b[0]);
    if (moving) el('path', { d: pathD(v, f.b), class: 'viewer-frame-path', 'data-testid': `viewer-moving-frame-${j + 1}` }, markers);
    const [X, Y] = svgOf(v, frameOrigin(f));
    const m = el('g', { class: `viewer-frame${moving ? ' moving' : ''}`, 'data-testid': `viewer-frame-${j + 1}`, 'data-viewer-frame': j,
                        transform: `translate(${P(X)} ${P(Y)})` }, markers);
    el('circle', { r: 0.026, fill: MARKER_FILLS[j % MARKER_FILLS.length], class: 'viewer-frame-body', 'data-viewer-frame': j }, m);
    el('title', {}, m).textContent = moving ? `${v.frameNames[j]}: the frame's origin at the first time; it moves in time along the dashed path, so it is not dragged`
      : `${v.frameNames[j]}: the frame's origin; drag it to move the frame in ${planeAxes(v.plane).join(' and ')}`;
    el('text', { x: 0.034, y: -0.03, class: 'viewer-frame-label' }, m).textContent = v.frameNames[j];
  });
}
