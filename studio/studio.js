// tpgmm studio: the page's entry (index.html loads it as a module; docs/STUDIO.md lists the
// modules). It ties every control to what it does, offers the read-only view for tests and the
// console (window.studioState, window.studioView) and starts the page: /api/info first, which
// names the techniques and the defaults.
import { api } from './api.js';
import { $ } from './dom.js';
import { clientToWorld, renderGrid, renderWorkspace, worldToClient } from './drawing.js';
import { downloadDemos, downloadSkill, openLocalFile, refreshServerFiles, saveToServer } from './files.js';
import { liveIdle, requestReproduction } from './live.js';
import { clearMessage, showError } from './messages.js';
import { renderAdd, renderAll, renderOptions } from './panel.js';
import { playClock, playStep, startPlay, stopPlay } from './play.js';
import { endPush, gestureActive, listenToThePointer } from './pointer.js';
import { clone, defaults, demoStatus, playing, skillId, state, taskFixed } from './state.js';
import { listenToTheTaskPanel } from './task.js';
import { viewerIdle, viewerToClient } from './viewer.js';
import { addNew, cancelJobs, compareAll, discardStroke, evaluateAll, learn, removeDemo, retryStroke,
         showDemo, undo, useComparedSkill } from './teach.js';

// ------------------------------------------------------------------ wiring
listenToThePointer();
listenToTheTaskPanel(renderAll);
$('message-close').addEventListener('click', clearMessage);
$('play').addEventListener('click', () => {
  if (playing() || (state.play && state.play.status === 'planning')) { stopPlay(); endPush(); } else startPlay();
});
$('learn').addEventListener('click', learn);
$('add').addEventListener('click', addNew);
$('cancel').addEventListener('click', cancelJobs);
$('compare').addEventListener('click', compareAll);
$('compare-close').addEventListener('click', () => { state.compare = null; renderAll(); });
$('undo').addEventListener('click', undo);
$('method').addEventListener('change', () => { renderOptions(); renderAdd(); });
for (const id of ['show-demos', 'show-ellipses', 'show-products']) $(id).addEventListener('change', () => renderWorkspace());
$('smooth').addEventListener('change', () => { requestReproduction(); evaluateAll(); });
$('save-demos').addEventListener('click', downloadDemos);
$('save-skill').addEventListener('click', downloadSkill);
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
  if ((e.ctrlKey || e.metaKey) && e.key === 'z' && !/^(INPUT|SELECT|TEXTAREA)$/.test(document.activeElement.tagName)) {
    // undo is the teaching state's, hidden under the viewer: not while viewing
    if (state.viewer) return;
    e.preventDefault(); undo();
  }
});
// The side panel's rows (panel.js) name their action and what it applies to.
const rowActions = { 'show-demo': showDemo, 'remove-demo': removeDemo, 'retry-stroke': retryStroke,
                     'discard-stroke': discardStroke, 'use-skill': useComparedSkill };
for (const id of ['demo-list', 'compare-table']) {
  $(id).addEventListener('click', (e) => {
    const b = e.target.closest('button[data-action]');
    if (b && rowActions[b.dataset.action]) rowActions[b.dataset.action](b.dataset.key);
  });
}

// ------------------------------------------------------------------ the view for tests and the console
// A deep copy of the page's state.
function snapshot() {
  const errs = state.errors && state.errors.skillId === skillId(state.skill) ? state.errors : null;
  const r = state.reproduction && state.reproduction.skillId === skillId(state.skill) ? state.reproduction : null;
  return clone({
    info: state.info,
    task: state.task,
    taskFixed: taskFixed(),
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
    viewer: state.viewer ? {
      sources: state.viewer.sources, space: state.viewer.parts.name, parts: state.viewer.parts, plane: state.viewer.plane,
      situations: state.viewer.situations.map((x) => x.name), selected: state.viewer.selected, frames: state.viewer.frames,
      frameNames: state.viewer.frameNames, moved: state.viewer.moved, triads: state.viewer.triads, showEllipses: state.viewer.showEllipses, map: state.viewer.map,
      demos: (state.viewer.demos || []).map((d) => d.name), skill: !!state.viewer.skill,
      reproduction: state.viewer.reproduction ? { situation: state.viewer.reproduction.situation, frames: state.viewer.reproduction.frames,
        t: state.viewer.reproduction.t, mean: state.viewer.reproduction.mean, sigma: state.viewer.reproduction.sigma, geometry: state.viewer.reproduction.geometry,
        space: state.viewer.reproduction.space, skill_key: state.viewer.reproduction.skill_key,
        lqt: state.viewer.reproduction.lqt || null } : null,
      controller: state.viewer.controller,
    } : null,
    idle: state.inflight === 0 && liveIdle() && !gestureActive() && !(state.play && state.play.status === 'planning') && viewerIdle(),
  });
}
Object.defineProperty(window, 'studioState', { get: snapshot, configurable: false, enumerable: true });
Object.defineProperty(window, 'studioView', {
  value: Object.freeze({ worldToClient, clientToWorld, playClock, playStep, viewerToClient }),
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
