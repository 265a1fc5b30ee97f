// The side panel, drawn from the state: the demonstrations with their errors, the fit report, the
// Play card, the techniques of the server's registry with a form for each one's options, the
// comparison table, the history and the file buttons (the task card: task.js). It only shows: a row's button names its
// action (data-action, data-key) and the wiring in studio.js does it. renderAll redraws the page.
import { $, button, td } from './dom.js';
import { renderDemos, renderWorkspace, statusColour } from './drawing.js';
import { renderStatus } from './messages.js';
import { demoStatus, filesToSave, newDemos, skillId, state, techniques } from './state.js';
import { renderTask } from './task.js';

export function fmtError(e) { return e === undefined || e === null ? '—' : e.toFixed(4); }
export function fmtMs(ms) {
  if (ms === undefined || ms === null || !isFinite(ms)) return '';
  return ms < 10 ? `${ms.toFixed(2)} ms` : ms < 1000 ? `${ms.toFixed(0)} ms` : `${(ms / 1000).toFixed(2)} s`;
}
export function namesText(names) {
  if (!names.length) return '';
  if (names.length <= 3) return names.join(', ');
  return `${names[0]} … ${names[names.length - 1]} (${names.length})`;
}

export function renderDemoList() {
  const body = $('demo-list'); body.textContent = '';
  const errs = state.errors && state.errors.skillId === skillId(state.skill) ? state.errors : null;
  for (const d of state.demos) {
    const st = demoStatus(d.name);
    const tr = document.createElement('tr');
    tr.dataset.testid = `demo-row-${d.name}`;
    tr.dataset.status = st;
    const sw = document.createElement('span'); sw.className = 'swatch'; sw.style.background = statusColour[st];
    tr.appendChild(td(sw));
    tr.appendChild(td(button(d.name, { class: 'name-link', title: 'move the markers to this demonstration\'s task parameters', testid: `demo-name-${d.name}`,
      action: 'show-demo', key: d.name })));
    const badge = document.createElement('span'); badge.className = `badge ${st}`; badge.textContent = st;
    badge.dataset.testid = `demo-status-${d.name}`;
    tr.appendChild(td(badge));
    const e = errs ? errs.byName[d.name] : undefined;
    const ec = td(fmtError(e), 'num'); ec.dataset.testid = `demo-error-${d.name}`;
    if (e !== undefined) ec.dataset.value = String(e);
    tr.appendChild(ec);
    tr.appendChild(td(button('×', { class: 'icon', title: `remove ${d.name} from the page`, testid: `demo-remove-${d.name}`,
      action: 'remove-demo', key: d.name })));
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
    if (s.status === 'failed') c.appendChild(button('retry', { testid: `stroke-retry-${s.name}`, action: 'retry-stroke', key: s.name }));
    tr.appendChild(c);
    tr.appendChild(td(button('×', { class: 'icon', title: 'discard this stroke', action: 'discard-stroke', key: s.name })));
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

export function renderPlayControls() {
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

export function renderAdd() {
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

// The chosen technique's options as a form, from the registry's description of each (/api/info:
// name, default, help, choices, min, max); what is typed is kept per technique in state.options.
export function renderOptions() {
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
// The options to send for technique `name`: what the form holds, else the registry's defaults.
export function optionsFor(name) {
  const t = techniques().find((x) => x.name === name);
  const out = {};
  if (!t) return out;
  const store = state.options[name] || {};
  for (const o of t.options || []) out[o.name] = store[o.name] !== undefined ? store[o.name] : o.default;
  return out;
}

// Every technique and the batch re-estimate side by side: eq. 17 of each on each demonstration,
// the learned and the added ones apart, the lowest per row in bold; a 'use' button under each.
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
    keep.appendChild(td(button('use', { testid: `cmp-use-${e.key}`, 'aria-label': `use the ${e.key} skill`,
      title: `keep the skill ${e.key === 'batch' ? 're-estimated in batch' : 'added by ' + e.key}`, action: 'use-skill', key: e.key })));
  }
  tbody.appendChild(keep);
  table.appendChild(tbody);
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

// Save writes what is shown: in view mode the viewer's files (filesToSave), so a button is
// disabled, with the reason as its title, when the viewer holds no file of its kind.
export function renderFiles() {
  const f = filesToSave();
  const why = (has, what) => (has ? '' : f.viewing ? `the viewer holds no ${what}` : `no ${what} yet`);
  const dir = !!(state.info && state.info.dir);
  $('server-files').classList.toggle('hidden', !dir);
  for (const [id, has, what] of [['save-skill', !!f.skill, 'skill'], ['server-save-skill', !!f.skill, 'skill'],
                                 ['save-demos', !!f.demos, 'demonstrations'], ['server-save-demos', !!f.demos, 'demonstrations']]) {
    $(id).disabled = !has;
    $(id).title = why(has, what);
  }
}

export function renderAll() {
  renderTask();
  renderPlayControls();
  renderWorkspace();
  renderDemoList();
  renderLearn();
  renderAdd();
  renderHistory();
  renderFiles();
  renderStatus();
}
