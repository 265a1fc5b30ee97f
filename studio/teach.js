// Teaching: strokes become demonstrations, learn a skill from them, add new ones by a technique
// or compare every technique and the batch re-estimate, undo; the eq. 17 errors of the current
// skill on the page's demonstrations. Each asks the server, then changes the state and redraws;
// a failed request changes nothing but the message.
import { api } from './api.js';
import { $ } from './dom.js';
import { COLOURS, colourOf, renderWorkspace } from './drawing.js';
import { requestReproduction } from './live.js';
import { clearMessage, renderStatus, showError, showInfo } from './messages.js';
import { fmtMs, namesText, optionsFor, renderAll, renderDemoList } from './panel.js';
import { clone, defaults, demonstrationsFile, hasMarker, isSweeping, markersOfDemo, newDemos, skillId, smoothValue,
         state, techniques } from './state.js';

function reportMs(report, elapsed) {
  if (report) {
    if (typeof report.ms === 'number') return report.ms;
    if (typeof report.seconds === 'number') return report.seconds * 1000;
  }
  return elapsed;
}
const newJob = () => Math.random().toString(36).slice(2, 10);

// ------------------------------------------------------------------ evaluation
let evalSeq = 0;
export async function evaluateAll() {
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
export function setSkill(skill, entry, fitReport) {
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
export function undo() {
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

export async function learn() {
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

export async function addNew() {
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

export async function cancelJobs() {
  const jobs = state.jobs.slice();
  for (const job of jobs) {
    try { await api('POST', '/api/cancel', { job }); } catch (e) { showError(e.message); }
  }
}

// Every technique and the batch re-estimate from the same skill, side by side.
export async function compareAll() {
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
// The comparison's skill `key` becomes the skill.
export function useComparedSkill(key) {
  const c = state.compare;
  const e = c && c.entries.find((x) => x.key === key);
  if (!e || !e.skill) return;
  setSkill(e.skill, { op: 'add', method: e.key === 'batch' ? 'batch re-estimate' : `add by ${e.key}`,
    demos: e.key === 'batch' ? c.learnedNames.concat(c.newNames) : c.newNames, ms: e.ms }, null);
}

// ------------------------------------------------------------------ demonstrations
// A stroke ({name, stroke: [[t, x, y]...], task, markers}: the task and markers when it was drawn)
// to the server; its demonstration joins the page's and the markers snap to the answer's (the
// stroke-start and stroke-end frames to the stroke), or the stroke stays, failed, to retry or
// discard. The sweeping task's body carries `object` too, the body every server takes.
export function strokeBody(s) {
  const body = { name: s.name, stroke: s.stroke, samples: defaults().samples, task: s.task, markers: s.markers };
  if (isSweeping(s.task) && s.markers.object) body.object = s.markers.object.at.slice();
  return body;
}
export async function submitStroke(s) {
  s.status = 'pending'; s.message = null;
  if (!state.strokes.includes(s)) state.strokes.push(s);
  renderAll();
  try {
    const r = await api('POST', '/api/demonstration', strokeBody(s));
    state.strokes = state.strokes.filter((x) => x !== s);
    state.demos.push(r.demonstration);
    if (r.markers && JSON.stringify(s.task) === JSON.stringify(state.task)) {
      for (const f of state.task.frames) if (hasMarker(f) && r.markers[f.name]) state.markers[f.name] = clone(r.markers[f.name]);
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
export function retryStroke(name) {
  const s = state.strokes.find((x) => x.name === name);
  if (s) submitStroke(s);
}
export function discardStroke(name) {
  state.strokes = state.strokes.filter((x) => x.name !== name);
  renderAll();
}

export function removeDemo(name) {
  state.demos = state.demos.filter((d) => d.name !== name);
  if (state.compare) state.compare = null;
  renderAll();
  evaluateAll();
}

// The markers to demonstration `name`'s task parameters.
export function showDemo(name) {
  const d = state.demos.find((x) => x.name === name);
  if (!d) return;
  state.markers = markersOfDemo(d);
  renderWorkspace();
  requestReproduction();
}
