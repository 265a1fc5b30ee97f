// The pointer on the workspace (mouse, pen or touch: pointer events, the primary pointer only): a
// press on a marker's body moves it, on its round handle turns it, on the playing point pushes the
// point (play.js holds it); anywhere else (or with Shift) it draws a stroke, which becomes a
// demonstration when released (teach.js). A stroke-start marker's body is where strokes start: a
// press on it draws, and the marker moves by its own move grip (the four-arrow square beside it;
// while the skill plays, when there are no strokes, its body moves it too). One gesture at a
// time, the pointer captured until it ends.
import { clampToWorld, clientToWorld, renderMarkers, renderPlayLayer, renderStrokes, svg } from './drawing.js';
import { requestReproduction } from './live.js';
import { clearMessage, showInfo } from './messages.js';
import { renderPlayControls } from './panel.js';
import { hold } from './play.js';
import { clone, nextName, playing, state } from './state.js';
import { submitStroke } from './teach.js';

let gesture = null;  // {kind: 'move'|'rotate'|'push'|'stroke', ...} while the pointer is down
export const gestureActive = () => !!gesture;
// Play stopped: a push under way ends with it.
export function endPush() { if (gesture && gesture.kind === 'push') gesture = null; }

function pointInWorld(e) { return clientToWorld(e.clientX, e.clientY); }

function onPointerDown(e) {
  // the primary button of a mouse, a pen's tip, a finger (button 0 for each); a second finger is
  // not a second gesture
  if (!e.isPrimary || e.button !== 0 || gesture) return;
  if (state.viewer) return;  // the viewer's own (viewer.js): nothing is drawn or moved here
  const target = e.target.closest ? e.target : null;
  const drag = target && target.dataset ? target.dataset.drag : null;
  const markerEl = target && target.closest('[data-marker]');
  const p = pointInWorld(e);
  // a stroke-start marker's body draws (the stroke starts there), except while the skill plays
  const draws = drag === 'body-draws' && !playing();
  if (drag === 'point' && playing()) {
    const pl = state.play;
    gesture = { kind: 'push', offset: [pl.x[0] - p[0], pl.x[1] - p[1]], el: target };
    hold(p, gesture.offset);
  } else if (drag && drag !== 'point' && markerEl && !e.shiftKey && !draws) {
    const key = markerEl.dataset.marker;
    const m = state.markers[key];
    if (!m) return;
    gesture = { kind: drag === 'rotate' ? 'rotate' : 'move', key, offset: [m.at[0] - p[0], m.at[1] - p[1]], el: markerEl };
    markerEl.classList.add('dragging');
  } else if (playing()) {
    return;  // no strokes while the skill plays (a press off the point is not a push)
  } else {
    // a stroke's times are its events' own (timeStamp: when the input happened, not when this
    // handler ran), in whole milliseconds from the press
    gesture = { kind: 'stroke', t0: e.timeStamp, points: [[0, p[0], p[1]]] };
  }
  gesture.pointerId = e.pointerId;
  svg.setPointerCapture(e.pointerId);
  e.preventDefault();
}

function onPointerMove(e) {
  if (!gesture || e.pointerId !== gesture.pointerId) return;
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
  if (gesture.kind === 'push') { hold(p, gesture.offset); return; }
  const m = state.markers[gesture.key];
  if (gesture.kind === 'move') {
    m.at = clampToWorld(p[0] + gesture.offset[0], p[1] + gesture.offset[1]);
  } else {
    m.angle = Math.atan2(p[1] - m.at[1], p[0] - m.at[0]);
  }
  renderMarkers();
  requestReproduction();
}

function endGesture(e, cancelled) {
  if (!gesture || e.pointerId !== gesture.pointerId) return;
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
    showInfo('too short for a demonstration: press where the motion starts, drag along it, then release');
    return;
  }
  const stroke = pts.map((q) => [q[0], q[1], q[2]]);
  clearMessage();
  submitStroke({ name: nextName(), stroke, task: clone(state.task), markers: clone(state.markers), status: 'pending' });
}

export function listenToThePointer() {
  svg.addEventListener('pointerdown', onPointerDown);
  svg.addEventListener('pointermove', onPointerMove);
  svg.addEventListener('pointerup', (e) => endGesture(e, false));
  svg.addEventListener('pointercancel', (e) => endGesture(e, true));
}
