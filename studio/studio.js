// tpgmm studio: the page. Plain JavaScript, no framework. The server keeps no state: this page
// holds the demonstrations, the skill (and a stack of earlier skills for undo) and sends what each
// request needs (docs/STUDIO.md). A failed request changes nothing here.
'use strict';

(() => {
  const SVGNS = 'http://www.w3.org/2000/svg';
  const WORLD = { x0: -1.3, x1: 1.3, y0: -0.9, y1: 0.9 };
  const AXIS = 0.13;          // length of a marker's axes v1, v2 (world units)
  const ELLIPSE_EVERY = 10;   // a GMR covariance ellipse at every 10th sample
  // Play: the linear quadratic tracking controller's order (2: acceleration control) and control
  // cost r, the defaults of `tpgmm reproduce --controller lqt`.
  const PLAY_ORDER = 2, PLAY_R = 1e-3;
  // The paper's colours (Fig. 2-7, 17): existing black/cyan, generative green, model addition red,
  // direct update magenta, batch re-estimate blue; further techniques take the rest.
  const COLOURS = { existing: '#1d2329', generative: '#2a9d3a', addition: '#d62728', direct: '#c2189b',
                    batch: '#1f6fc5', stats: '#ee8a12' };
  const SPARE = ['#8c564b', '#17a2b8', '#9c9c1f', '#6c757d', '#6f42c1'];
  const DEFAULT_MARKERS = { start: { at: [-0.8, -0.2], angle: 0.4 }, object: { at: [0.0, 0.25] },
                            dustpan: { at: [0.85, -0.25], angle: 3.0 } };

  const $ = (id) => document.getElementById(id);
  const clone = (v) => (v === undefined ? undefined : JSON.parse(JSON.stringify(v)));

  // ------------------------------------------------------------------ state
  const state = {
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
    play: null,           // the skill executing under the controller (startPlay)
    jobs: [],             // running addition job ids (cancel)
    busy: '',
    message: null,        // {kind: 'error'|'info', text}
    options: {},          // per technique: {option: value}
    inflight: 0,
    highlight: null,
    nameCounter: 0,
  };
  let skillSerial = 0;    // identifies skill objects (errors, reproductions belong to one)
  const skillIds = new WeakMap();
  const skillId = (s) => { if (!s) return 0; if (!skillIds.has(s)) skillIds.set(s, ++skillSerial); return skillIds.get(s); };

  // ------------------------------------------------------------------ server
  class ApiError extends Error {
    constructor(status, message) { super(message); this.status = status; }
  }

  async function api(method, path, body) {
    state.inflight++;
    try {
      let res;
      try {
        res = await fetch(path, {
          method,
          headers: body === undefined ? {} : { 'Content-Type': 'application/json' },
          body: body === undefined ? undefined : (typeof body === 'string' ? body : JSON.stringify(body)),
        });
      } catch (e) {
        throw new ApiError(0, `request to ${path} failed: ${e.message} (is the studio server running?)`);
      }
      const text = await res.text();
      let data = null;
      try { data = text ? JSON.parse(text) : null; } catch (_) { data = null; }
      if (!res.ok) {
        const msg = data && typeof data.error === 'string' ? data.error
          : `${res.status} ${res.statusText}${text ? ': ' + text.slice(0, 300) : ''}`;
        throw new ApiError(res.status, msg);
      }
      if (data === null) throw new ApiError(res.status, `the answer to ${method} ${path} is not JSON`);
      return data;
    } finally {
      state.inflight--;
      renderStatus();
    }
  }

  // ------------------------------------------------------------------ messages
  let infoTimer = null;
  function showMessage(kind, text) {
    state.message = { kind, text };
    clearTimeout(infoTimer);
    if (kind === 'info') infoTimer = setTimeout(() => { if (state.message && state.message.text === text) clearMessage(); }, 8000);
    renderMessage();
  }
  const showError = (text) => showMessage('error', text);
  const showInfo = (text) => showMessage('info', text);
  function clearMessage() { state.message = null; renderMessage(); }
  function renderMessage() {
    const box = $('message');
    if (!state.message) { box.classList.add('hidden'); return; }
    box.classList.remove('hidden');
    box.classList.toggle('info', state.message.kind === 'info');
    box.dataset.kind = state.message.kind;
    $('message-text').textContent = state.message.text;
  }

  // ------------------------------------------------------------------ helpers
  const defaults = () => (state.info && state.info.defaults) || { k: 4, reg: 1e-4, samples: 200, smooth: 1 };
  const techniques = () => (state.info && state.info.techniques) || [];
  function colourOf(key) {
    if (COLOURS[key]) return COLOURS[key];
    const names = techniques().map((t) => t.name).filter((n) => !COLOURS[n]);
    const i = names.indexOf(key);
    return SPARE[(i < 0 ? 0 : i) % SPARE.length];
  }
  function smoothValue() {
    const v = Number($('smooth').value);
    return Number.isInteger(v) && v >= 1 ? v : defaults().smooth;
  }

  function demonstrationsFile(list) {
    const first = list[0];
    return {
      format: 'tpgmm.demonstrations', version: 1,
      dim: first && first.y && first.y[0] ? first.y[0].length : 2,
      frames: first && first.frames ? first.frames.length : 3,
      demos: list.map((d) => d),
    };
  }

  // learned (in the skill's fit), added (by a later operation), new (not in the skill)
  function demoStatus(name, skill = state.skill) {
    if (!skill) return 'new';
    const history = Array.isArray(skill.history) ? skill.history : [];
    for (const op of history) {
      if (Array.isArray(op.demos) && op.demos.includes(name)) return op.op === 'fit' ? 'learned' : 'added';
    }
    const mem = skill.memory && Array.isArray(skill.memory.demos) ? skill.memory.demos : [];
    return mem.some((d) => d.name === name) ? 'learned' : 'new';
  }
  const newDemos = () => state.demos.filter((d) => demoStatus(d.name) === 'new');

  function usedNames() {
    const names = new Set(state.demos.map((d) => d.name));
    for (const s of state.strokes) names.add(s.name);
    const mem = state.skill && state.skill.memory && state.skill.memory.demos;
    if (Array.isArray(mem)) for (const d of mem) names.add(d.name);
    return names;
  }
  function nextName() {
    const used = usedNames();
    let name;
    do { state.nameCounter++; name = 'demo' + String(state.nameCounter).padStart(2, '0'); } while (used.has(name));
    return name;
  }

  // A frame {A, b} (constant, or per sample: the first) as a marker.
  function markerFromFrame(f, oriented) {
    let A = f.A, b = f.b;
    if (Array.isArray(A[0][0])) { A = A[0]; b = b[0]; }
    const m = { at: [b[0], b[1]] };
    if (oriented) m.angle = Math.atan2(A[1][0], A[0][0]);
    return m;
  }
  function markersOfDemo(d) {
    return { start: markerFromFrame(d.frames[0], true), object: markerFromFrame(d.frames[1], false),
             dustpan: markerFromFrame(d.frames[2], true) };
  }

  function fmtError(e) { return e === undefined || e === null ? '—' : e.toFixed(4); }
  function fmtMs(ms) {
    if (ms === undefined || ms === null || !isFinite(ms)) return '';
    return ms < 10 ? `${ms.toFixed(2)} ms` : ms < 1000 ? `${ms.toFixed(0)} ms` : `${(ms / 1000).toFixed(2)} s`;
  }
  function reportMs(report, elapsed) {
    if (report) {
      if (typeof report.ms === 'number') return report.ms;
      if (typeof report.seconds === 'number') return report.seconds * 1000;
    }
    return elapsed;
  }
  function namesText(names) {
    if (!names.length) return '';
    if (names.length <= 3) return names.join(', ');
    return `${names[0]} … ${names[names.length - 1]} (${names.length})`;
  }

  function download(filename, object) {
    const blob = new Blob([JSON.stringify(object, null, 1) + '\n'], { type: 'application/json' });
    const url = URL.createObjectURL(blob);
    const a = document.createElement('a');
    a.href = url; a.download = filename; a.style.display = 'none';
    document.body.appendChild(a); a.click(); a.remove();
    setTimeout(() => URL.revokeObjectURL(url), 10000);
  }

  // ------------------------------------------------------------------ SVG
  const svg = $('workspace');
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
  function clientToWorld(cx, cy) {
    const m = world.getScreenCTM().inverse();
    const p = new DOMPoint(cx, cy).matrixTransform(m);
    return [p.x, p.y];
  }
  function worldToClient(x, y) {
    const p = new DOMPoint(x, y).matrixTransform(world.getScreenCTM());
    return [p.x, p.y];
  }
  // 1-sigma ellipse of a 2x2 covariance
  function ellipse(parent, mu, S, cls, extra) {
    const a = S[0][0], b = S[0][1], c = S[1][1];
    const m = (a + c) / 2, d = Math.sqrt(((a - c) / 2) ** 2 + b * b);
    const l1 = Math.max(m + d, 0), l2 = Math.max(m - d, 0);
    const deg = (0.5 * Math.atan2(2 * b, a - c)) * 180 / Math.PI;
    return el('ellipse', Object.assign({ cx: P(mu[0]), cy: P(mu[1]), rx: P(Math.sqrt(l1)), ry: P(Math.sqrt(l2)),
      transform: `rotate(${deg.toFixed(3)} ${P(mu[0])} ${P(mu[1])})`, class: cls }, extra || {}), parent);
  }

  function renderGrid() {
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

  const statusColour = { learned: 'var(--learned)', added: 'var(--added)', new: 'var(--new)' };

  function renderDemos() {
    const g = $('layer-demos'); clear(g);
    if (!$('show-demos').checked) return;
    for (const d of state.demos) {
      const st = demoStatus(d.name);
      const cls = `demo-path ${st}${state.highlight === d.name ? ' highlight' : ''}`;
      const p = el('path', { d: pathD(d.y), class: cls }, g);
      p.dataset.testid = `demo-path-${d.name}`;
      const o = markerFromFrame(d.frames[1], false).at, s = 0.022;
      el('path', { d: `M${P(o[0])},${P(o[1] + s)}L${P(o[0] - s * 0.87)},${P(o[1] - s / 2)}L${P(o[0] + s * 0.87)},${P(o[1] - s / 2)}Z`,
        class: 'demo-object', stroke: statusColour[st] }, g);
    }
  }

  function renderStrokes(live) {
    const g = $('layer-stroke'); clear(g);
    for (const s of state.strokes) {
      el('path', { d: pathD(s.stroke.map((p) => [p[1], p[2]])), class: s.status === 'failed' ? 'stroke-failed' : 'stroke-pending' }, g);
    }
    if (live && live.length > 1) el('path', { d: pathD(live.map((p) => [p[1], p[2]])), class: 'stroke-live' }, g);
  }

  function renderReproduction() {
    const gr = $('layer-repro'), ge = $('layer-ellipses'), gp = $('layer-products'), gc = $('layer-compare');
    clear(gr); clear(ge); clear(gp); clear(gc);
    const r = state.reproduction;
    const comparing = !!state.compare;
    if (r && r.skillId === skillId(state.skill)) {
      if (!comparing && $('show-products').checked && Array.isArray(r.products)) {
        r.products.forEach((q, i) => {
          const e = ellipse(gp, q.mu, q.sigma, 'product-ellipse', { 'fill-opacity': (0.05 + 0.35 * q.prior).toFixed(3) });
          e.dataset.testid = `product-${i + 1}`;
          el('circle', { cx: P(q.mu[0]), cy: P(q.mu[1]), r: 0.006, class: 'product-centre' }, gp);
        });
      }
      if (!comparing && $('show-ellipses').checked) {
        for (let k = 0; k < r.mean.length; k += ELLIPSE_EVERY) ellipse(ge, r.mean[k], r.sigma[k], 'repro-ellipse');
      }
      const p = el('path', { d: pathD(r.mean), class: comparing ? 'compare-path existing' : 'repro-path' }, gr);
      if (comparing) p.setAttribute('stroke', COLOURS.existing);
      p.dataset.testid = 'repro-path';
    }
    if (comparing) {
      for (const e of state.compare.entries) {
        if (e.key === 'existing' || !e.repro) continue;
        const p = el('path', { d: pathD(e.repro.mean), class: 'compare-path', stroke: e.colour }, gc);
        p.dataset.testid = `compare-path-${e.key}`;
      }
    }
  }

  function renderMarkers() {
    const g = $('layer-markers'); clear(g);
    const labels = document.querySelector('[data-role=marker-labels]');
    if (labels) clear(labels);
    const names = { start: 'start', object: 'object', dustpan: 'dustpan' };
    for (const key of ['object', 'start', 'dustpan']) {
      const m = state.markers[key];
      const angle = key === 'object' ? 0 : m.angle;
      const grp = el('g', { class: `marker marker-${key}`,
        transform: `translate(${P(m.at[0])} ${P(m.at[1])}) rotate(${(angle * 180 / Math.PI).toFixed(3)})` }, g);
      grp.dataset.testid = `marker-${key}`;
      grp.dataset.marker = key;
      // axes v1 (red), v2 (green), each with a small head
      const h = 0.022;
      el('line', { x1: 0, y1: 0, x2: AXIS, y2: 0, class: 'axis-v1' }, grp);
      el('path', { d: `M${AXIS + h},0L${AXIS - 0.002},${h * 0.45}L${AXIS - 0.002},${-h * 0.45}Z`, class: 'axis-v1-head' }, grp);
      el('line', { x1: 0, y1: 0, x2: 0, y2: AXIS * 0.8, class: 'axis-v2' }, grp);
      el('path', { d: `M0,${AXIS * 0.8 + h}L${h * 0.45},${AXIS * 0.8 - 0.002}L${-h * 0.45},${AXIS * 0.8 - 0.002}Z`, class: 'axis-v2-head' }, grp);
      let body;
      if (key === 'start') body = el('circle', { cx: 0, cy: 0, r: 0.032 }, grp);
      else if (key === 'object') body = el('path', { d: 'M0,0.042L-0.037,-0.022L0.037,-0.022Z' }, grp);
      else body = el('rect', { x: -0.03, y: -0.03, width: 0.06, height: 0.06 }, grp);
      body.setAttribute('class', 'marker-body');
      body.dataset.testid = `marker-${key}-body`;
      body.dataset.drag = 'move';
      if (key !== 'object') {
        const handle = el('circle', { cx: AXIS + h + 0.012, cy: 0, r: 0.017, class: 'handle' }, grp);
        handle.dataset.testid = `marker-${key}-handle`;
        handle.dataset.drag = 'rotate';
        el('title', {}, handle).textContent = `turn the ${key} frame (v1)`;
      }
      el('title', {}, body).textContent = key === 'object' ? 'object: drag to move' : `${key}: drag to move`;
      if (labels) {
        // the label sits opposite the axes (away from v1 + v2), so it never covers them
        const bx = -(Math.cos(angle) - Math.sin(angle)), by = -(Math.sin(angle) + Math.cos(angle));
        const n = Math.hypot(bx, by) || 1;
        const ux = bx / n, uy = by / n;
        const lx = m.at[0] + 0.06 * ux, ly = m.at[1] + 0.06 * uy;
        const anchor = ux > 0.38 ? 'start' : ux < -0.38 ? 'end' : 'middle';
        const t = el('text', { x: P(lx), y: P(-ly + 0.014), class: 'marker-label', 'text-anchor': anchor }, labels);
        t.textContent = names[key];
      }
    }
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
    $('legend').innerHTML = items.join('');
  }

  function renderWorkspace(live) {
    renderDemos();
    renderStrokes(live);
    renderReproduction();
    renderMarkers();
    renderPlayLayer();
    renderLegend();
  }

  // ------------------------------------------------------------------ panel
  function button(text, attrs, onclick) {
    const b = document.createElement('button');
    b.type = 'button'; b.textContent = text;
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === 'testid') b.dataset.testid = v; else if (k === 'class') b.className = v; else b.setAttribute(k, v);
    }
    // a symbol (×) is no name for a screen reader: its title is
    if (!/[A-Za-z]/.test(text) && attrs && attrs.title && !attrs['aria-label']) b.setAttribute('aria-label', attrs.title);
    b.addEventListener('click', onclick);
    return b;
  }
  function td(text, cls) {
    const c = document.createElement('td');
    if (text instanceof Node) c.appendChild(text); else c.textContent = text;
    if (cls) c.className = cls;
    return c;
  }

  function renderDemoList() {
    const body = $('demo-list'); body.textContent = '';
    const errs = state.errors && state.errors.skillId === skillId(state.skill) ? state.errors : null;
    for (const d of state.demos) {
      const st = demoStatus(d.name);
      const tr = document.createElement('tr');
      tr.dataset.testid = `demo-row-${d.name}`;
      tr.dataset.status = st;
      const sw = document.createElement('span'); sw.className = 'swatch'; sw.style.background = statusColour[st];
      tr.appendChild(td(sw));
      tr.appendChild(td(button(d.name, { class: 'name-link', title: 'move the markers to this demonstration\'s task parameters', testid: `demo-name-${d.name}` },
        () => { state.markers = markersOfDemo(d); renderWorkspace(); requestReproduction(); })));
      const badge = document.createElement('span'); badge.className = `badge ${st}`; badge.textContent = st;
      badge.dataset.testid = `demo-status-${d.name}`;
      tr.appendChild(td(badge));
      const e = errs ? errs.byName[d.name] : undefined;
      const ec = td(fmtError(e), 'num'); ec.dataset.testid = `demo-error-${d.name}`;
      if (e !== undefined) ec.dataset.value = String(e);
      tr.appendChild(ec);
      tr.appendChild(td(button('×', { class: 'icon', title: `remove ${d.name} from the page`, testid: `demo-remove-${d.name}` }, () => removeDemo(d.name))));
      tr.addEventListener('mouseenter', () => { state.highlight = d.name; renderDemos(); });
      tr.addEventListener('mouseleave', () => { state.highlight = null; renderDemos(); });
      body.appendChild(tr);
    }
    for (const s of state.strokes) {
      const tr = document.createElement('tr');
      tr.dataset.testid = `stroke-row-${s.name}`;
      const sw = document.createElement('span'); sw.className = 'swatch'; sw.style.background = s.status === 'failed' ? 'var(--danger)' : 'var(--new)';
      tr.appendChild(td(sw));
      tr.appendChild(td(s.name));
      const badge = document.createElement('span'); badge.className = `badge ${s.status === 'failed' ? 'failed' : 'new'}`;
      badge.textContent = s.status === 'failed' ? 'stroke failed' : 'sending…';
      if (s.message) badge.title = s.message;
      tr.appendChild(td(badge));
      const c = td(''); c.className = 'num';
      if (s.status === 'failed') c.appendChild(button('retry', { testid: `stroke-retry-${s.name}` }, () => submitStroke(s)));
      tr.appendChild(c);
      tr.appendChild(td(button('×', { class: 'icon', title: 'discard this stroke' }, () => {
        state.strokes = state.strokes.filter((x) => x !== s); renderAll();
      })));
      body.appendChild(tr);
    }
    $('demo-count').textContent = String(state.demos.length);
    $('demo-empty').classList.toggle('hidden', state.demos.length + state.strokes.length > 0);
    $('demo-mean').textContent = errs && state.demos.length
      ? `mean error ${fmtError(errs.mean)} over ${Object.keys(errs.byName).length} demonstrations (smooth ${errs.smooth})` : '';
  }

  function renderLearn() {
    const r = state.fitReport, s = state.skill;
    if (!s) { $('fit-report').textContent = 'No skill yet: draw demonstrations, then learn.'; return; }
    const K = s.model && s.model.priors ? s.model.priors.length : '?';
    const P_ = s.model && s.model.mu ? s.model.mu.length : '?';
    const mem = s.memory || {};
    const parts = [`skill: K = ${K}, ${P_} frames`, `${(mem.demos || []).length} demonstrations remembered`, `N = ${mem.sample_count}`];
    if (s.fit) {
      parts.push(`${s.fit.iterations} EM iterations`);
      if (s.fit.stop) parts.push(s.fit.stop);
      if (typeof s.fit.loglik === 'number') parts.push(`loglik/sample ${s.fit.loglik.toFixed(3)}`);
    }
    if (r && typeof r.ms === 'number') parts.push(fmtMs(r.ms));
    $('fit-report').textContent = parts.join(' · ');
  }

  function renderAdd() {
    const sel = $('method');
    const names = techniques().map((t) => t.name);
    if (sel.options.length !== names.length || [...sel.options].some((o, i) => o.value !== names[i])) {
      const keep = sel.value;
      sel.textContent = '';
      for (const t of techniques()) {
        const o = document.createElement('option'); o.value = t.name;
        o.textContent = t.section && t.section.length <= 8 ? `${t.name} (${t.section})` : t.name;
        if (t.section) o.title = t.section;
        sel.appendChild(o);
      }
      if (names.includes(keep)) sel.value = keep;
      renderOptions();
    }
    const t = techniques().find((x) => x.name === sel.value);
    $('method-summary').textContent = t ? `${t.summary || ''}${t.section && t.section.length > 8 ? ` (${t.section})` : ''}` : '';
    const n = newDemos().length;
    const running = state.jobs.length > 0 || !!state.busy;
    $('add').disabled = !state.skill || n === 0 || running;
    $('add').textContent = n && state.skill ? `Add ${n} new` : 'Add';
    $('add').title = !state.skill ? 'learn a skill first' : n === 0 ? 'draw new demonstrations first' : `add ${namesText(newDemos().map((d) => d.name))}`;
    $('compare').disabled = !state.skill || n === 0 || running;
    $('learn').disabled = running || state.demos.length === 0;
    $('cancel').classList.toggle('hidden', state.jobs.length === 0);
    $('compare-close').classList.toggle('hidden', !state.compare);
    renderCompareTable();
  }

  function renderOptions() {
    const box = $('method-options'); box.textContent = '';
    const t = techniques().find((x) => x.name === $('method').value);
    if (!t) return;
    const store = state.options[t.name] || (state.options[t.name] = {});
    for (const o of t.options || []) {
      const label = document.createElement('label');
      label.title = o.help || '';
      label.append(o.name + ' ');
      let input;
      const current = store[o.name] !== undefined ? store[o.name] : o.default;
      if (typeof o.default === 'boolean') {
        input = document.createElement('input');
        input.type = 'checkbox';
        input.checked = !!current;
        input.addEventListener('change', () => { store[o.name] = input.checked; });
      } else {
        if (Array.isArray(o.choices) && o.choices.length) {
          input = document.createElement('select');
          for (const c of o.choices) { const op = document.createElement('option'); op.value = String(c); op.textContent = String(c); input.appendChild(op); }
        } else {
          input = document.createElement('input');
          input.type = typeof o.default === 'number' ? 'number' : 'text';
          if (typeof o.min === 'number' && Math.abs(o.min) < 1e9) input.min = o.min;
          if (typeof o.max === 'number' && Math.abs(o.max) < 1e9) input.max = o.max;
          if (typeof o.default === 'number') input.step = Number.isInteger(o.default) ? '1' : 'any';
        }
        input.value = String(current);
        const keep = () => {
          store[o.name] = typeof o.default === 'number' && input.value.trim() !== '' ? Number(input.value) : input.value;
        };
        input.addEventListener('input', keep);
        input.addEventListener('change', keep);
      }
      input.dataset.testid = `option-${o.name}`;
      label.appendChild(input);
      box.appendChild(label);
    }
  }
  function optionsFor(name) {
    const t = techniques().find((x) => x.name === name);
    const out = {};
    if (!t) return out;
    const store = state.options[name] || {};
    for (const o of t.options || []) out[o.name] = store[o.name] !== undefined ? store[o.name] : o.default;
    return out;
  }

  function renderHistory() {
    const ol = $('history'); ol.textContent = '';
    state.history.forEach((h, i) => {
      const li = document.createElement('li');
      li.dataset.testid = `history-${i + 1}`;
      const what = document.createElement('span'); what.className = 'what'; what.textContent = h.method;
      li.appendChild(what);
      li.append(` — ${namesText(h.demos)} `);
      const when = document.createElement('span'); when.className = 'when'; when.textContent = fmtMs(h.ms);
      li.appendChild(when);
      ol.appendChild(li);
    });
    if (!state.history.length) {
      const li = document.createElement('li'); li.className = 'small'; li.style.listStyle = 'none';
      li.textContent = 'Nothing learned yet.'; ol.appendChild(li);
    }
    const last = state.history[state.history.length - 1];
    const u = $('undo');
    u.disabled = state.stack.length === 0 || state.jobs.length > 0;
    u.textContent = last && state.stack.length ? `Undo: ${last.method}` : 'Undo last addition';
    u.title = state.stack.length ? 'restore the skill before this change' : 'nothing to undo';
  }

  function renderFiles() {
    $('save-skill').disabled = !state.skill;
    $('save-demos').disabled = state.demos.length === 0;
    const dir = !!(state.info && state.info.dir);
    $('server-files').classList.toggle('hidden', !dir);
    $('server-save-skill').disabled = !state.skill;
    $('server-save-demos').disabled = state.demos.length === 0;
  }

  function renderStatus() {
    const parts = [];
    if (state.busy) parts.push(state.busy);
    $('busy').textContent = parts.join(' ');
    const r = state.reproduction;
    $('repro-ms').textContent = r && typeof r.ms === 'number'
      ? `${r.lqt ? 'control' : 'reproduce'}: ${r.ms.toFixed(2)} ms server, ${r.roundTrip.toFixed(1)} ms round trip` : '';
  }

  function renderAll() {
    renderPlayControls();
    renderWorkspace();
    renderDemoList();
    renderLearn();
    renderAdd();
    renderHistory();
    renderFiles();
    renderStatus();
  }

  // ------------------------------------------------------------------ reproduction (live)
  // At most one request in flight; the latest state wins: a change while one is in flight only
  // marks the state wanted, and the answer's arrival sends the newest state.
  let reproWanted = false, reproInFlight = false, frameRequested = false;
  function requestReproduction() {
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


  // ------------------------------------------------------------------ play: the skill under the controller
  // The server plans (POST /api/control: the GMR and the linear quadratic tracking controller over
  // it, u_k = -K_k x_k + f_k with x_{k+1} = A x_k + B u_k); the page runs that feedback law in
  // closed loop, one control sample per animation frame. A push moves the state; it needs no new
  // plan (the law is optimal from any state). Moved markers change the frames: the page asks for
  // the new plan (at most one request in flight, the latest markers winning) and switches to its
  // gains at the sample it has reached.
  let playSerial = 0, playClockMode = 'frames', playFrame = false;
  let controlWanted = false, controlInFlight = false;
  const playing = () => !!(state.play && state.play.status === 'playing');

  function controlBody(skill, markers, from) {
    const b = { skill, markers, samples: defaults().samples, smooth: smoothValue(), order: PLAY_ORDER, r: PLAY_R };
    if (from) { b.k0 = from.k0; b.x0 = from.x0; }
    return b;
  }
  // The answer's controller becomes the play's (gains from its k0 on) and its reproduction the
  // drawn one.
  function adoptPlan(answer, markers, skill, roundTrip) {
    const p = state.play;
    const l = answer.lqt;
    p.plan = { k0: answer.k0, K: l.K, f: l.f, A: answer.A, B: answer.B, x: l.x, mean: answer.mean,
               order: l.order, r: l.r, markers, ms: answer.ms };
    p.T = answer.t.length;
    p.plans++;
    state.reproduction = Object.assign({}, answer, { markers, skillId: skillId(skill), roundTrip });
  }

  async function startPlay() {
    clearMessage();
    if (!state.skill) { showError('learn a skill before playing it'); return; }
    const skill = state.skill, markers = clone(state.markers);
    const id = ++playSerial;
    state.play = { id, status: 'planning', k: 0, T: defaults().samples, x: null, executed: [], held: false,
                   pushed: [], markers, plan: null, plans: 0, requests: 1 };
    renderPlayControls();
    const t0 = performance.now();
    try {
      const a = await api('POST', '/api/control', controlBody(skill, markers, null));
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

  function stopPlay() {
    const p = state.play;
    if (!p) return;
    if (p.status === 'planning') { state.play = null; } else if (p.status === 'playing') { p.status = 'stopped'; p.held = false; }
    if (gesture && gesture.kind === 'push') gesture = null;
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
  // The hand at world point w: the position part of the state (the grab offset kept), derivatives 0.
  function hold(w) {
    const p = state.play;
    if (!p || p.status !== 'playing') return;
    const x = new Array(p.x.length).fill(0);
    const o = gesture && gesture.offset ? gesture.offset : [0, 0];
    x[0] = clamp(w[0] + o[0], WORLD.x0, WORLD.x1);
    x[1] = clamp(w[1] + o[1], WORLD.y0, WORLD.y1);
    p.x = x;
    p.held = true;
    p.executed[p.k] = x.slice();  // the state at this sample is where the hand put it
    p.pushed[p.k] = true;
    renderPlayLayer(); renderPlayControls();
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

  function renderPlayControls() {
    const b = $('play'), p = state.play;
    const active = !!p && (p.status === 'playing' || p.status === 'planning');
    b.textContent = active ? '■ Stop' : '▶ Play';
    b.classList.toggle('playing', active);
    b.disabled = !state.skill;
    b.title = !state.skill ? 'learn a skill first' : active ? 'stop: the executed path stays drawn'
      : 'execute the skill for the current markers: a point under the linear quadratic tracking controller (stiff where the GMR covariance is small); grab the point to push it, drag a marker while it plays';
    let text = '';
    if (p && p.status === 'planning') text = 'planning…';
    else if (p && p.plan) {
      const what = p.status === 'playing' ? (p.held ? 'held' : 'playing') : p.status;
      text = `${what}: sample ${p.k + 1} of ${p.T} · LQT order ${p.plan.order}, r = ${p.plan.r}`;
      $('play-status').title = `sample ${p.k + 1} of ${p.T} under the linear quadratic tracking controller (order ${p.plan.order}, r = ${p.plan.r}); ${p.plans} plan${p.plans === 1 ? '' : 's'}`;
    }
    $('play-status').textContent = text;
  }

  function renderPlayLayer() {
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

  // ------------------------------------------------------------------ evaluation
  let evalSeq = 0;
  async function evaluateAll() {
    const seq = ++evalSeq;
    const skill = state.skill;
    if (!skill || state.demos.length === 0) { state.errors = null; renderDemoList(); return; }
    const smooth = smoothValue();
    try {
      const r = await api('POST', '/api/evaluate', { skill, demonstrations: demonstrationsFile(state.demos), smooth });
      if (seq !== evalSeq || skill !== state.skill) return;
      const byName = {};
      for (const e of r.errors) byName[e.name] = e.error;
      state.errors = { skillId: skillId(skill), byName, mean: r.mean, smooth };
    } catch (e) {
      if (seq === evalSeq) showError(e.message);
    } finally {
      if (seq === evalSeq) renderDemoList();
    }
  }

  // ------------------------------------------------------------------ skill changes
  function setSkill(skill, entry, fitReport) {
    state.stack.push({ skill: state.skill, fitReport: state.fitReport, history: state.history.slice() });
    state.skill = skill;
    state.fitReport = fitReport || null;
    state.history = state.history.concat([entry]);
    state.compare = null;
    afterSkillChange();
  }
  function afterSkillChange() {
    state.reproduction = null;
    state.play = null;  // the executed path belonged to the skill before
    $('add-status').textContent = '';
    renderAll();
    requestReproduction();
    evaluateAll();
  }
  function undo() {
    if (!state.stack.length || state.jobs.length) return;
    const undone = state.history[state.history.length - 1];
    const prev = state.stack.pop();
    state.skill = prev.skill;
    state.fitReport = prev.fitReport;
    state.history = prev.history;
    state.compare = null;
    afterSkillChange();
    showInfo(`undone: ${undone ? undone.method : 'last change'}; the skill is the one before it`);
  }

  async function learn() {
    clearMessage();
    if (!state.demos.length) { showError('draw at least one demonstration before learning'); return; }
    const kText = $('k').value.trim(), regText = $('reg').value.trim();
    const k = kText === '' ? null : Number(kText);
    const reg = regText === '' ? null : Number(regText);
    const demos = state.demos.slice();
    state.busy = 'learning…'; renderAll();
    const t0 = performance.now();
    try {
      const r = await api('POST', '/api/fit', { demonstrations: demonstrationsFile(demos), k, reg });
      const ms = reportMs(r.report, performance.now() - t0);
      setSkill(r.skill, { op: 'learn', method: `learn K = ${k}, reg = ${reg}`, demos: demos.map((d) => d.name), ms },
        Object.assign({}, r.report, { ms }));
    } catch (e) {
      showError(e.message);
    } finally {
      state.busy = ''; renderAll();
    }
  }

  function newJob() { return Math.random().toString(36).slice(2, 10); }

  async function addNew() {
    clearMessage();
    const method = $('method').value;
    const news = newDemos();
    if (!state.skill) { showError('learn a skill before adding demonstrations'); return; }
    if (!news.length) { showError('no new demonstrations: draw one first'); return; }
    const base = state.skill;
    const job = newJob();
    state.jobs = [job];
    state.busy = `adding ${news.length} by ${method}…`;
    renderAll();
    const t0 = performance.now();
    try {
      const r = await api('POST', '/api/add', { skill: base, demonstrations: demonstrationsFile(news), method,
        options: optionsFor(method), job });
      if (state.skill !== base) { showInfo('the skill changed while the addition ran; its answer was not used'); return; }
      const ms = reportMs(r.report, performance.now() - t0);
      setSkill(r.skill, { op: 'add', method: `add by ${method}`, demos: news.map((d) => d.name), ms }, null);
      $('add-status').dataset.testid = 'add-status';
      $('add-status').textContent = `added ${namesText(news.map((d) => d.name))} by ${method} in ${fmtMs(ms)}`;
    } catch (e) {
      if (e.status === 409) showInfo(e.message); else showError(e.message);
    } finally {
      state.jobs = []; state.busy = ''; renderAll();
    }
  }

  async function cancelJobs() {
    const jobs = state.jobs.slice();
    for (const job of jobs) {
      try { await api('POST', '/api/cancel', { job }); } catch (e) { showError(e.message); }
    }
  }

  // Every technique and the batch re-estimate from the same skill, side by side.
  async function compareAll() {
    clearMessage();
    const base = state.skill;
    const news = newDemos();
    if (!base) { showError('learn a skill before comparing'); return; }
    if (!news.length) { showError('no new demonstrations to add: draw one first'); return; }
    const all = state.demos.slice();
    const entries = [{ key: 'existing', label: 'existing', colour: COLOURS.existing, skill: base, ms: null }];
    for (const t of techniques()) entries.push({ key: t.name, label: t.name, colour: colourOf(t.name), job: newJob() });
    entries.push({ key: 'batch', label: 'batch', colour: COLOURS.batch });
    state.jobs = entries.filter((e) => e.job).map((e) => e.job);
    state.busy = `comparing ${entries.length - 2} techniques and batch…`;
    state.compare = null;
    renderAll();
    const newFile = demonstrationsFile(news), allFile = demonstrationsFile(all);
    await Promise.all(entries.map(async (e) => {
      if (e.key === 'existing') return;
      const t0 = performance.now();
      try {
        const r = e.key === 'batch'
          ? await api('POST', '/api/batch', { skill: base, demonstrations: allFile })
          : await api('POST', '/api/add', { skill: base, demonstrations: newFile, method: e.key, options: optionsFor(e.key), job: e.job });
        e.skill = r.skill; e.report = r.report; e.ms = reportMs(r.report, performance.now() - t0);
      } catch (err) {
        e.error = err.message; e.status = err.status;
      }
    }));
    state.jobs = [];
    if (state.skill !== base) { state.busy = ''; renderAll(); showInfo('the skill changed while comparing; the comparison was dropped'); return; }
    state.busy = 'evaluating…'; renderStatus();
    const smooth = smoothValue();
    await Promise.all(entries.map(async (e) => {
      if (!e.skill) return;
      try {
        const r = await api('POST', '/api/evaluate', { skill: e.skill, demonstrations: allFile, smooth });
        e.errors = {}; for (const x of r.errors) e.errors[x.name] = x.error;
      } catch (err) { e.error = err.message; }
    }));
    state.busy = '';
    const failed = entries.filter((e) => e.error);
    if (failed.length) {
      const cancelled = failed.every((e) => e.status === 409);
      (cancelled ? showInfo : showError)(failed.map((e) => `${e.label}: ${e.error}`).join('\n'));
    }
    state.compare = { baseId: skillId(base), newNames: news.map((d) => d.name), learnedNames: all.filter((d) => !news.includes(d)).map((d) => d.name), entries, smooth };
    renderAll();
    requestReproduction();
  }

  function renderCompareTable() {
    const box = $('compare-result'), table = $('compare-table');
    const c = state.compare;
    box.classList.toggle('hidden', !c);
    table.textContent = '';
    if (!c) return;
    const cols = c.entries;
    const thead = document.createElement('thead');
    const hr = document.createElement('tr');
    hr.appendChild(Object.assign(document.createElement('th'), { textContent: 'demo' }));
    for (const e of cols) {
      const th = document.createElement('th');
      th.textContent = e.label; th.style.color = e.colour; th.dataset.testid = `cmp-col-${e.key}`;
      if (e.error) th.title = e.error;
      hr.appendChild(th);
    }
    thead.appendChild(hr); table.appendChild(thead);
    const tbody = document.createElement('tbody');
    const group = (text) => {
      const tr = document.createElement('tr'); tr.className = 'group';
      const cell = td(text); cell.colSpan = cols.length + 1; tr.appendChild(cell); tbody.appendChild(tr);
    };
    const valueRow = (label, values, cls, testid) => {
      const tr = document.createElement('tr'); if (cls) tr.className = cls;
      tr.appendChild(td(label));
      const finite = values.filter((v) => typeof v === 'number');
      const best = finite.length ? Math.min(...finite) : null;
      values.forEach((v, i) => {
        const cell = td(typeof v === 'number' ? v.toFixed(4) : (cols[i].error ? 'failed' : '—'));
        if (typeof v === 'number' && v === best && finite.length > 1) cell.classList.add('best');
        if (testid) { cell.dataset.testid = `${testid}-${cols[i].key}`; if (typeof v === 'number') cell.dataset.value = String(v); }
        if (cols[i].error) cell.title = cols[i].error;
        tr.appendChild(cell);
      });
      tbody.appendChild(tr);
    };
    const mean = (names, e) => {
      if (!e.errors) return null;
      const v = names.map((n) => e.errors[n]).filter((x) => typeof x === 'number');
      return v.length ? v.reduce((a, b) => a + b, 0) / v.length : null;
    };
    const section = (title, names, key) => {
      if (!names.length) return;
      group(title);
      for (const n of names) valueRow(n, cols.map((e) => (e.errors ? e.errors[n] : null)), null, `cmp-${n}`);
      valueRow('mean', cols.map((e) => mean(names, e)), 'mean', `cmp-mean-${key}`);
    };
    section('learned demonstrations', c.learnedNames, 'learned');
    section('added demonstrations', c.newNames, 'added');
    const foot = document.createElement('tr'); foot.className = 'foot';
    foot.appendChild(td('time'));
    for (const e of cols) foot.appendChild(td(e.key === 'existing' ? '' : e.error ? 'failed' : fmtMs(e.ms)));
    tbody.appendChild(foot);
    const keep = document.createElement('tr'); keep.className = 'foot';
    keep.appendChild(td(''));
    for (const e of cols) {
      if (e.key === 'existing' || !e.skill) { keep.appendChild(td('')); continue; }
      keep.appendChild(td(button('use', { testid: `cmp-use-${e.key}`, 'aria-label': `use the ${e.key} skill`, title: `keep the skill ${e.key === 'batch' ? 're-estimated in batch' : 'added by ' + e.key}` }, () => {
        setSkill(e.skill, { op: 'add', method: e.key === 'batch' ? 'batch re-estimate' : `add by ${e.key}`,
          demos: e.key === 'batch' ? c.learnedNames.concat(c.newNames) : c.newNames, ms: e.ms }, null);
      })));
    }
    tbody.appendChild(keep);
    table.appendChild(tbody);
  }

  // ------------------------------------------------------------------ demonstrations
  async function submitStroke(s) {
    s.status = 'pending'; s.message = null;
    if (!state.strokes.includes(s)) state.strokes.push(s);
    renderAll();
    try {
      const r = await api('POST', '/api/demonstration', { name: s.name, stroke: s.stroke, object: s.object, samples: defaults().samples });
      state.strokes = state.strokes.filter((x) => x !== s);
      state.demos.push(r.demonstration);
      if (r.markers) {
        // snap start and dustpan to the frames the stroke was given
        if (r.markers.start) state.markers.start = clone(r.markers.start);
        if (r.markers.dustpan) state.markers.dustpan = clone(r.markers.dustpan);
        if (r.markers.object) state.markers.object = clone(r.markers.object);
      }
      state.compare = null;
      renderAll();
      requestReproduction();
      evaluateAll();
    } catch (e) {
      s.status = 'failed'; s.message = e.message;
      showError(e.message);
      renderAll();
    }
  }

  function removeDemo(name) {
    state.demos = state.demos.filter((d) => d.name !== name);
    if (state.compare) state.compare = null;
    renderAll();
    evaluateAll();
  }

  // ------------------------------------------------------------------ pointer: drag markers, draw strokes
  let gesture = null;
  function pointInWorld(e) { return clientToWorld(e.clientX, e.clientY); }
  svg.addEventListener('pointerdown', (e) => {
    if (e.button !== 0 || gesture) return;
    const target = e.target.closest ? e.target : null;
    const drag = target && target.dataset ? target.dataset.drag : null;
    const markerEl = target && target.closest('[data-marker]');
    const p = pointInWorld(e);
    if (drag === 'point' && playing()) {
      const pl = state.play;
      gesture = { kind: 'push', offset: [pl.x[0] - p[0], pl.x[1] - p[1]], el: target };
      hold(p);
    } else if (drag && markerEl && !e.shiftKey) {
      const key = markerEl.dataset.marker;
      const m = state.markers[key];
      gesture = { kind: drag, key, offset: [m.at[0] - p[0], m.at[1] - p[1]], el: markerEl };
      markerEl.classList.add('dragging');
    } else if (playing()) {
      return;  // no strokes while the skill plays (a press off the point is not a push)
    } else {
      // a stroke's times are its events' own (timeStamp: when the input happened, not when this
      // handler ran), in whole milliseconds from the press
      gesture = { kind: 'stroke', t0: e.timeStamp, points: [[0, p[0], p[1]]] };
    }
    svg.setPointerCapture(e.pointerId);
    e.preventDefault();
  });
  svg.addEventListener('pointermove', (e) => {
    if (!gesture) return;
    const events = typeof e.getCoalescedEvents === 'function' && gesture.kind === 'stroke' ? e.getCoalescedEvents() : [];
    const list = events.length ? events : [e];
    if (gesture.kind === 'stroke') {
      // Every position the pointer reported (the coalesced events of one frame too), each at its
      // own event's time. Whole milliseconds: the browser reports event times to 0.1 ms with a
      // random jitter (reduced time precision), which rounding removes, so a stroke's times are
      // its input's whatever the load of the machine. A later event in the same millisecond
      // replaces the one before (not the press: the stroke starts where it was pressed).
      for (const ev of list) {
        const p = pointInWorld(ev);
        const t = Math.round(ev.timeStamp - gesture.t0);
        const pts = gesture.points, last = pts[pts.length - 1];
        if (t <= last[0]) { if (pts.length > 1) { last[1] = p[0]; last[2] = p[1]; } continue; }
        pts.push([t, p[0], p[1]]);
      }
      renderStrokes(gesture.points);
      return;
    }
    const p = pointInWorld(e);
    if (gesture.kind === 'push') { hold(p); return; }
    const m = state.markers[gesture.key];
    if (gesture.kind === 'move') {
      m.at = [clamp(p[0] + gesture.offset[0], WORLD.x0, WORLD.x1), clamp(p[1] + gesture.offset[1], WORLD.y0, WORLD.y1)];
    } else {
      m.angle = Math.atan2(p[1] - m.at[1], p[0] - m.at[0]);
    }
    renderMarkers();
    requestReproduction();
  });
  function endGesture(e, cancelled) {
    if (!gesture) return;
    const g = gesture; gesture = null;
    try { svg.releasePointerCapture(e.pointerId); } catch (_) { /* already released */ }
    if (g.kind === 'push') {
      if (state.play) state.play.held = false;
      renderPlayLayer(); renderPlayControls();
      return;
    }
    if (g.kind !== 'stroke') {
      g.el.classList.remove('dragging');
      renderMarkers();
      requestReproduction();
      return;
    }
    renderStrokes(null);
    if (cancelled) return;
    const pts = g.points;
    let length = 0;
    for (let i = 1; i < pts.length; i++) length += Math.hypot(pts[i][1] - pts[i - 1][1], pts[i][2] - pts[i - 1][2]);
    if (pts.length < 4 || length < 0.02) {
      showInfo('too short for a demonstration: press, drag from the start through the object to the dustpan, then release');
      return;
    }
    const stroke = pts.map((q) => [q[0], q[1], q[2]]);
    clearMessage();
    submitStroke({ name: nextName(), stroke, object: state.markers.object.at.slice(), status: 'pending' });
  }
  svg.addEventListener('pointerup', (e) => endGesture(e, false));
  svg.addEventListener('pointercancel', (e) => endGesture(e, true));
  const clamp = (v, a, b) => Math.min(b, Math.max(a, v));

  // ------------------------------------------------------------------ files
  function openObject(obj, source) {
    if (!obj || typeof obj !== 'object') { showError(`${source}: not a JSON object`); return; }
    if (obj.format === 'tpgmm.demonstrations') {
      if (!Array.isArray(obj.demos)) { showError(`${source}: no 'demos' list`); return; }
      if (state.demos.length && !confirm(`Replace the ${state.demos.length} demonstrations on the page by the ${obj.demos.length} of ${source}?`)) return;
      state.demos = obj.demos.slice();
      state.strokes = [];
      state.compare = null;
      const last = state.demos[state.demos.length - 1];
      if (last && Array.isArray(last.frames) && last.frames.length === 3) {
        try { state.markers = markersOfDemo(last); } catch (_) { /* markers stay */ }
      }
      renderAll(); requestReproduction(); evaluateAll();
      showInfo(`opened ${obj.demos.length} demonstrations from ${source}`);
    } else if (obj.format === 'tpgmm.skill') {
      const mem = obj.memory && Array.isArray(obj.memory.demos) ? obj.memory.demos.map((d) => d.name) : [];
      setSkill(obj, { op: 'open', method: `open ${source}`, demos: mem, ms: null }, null);
      showInfo(`opened the skill ${source}`);
    } else {
      showError(`${source}: not a tpgmm.demonstrations or tpgmm.skill file (format ${JSON.stringify(obj.format)})`);
    }
  }
  async function openLocalFile(file) {
    let obj;
    try { obj = JSON.parse(await file.text()); } catch (e) { showError(`${file.name}: not JSON (${e.message})`); return; }
    openObject(obj, file.name);
  }
  async function refreshServerFiles() {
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
  async function saveToServer(kind) {
    clearMessage();
    const object = kind === 'skill' ? state.skill : demonstrationsFile(state.demos);
    if (!object || (kind !== 'skill' && !state.demos.length)) { showError(`nothing to save: no ${kind === 'skill' ? 'skill' : 'demonstrations'}`); return; }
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

  // ------------------------------------------------------------------ wiring
  $('message-close').addEventListener('click', clearMessage);
  $('play').addEventListener('click', () => { if (playing() || (state.play && state.play.status === 'planning')) stopPlay(); else startPlay(); });
  $('learn').addEventListener('click', learn);
  $('add').addEventListener('click', addNew);
  $('cancel').addEventListener('click', cancelJobs);
  $('compare').addEventListener('click', compareAll);
  $('compare-close').addEventListener('click', () => { state.compare = null; renderAll(); });
  $('undo').addEventListener('click', undo);
  $('method').addEventListener('change', () => { renderOptions(); renderAdd(); });
  for (const id of ['show-demos', 'show-ellipses', 'show-products']) $(id).addEventListener('change', () => renderWorkspace());
  $('smooth').addEventListener('change', () => { requestReproduction(); evaluateAll(); });
  $('save-demos').addEventListener('click', () => {
    if (!state.demos.length) { showError('no demonstrations to save'); return; }
    download('demonstrations.json', demonstrationsFile(state.demos));
  });
  $('save-skill').addEventListener('click', () => {
    if (!state.skill) { showError('no skill to save: learn one first'); return; }
    download('skill.json', state.skill);
  });
  $('open').addEventListener('click', () => $('open-file').click());
  $('open-file').addEventListener('change', async (e) => {
    const files = [...e.target.files];
    e.target.value = '';
    for (const f of files) await openLocalFile(f);
  });
  $('server-refresh').addEventListener('click', refreshServerFiles);
  $('server-save-skill').addEventListener('click', () => saveToServer('skill'));
  $('server-save-demos').addEventListener('click', () => saveToServer('demos'));
  document.addEventListener('keydown', (e) => {
    if ((e.ctrlKey || e.metaKey) && e.key === 'z' && !/^(INPUT|SELECT|TEXTAREA)$/.test(document.activeElement.tagName)) { e.preventDefault(); undo(); }
  });

  // Read-only view for tests and for the console: a deep copy of the page's state.
  function snapshot() {
    const errs = state.errors && state.errors.skillId === skillId(state.skill) ? state.errors : null;
    const r = state.reproduction && state.reproduction.skillId === skillId(state.skill) ? state.reproduction : null;
    return clone({
      info: state.info,
      markers: state.markers,
      demos: state.demos.map((d) => Object.assign({}, d, { status: demoStatus(d.name), error: errs ? errs.byName[d.name] : null })),
      strokes: state.strokes.map((s) => ({ name: s.name, status: s.status, message: s.message, points: s.stroke.length })),
      skill: state.skill,
      history: state.history,
      undoDepth: state.stack.length,
      reproduction: r ? { markers: r.markers, t: r.t, mean: r.mean, sigma: r.sigma, products: r.products, ms: r.ms, roundTrip: r.roundTrip } : null,
      meanError: errs ? errs.mean : null,
      compare: state.compare ? {
        newNames: state.compare.newNames, learnedNames: state.compare.learnedNames,
        entries: state.compare.entries.map((e) => ({ key: e.key, error: e.error || null, errors: e.errors || null, ms: e.ms,
          skill: e.skill || null, reproduction: e.repro ? { markers: e.repro.markers, mean: e.repro.mean } : null })),
      } : null,
      jobs: state.jobs,
      busy: state.busy,
      message: state.message ? { kind: state.message.kind, text: state.message.text } : null,
      play: state.play ? {
        status: state.play.status, k: state.play.k, T: state.play.T, x: state.play.x, held: state.play.held,
        executed: state.play.executed, pushed: state.play.pushed, markers: state.play.markers,
        plans: state.play.plans, requests: state.play.requests,
        plan: state.play.plan ? { k0: state.play.plan.k0, markers: state.play.plan.markers, x: state.play.plan.x,
          mean: state.play.plan.mean, order: state.play.plan.order, r: state.play.plan.r, ms: state.play.plan.ms } : null,
      } : null,
      idle: state.inflight === 0 && !reproWanted && !reproInFlight && !frameRequested && !gesture &&
        !controlWanted && !controlInFlight && !(state.play && state.play.status === 'planning'),
    });
  }
  Object.defineProperty(window, 'studioState', { get: snapshot, configurable: false, enumerable: true });
  Object.defineProperty(window, 'studioView', {
    value: Object.freeze({
      worldToClient: (x, y) => worldToClient(x, y),
      clientToWorld: (x, y) => clientToWorld(x, y),
      // Play's clock: 'frames' (one control sample per animation frame, the default) or
      // 'manual' (samples advance only by playStep(n), which returns the sample reached): a test
      // or a console steps the loop by sample count, whatever the machine's speed.
      playClock: (mode) => { playClockMode = mode === 'manual' ? 'manual' : 'frames'; scheduleStep(); return playClockMode; },
      playStep: (n) => { for (let i = 0; i < (n || 1) && stepPlay(); i++) { /* one sample */ } renderPlayLayer(); renderPlayControls(); return state.play ? state.play.k : -1; },
    }),
    configurable: false, enumerable: true, writable: false,
  });

  // ------------------------------------------------------------------ start
  async function start() {
    renderGrid();
    renderAll();
    try {
      state.info = await api('GET', '/api/info');
    } catch (e) {
      $('server-info').textContent = 'no server';
      showError(e.message);
      return;
    }
    const d = defaults();
    $('k').value = String(d.k);
    $('reg').value = String(d.reg);
    $('smooth').value = String(d.smooth);
    if (state.info.limits && state.info.limits.k_max) $('k').title = `K: 1 … (at most ${state.info.limits.k_max}, and at most the samples)`;
    $('server-info').textContent = `${state.info.tool || 'tpgmm'} ${state.info.version || ''} · ${location.host}${state.info.dir ? ' · --dir' : ''}`;
    renderAll();
    refreshServerFiles();
  }
  start();
})();
