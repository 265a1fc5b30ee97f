// The workspace: an SVG in world coordinates (y up, WORLD below). Draws the grid, the
// demonstrations and pending strokes, the reproduction with its GMR ellipses and product
// Gaussians (or the comparison's reproductions), the task-parameter markers, the executed path of
// play and the legend, all from the state; converts between the pointer's client pixels and the
// world.
import { $ } from './dom.js';
import { state, demoStatus, hasMarker, KIND_TEXT, markerFromFrame, oriented, relativeFrame, skillId, techniques } from './state.js';

const SVGNS = 'http://www.w3.org/2000/svg';
export const WORLD = { x0: -1.3, x1: 1.3, y0: -0.9, y1: 0.9 };
const AXIS = 0.13;          // length of a marker's axes v1, v2 (world units)
const ELLIPSE_EVERY = 10;   // a GMR covariance ellipse at every 10th sample
// The paper's colours (Fig. 2-7, 17): existing black/cyan, generative green, model addition red,
// direct update magenta, batch re-estimate blue; further techniques take the rest.
export const COLOURS = { existing: '#1d2329', generative: '#2a9d3a', addition: '#d62728', direct: '#c2189b',
                         batch: '#1f6fc5', stats: '#ee8a12' };
const SPARE = ['#8c564b', '#17a2b8', '#9c9c1f', '#6c757d', '#6f42c1'];
export function colourOf(key) {
  if (COLOURS[key]) return COLOURS[key];
  const names = techniques().map((t) => t.name).filter((n) => !COLOURS[n]);
  const i = names.indexOf(key);
  return SPARE[(i < 0 ? 0 : i) % SPARE.length];
}
export const statusColour = { learned: 'var(--learned)', added: 'var(--added)', new: 'var(--new)' };

export const svg = $('workspace');  // pointer.js listens to it
const world = $('world');
function el(name, attrs, parent) {
  const e = document.createElementNS(SVGNS, name);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}
const clear = (g) => { while (g.firstChild) g.removeChild(g.firstChild); };
const P = (v) => (Math.round(v * 1e5) / 1e5).toString();
function pathD(points) {
  let d = '';
  for (let i = 0; i < points.length; i++) d += (i ? 'L' : 'M') + P(points[i][0]) + ',' + P(points[i][1]);
  return d;
}

export function clientToWorld(cx, cy) {
  const m = world.getScreenCTM().inverse();
  const p = new DOMPoint(cx, cy).matrixTransform(m);
  return [p.x, p.y];
}
export function worldToClient(x, y) {
  const p = new DOMPoint(x, y).matrixTransform(world.getScreenCTM());
  return [p.x, p.y];
}
// The point (x, y) moved into the workspace.
export function clampToWorld(x, y) {
  return [Math.min(WORLD.x1, Math.max(WORLD.x0, x)), Math.min(WORLD.y1, Math.max(WORLD.y0, y))];
}

// The 1-sigma ellipse of a 2x2 covariance: its semi-axes (the square roots of the eigenvalues,
// rx the larger) and the rotation of rx's axis in degrees (also the viewer's, viewer_drawing.js).
export function ellipseShape(S) {
  const a = S[0][0], b = S[0][1], c = S[1][1];
  const m = (a + c) / 2, d = Math.sqrt(((a - c) / 2) ** 2 + b * b);
  const l1 = Math.max(m + d, 0), l2 = Math.max(m - d, 0);
  return { rx: Math.sqrt(l1), ry: Math.sqrt(l2), deg: (0.5 * Math.atan2(2 * b, a - c)) * 180 / Math.PI };
}

// 1-sigma ellipse of a 2x2 covariance, made by `make(name, attrs)` (el into a layer, or a pool's put)
function ellipse(make, mu, S, cls, extra) {
  const { rx, ry, deg } = ellipseShape(S);
  return make('ellipse', Object.assign({ cx: P(mu[0]), cy: P(mu[1]), rx: P(rx), ry: P(ry),
    transform: `rotate(${deg.toFixed(3)} ${P(mu[0])} ${P(mu[1])})`, class: cls }, extra || {}));
}

// A layer redrawn by reusing its elements in order: put(name, attrs) gives the next child, made
// only when the one there is of another kind, with exactly `attrs` (others removed); end() drops
// the children left over. The reproduction is redrawn on every answer to a marker's move: the
// same elements with new numbers cost the browser far less than new ones.
function pool(g) {
  let i = 0;
  return {
    put(name, attrs) {
      let e = g.children[i];
      if (!e || e.localName !== name) { e = document.createElementNS(SVGNS, name); g.insertBefore(e, g.children[i] || null); }
      i++;
      for (const at of Array.from(e.attributes)) if (!(at.name in attrs)) e.removeAttribute(at.name);
      for (const [k, v] of Object.entries(attrs)) { const t = String(v); if (e.getAttribute(k) !== t) e.setAttribute(k, t); }
      return e;
    },
    end() { while (g.children.length > i) g.lastChild.remove(); },
  };
}

export function renderGrid() {
  const g = $('grid'); clear(g);
  const labels = $('labels'); clear(labels);
  for (let i = -13; i <= 13; i++) {
    const x = i / 10;
    el('line', { x1: x, y1: WORLD.y0, x2: x, y2: WORLD.y1, class: i === 0 ? 'axis' : (i % 5 === 0 ? 'major' : '') }, g);
    if (i % 5 === 0) el('text', { x: x + 0.008, y: WORLD.y1 - 0.012 }, labels).textContent = x.toFixed(1);
  }
  for (let j = -9; j <= 9; j++) {
    const y = j / 10;
    el('line', { x1: WORLD.x0, y1: y, x2: WORLD.x1, y2: y, class: j === 0 ? 'axis' : (j % 5 === 0 ? 'major' : '') }, g);
    if (j % 5 === 0 && j !== -9) el('text', { x: WORLD.x0 + 0.01, y: -y - 0.01 }, labels).textContent = y.toFixed(1);
  }
  const mlabels = el('g', { id: 'marker-labels' }, labels);
  mlabels.dataset.role = 'marker-labels';
}

export function renderDemos() {
  const g = $('layer-demos'); clear(g);
  if (!$('show-demos').checked) return;
  for (const d of state.demos) {
    const st = demoStatus(d.name);
    const cls = `demo-path ${st}${state.highlight === d.name ? ' highlight' : ''}`;
    const p = el('path', { d: pathD(d.y), class: cls }, g);
    p.dataset.testid = `demo-path-${d.name}`;
    // its point frames (the task's: the page's demonstrations are of its task), small triangles
    state.task.frames.forEach((f, i) => {
      if (f.kind !== 'point' || !d.frames[i]) return;
      const o = markerFromFrame(d.frames[i], false).at, s = 0.022;
      el('path', { d: `M${P(o[0])},${P(o[1] + s)}L${P(o[0] - s * 0.87)},${P(o[1] - s / 2)}L${P(o[0] + s * 0.87)},${P(o[1] - s / 2)}Z`,
        class: 'demo-object', stroke: statusColour[st] }, g);
    });
  }
}

// The pending and failed strokes, and `live` (the stroke being drawn: [t, x, y] points).
export function renderStrokes(live) {
  const g = $('layer-stroke'); clear(g);
  for (const s of state.strokes) {
    el('path', { d: pathD(s.stroke.map((p) => [p[1], p[2]])), class: s.status === 'failed' ? 'stroke-failed' : 'stroke-pending' }, g);
  }
  if (live && live.length > 1) el('path', { d: pathD(live.map((p) => [p[1], p[2]])), class: 'stroke-live' }, g);
}

export function renderReproduction() {
  const gr = pool($('layer-repro')), ge = pool($('layer-ellipses')), gp = pool($('layer-products')), gc = pool($('layer-compare'));
  const r = state.reproduction;
  const comparing = !!state.compare;
  if (r && r.skillId === skillId(state.skill)) {
    if (!comparing && $('show-products').checked && Array.isArray(r.products)) {
      r.products.forEach((q, i) => {
        ellipse(gp.put, q.mu, q.sigma, 'product-ellipse', { 'fill-opacity': (0.05 + 0.35 * q.prior).toFixed(3), 'data-testid': `product-${i + 1}` });
        gp.put('circle', { cx: P(q.mu[0]), cy: P(q.mu[1]), r: 0.006, class: 'product-centre' });
      });
    }
    if (!comparing && $('show-ellipses').checked) {
      for (let k = 0; k < r.mean.length; k += ELLIPSE_EVERY) ellipse(ge.put, r.mean[k], r.sigma[k], 'repro-ellipse');
    }
    gr.put('path', Object.assign({ d: pathD(r.mean), class: comparing ? 'compare-path existing' : 'repro-path', 'data-testid': 'repro-path' },
      comparing ? { stroke: COLOURS.existing } : {}));
  }
  if (comparing) {
    for (const e of state.compare.entries) {
      if (e.key === 'existing' || !e.repro) continue;
      gc.put('path', { d: pathD(e.repro.mean), class: 'compare-path', stroke: e.colour, 'data-testid': `compare-path-${e.key}` });
    }
  }
  for (const g of [gr, ge, gp, gc]) g.end();
}

// A marker's fill: by the frame's place in the task (the sweeping task's start yellow, object
// red, dustpan blue, as before tasks).
export const MARKER_FILLS = ['#ffd54f', '#ef6c57', '#64b5f6', '#81c784', '#ba68c8', '#ffb74d', '#4dd0e1', '#a1887f'];
const BODY = {
  'stroke-start': (g) => el('circle', { cx: 0, cy: 0, r: 0.032 }, g),
  point: (g) => el('path', { d: 'M0,0.042L-0.037,-0.022L0.037,-0.022Z' }, g),
  'stroke-end': (g) => el('rect', { x: -0.03, y: -0.03, width: 0.06, height: 0.06 }, g),
  oriented: (g) => el('path', { d: 'M0.042,0L0.012,0.03L-0.03,0.03L-0.03,-0.03L0.012,-0.03Z' }, g),  // points along v1
  relative: (g) => el('circle', { cx: 0, cy: 0, r: 0.016 }, g),
};
const GRIP = [0, -0.085];  // a stroke-start marker's move grip, in its own frame (beside -v2)

// Every frame of the task at its marker: a point's body only; an oriented or stroke-* frame with
// its axes v1 (red), v2 (green) and the round handle that turns it; a stroke-start frame also
// with its move grip (its body starts strokes); a relative frame with dashed axes from the frames
// it is made of, not draggable. Each labelled with its name.
//
// The elements are built once per task (and again when the layer was cleared or the task's frames
// changed); a move only sets each marker's placement: its group's transform, its grip's counter-
// rotation and its label's place. A marker's move is the studio's most frequent redraw (every
// pointer move of a drag), and new elements would cost the browser a style and layout pass over
// them on every one.
let markerElements = null;  // { signature, layer, labels, entries: [{ f, grp, grip, label }] }
export function renderMarkers() {
  const g = $('layer-markers');
  const labels = document.querySelector('[data-role=marker-labels]');
  const signature = JSON.stringify(state.task.frames.map((f) => [f.name, f.kind, f.of, f.towards, hasMarker(f)]));
  const built = markerElements;
  const intact = built && built.signature === signature && built.layer === g && built.labels === labels
    && built.entries.every((x) => x.grp.parentNode === g && (!x.label || x.label.parentNode === labels));
  if (!intact) markerElements = buildMarkers(g, labels, signature);
  for (const x of markerElements.entries) placeMarker(x);
}

function buildMarkers(g, labels, signature) {
  clear(g);
  if (labels) clear(labels);
  const entries = [];
  // points under the oriented ones (as the object under start and dustpan before)
  const order = state.task.frames.map((f, i) => [f, i]).sort((a, b) => (a[0].kind === 'point' ? 0 : 1) - (b[0].kind === 'point' ? 0 : 1));
  for (const [f, i] of order) {
    const key = f.name;
    const hasAxes = oriented(f.kind) || f.kind === 'relative';
    const grp = el('g', { class: `marker kind-${f.kind}` }, g);
    grp.dataset.testid = `marker-${key}`;
    grp.dataset.kind = f.kind;
    if (f.kind !== 'relative') grp.dataset.marker = key;
    const h = 0.022;
    if (hasAxes) {
      // axes v1 (red), v2 (green), each with a small head
      const dash = f.kind === 'relative' ? { 'stroke-dasharray': '4 3' } : {};
      el('line', Object.assign({ x1: 0, y1: 0, x2: AXIS, y2: 0, class: 'axis-v1' }, dash), grp);
      el('path', { d: `M${AXIS + h},0L${AXIS - 0.002},${h * 0.45}L${AXIS - 0.002},${-h * 0.45}Z`, class: 'axis-v1-head' }, grp);
      el('line', Object.assign({ x1: 0, y1: 0, x2: 0, y2: AXIS * 0.8, class: 'axis-v2' }, dash), grp);
      el('path', { d: `M0,${AXIS * 0.8 + h}L${h * 0.45},${AXIS * 0.8 - 0.002}L${-h * 0.45},${AXIS * 0.8 - 0.002}Z`, class: 'axis-v2-head' }, grp);
    }
    const body = BODY[f.kind](grp);
    body.setAttribute('class', 'marker-body');
    body.setAttribute('fill', f.kind === 'relative' ? '#ffffff' : MARKER_FILLS[i % MARKER_FILLS.length]);
    body.dataset.testid = `marker-${key}-body`;
    let grip = null;
    if (f.kind === 'relative') {
      el('title', {}, body).textContent = `${key}: relative frame at ${f.of}, its v1 towards ${f.towards} (moves with them)`;
    } else if (f.kind === 'stroke-start') {
      body.dataset.drag = 'body-draws';
      el('title', {}, body).textContent = `${key}: press here and drag to draw a demonstration from it; move the marker by its grip`;
      grip = el('g', { class: 'grip' }, grp);
      const sq = el('rect', { x: -0.018, y: -0.018, width: 0.036, height: 0.036, rx: 0.005, class: 'grip-box' }, grip);
      sq.dataset.drag = 'move';
      sq.dataset.testid = `marker-${key}-grip`;
      el('path', { d: 'M-0.012,0H0.012M0,-0.012V0.012M-0.012,0l0.004,0.003M-0.012,0l0.004,-0.003M0.012,0l-0.004,0.003M0.012,0l-0.004,-0.003'
        + 'M0,0.012l0.003,-0.004M0,0.012l-0.003,-0.004M0,-0.012l0.003,0.004M0,-0.012l-0.003,0.004', class: 'grip-arrows' }, grip);
      el('title', {}, sq).textContent = `move the ${key} marker`;
    } else {
      body.dataset.drag = 'move';
      el('title', {}, body).textContent = `${key} (${KIND_TEXT[f.kind]}): drag to move`;
    }
    if (oriented(f.kind)) {
      const handle = el('circle', { cx: AXIS + h + 0.012, cy: 0, r: 0.017, class: 'handle' }, grp);
      handle.dataset.testid = `marker-${key}-handle`;
      handle.dataset.drag = 'rotate';
      el('title', {}, handle).textContent = `turn the ${key} frame (v1)`;
    }
    let label = null;
    if (labels) {
      label = el('text', { class: `marker-label${f.kind === 'relative' ? ' relative' : ''}` }, labels);
      label.textContent = key;
      label.dataset.testid = `marker-label-${key}`;
    }
    entries.push({ f, grp, grip, label });
  }
  return { signature, layer: g, labels, entries };
}

// A built marker placed at its frame (hidden while it has none: a relative frame of markers not
// placed yet).
function placeMarker({ f, grp, grip, label }) {
  const m = hasMarker(f) ? state.markers[f.name] : relativeFrame(f, state.markers);
  grp.style.display = m ? '' : 'none';
  if (label) label.style.display = m ? '' : 'none';
  if (!m) return;
  const hasAxes = oriented(f.kind) || f.kind === 'relative';
  const angle = hasAxes ? m.angle || 0 : 0;
  grp.setAttribute('transform', `translate(${P(m.at[0])} ${P(m.at[1])}) rotate(${(angle * 180 / Math.PI).toFixed(3)})`);
  if (grip) grip.setAttribute('transform', `translate(${GRIP[0]} ${GRIP[1]}) rotate(${(-angle * 180 / Math.PI).toFixed(3)})`);
  if (label) {
    // the label sits opposite the axes (away from v1 + v2), so it never covers them; a
    // stroke-start marker's opposite v1 (its grip is beside -v2), and so a relative frame's
    // (opposite its axes lies the label of the frame it sits on)
    const c = Math.cos(angle), sn = Math.sin(angle);
    const dir = f.kind === 'stroke-start' || f.kind === 'relative' ? [-c, -sn] : [-(c - sn), -(sn + c)];
    const n = Math.hypot(dir[0], dir[1]) || 1;
    const ux = dir[0] / n, uy = dir[1] / n;
    const off = f.kind === 'relative' ? 0.075 : 0.06;
    const lx = m.at[0] + off * ux, ly = m.at[1] + off * uy;
    label.setAttribute('x', P(lx));
    label.setAttribute('y', P(-ly + 0.014));
    label.setAttribute('text-anchor', ux > 0.38 ? 'start' : ux < -0.38 ? 'end' : 'middle');
  }
}

// Play: the executed path (dashed beside it where the hand held the point) and, while it plays,
// the point with its grab circle.
export function renderPlayLayer() {
  const g = $('layer-play'); clear(g);
  const p = state.play;
  if (!p || !p.executed.length) return;
  const pos = (x) => [x[0], x[1]];
  const stale = p.status !== 'playing' && JSON.stringify(state.markers) !== JSON.stringify(p.plan ? p.plan.markers : p.markers);
  const path = el('path', { d: pathD(p.executed.map(pos)), class: `exec-path${stale ? ' stale' : ''}` }, g);
  path.dataset.testid = 'exec-path';
  // the samples where the hand held the point, dashed beside the path
  let run = [];
  const flush = () => { if (run.length > 1) el('path', { d: pathD(run), class: 'exec-push' }, g); run = []; };
  p.executed.forEach((x, k) => { if (p.pushed[k]) run.push(pos(x)); else flush(); });
  flush();
  if (p.status !== 'playing') return;
  const at = pos(p.x);
  el('circle', { cx: P(at[0]), cy: P(at[1]), r: 0.024, class: `play-point${p.held ? ' held' : ''}` }, g);
  const grab = el('circle', { cx: P(at[0]), cy: P(at[1]), r: 0.05, class: `play-grab${p.held ? ' held' : ''}` }, g);
  grab.dataset.drag = 'point';
  grab.dataset.testid = 'play-point';
  el('title', {}, grab).textContent = 'grab the point to push it';
}

function legendLine(colour, dash, width) {
  return `<svg viewBox="0 0 28 12"><line x1="1" y1="6" x2="27" y2="6" stroke="${colour}" stroke-width="${width || 2}"${dash ? ` stroke-dasharray="${dash}"` : ''}/></svg>`;
}
function legendEllipse(colour, dash) {
  return `<svg viewBox="0 0 28 12"><ellipse cx="14" cy="6" rx="11" ry="4.5" fill="${colour}" fill-opacity="0.12" stroke="${colour}" stroke-width="1"${dash ? ` stroke-dasharray="${dash}"` : ''}/></svg>`;
}
function renderLegend() {
  const items = [];
  const item = (icon, text, id) => items.push(`<div class="item"${id ? ` data-testid="legend-${id}"` : ''}>${icon}<span>${text}</span></div>`);
  if (state.compare) {
    items.push('<div class="title">comparison</div>');
    for (const e of state.compare.entries) {
      const label = e.key === 'existing' ? 'existing skill' : e.label;
      item(legendLine(e.colour, e.key === 'existing' ? '6 4' : null, 2.4), label + (e.error ? ' (failed)' : ''), e.key);
    }
  } else {
    items.push('<div class="title">legend</div>');
    item(legendLine('var(--learned)'), 'learned demonstration', 'learned');
    item(legendLine('var(--added)'), 'added demonstration', 'added');
    item(legendLine('var(--new)', '5 3'), 'new demonstration', 'new');
    if (state.skill) {
      item(legendLine('#1d2329', null, 2.6), 'reproduction (GMR mean)', 'repro');
      item(legendEllipse('#1f5fa8'), `GMR covariance, 1σ, every ${ELLIPSE_EVERY}th sample`, 'ellipses');
      item(legendEllipse('#7b3fb5', '4 2'), 'product Gaussians (eq. 2), 1σ', 'products');
    }
    if (state.play) {
      item(legendLine('var(--exec)', null, 2.4), 'executed under the LQT controller', 'executed');
      item('<svg viewBox="0 0 28 12"><circle cx="14" cy="6" r="4.5" fill="var(--exec)" stroke="#fff" stroke-width="1.5"/></svg>', 'the point: grab it to push it', 'point');
    }
  }
  item('<svg viewBox="0 0 28 12"><line x1="3" y1="9" x2="25" y2="9" stroke="#c0392b" stroke-width="2"/><line x1="3" y1="9" x2="3" y2="1" stroke="#2e8b57" stroke-width="2"/></svg>',
    'frame axes v1 (red), v2 (green)', 'axes');
  // the same legend is not re-parsed (every answer to a marker's move redraws the workspace)
  const html = items.join('');
  if (html !== legendHtml) { $('legend').innerHTML = html; legendHtml = html; }
}
let legendHtml = null;

export function renderWorkspace(live) {
  renderDemos();
  renderStrokes(live);
  renderReproduction();
  renderMarkers();
  renderPlayLayer();
  renderLegend();
}
