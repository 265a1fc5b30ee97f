// Section 12 of studio.test.mjs: the viewer of the orientation task's files (docs/STUDIO.md, "The
// viewer"), on the page of the earlier sections (its teaching state must wait under the viewer
// and come back unchanged). The sleeve demonstrations (`tpgmm generate sleeve`: 3-D positions and
// unit quaternions, space R3 × S3, 3 frames) and a riemannian skill of them (`tpgmm fit
// --geometry riemannian`) are opened; what is drawn is checked against the server's answer by
// computations written here, apart from the page's: the reproduction's drawn points are the
// answer's positions projected on the chosen plane through the view's map (x = xc + s (u - uc),
// y = yc - s (v - vc)); each triad's three drawn axes are the rotated unit axes of the answer's
// quaternion (R(q) written out here) projected, all of one length; the page's reproduction is a
// direct POST /api/reproduce for the same frames and times, bit for bit. A frame's origin is
// dragged with the mouse and the reproduction follows. Skills that cannot be viewed are refused
// with the reason.
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';
import path from 'node:path';

// Tolerances (SVG user units; the workspace is 2.6 wide): the page writes coordinates rounded to
// 1e-6, so a drawn point is within 5e-7 of the exact one in x and in y; 1e-6 allows both.
const DRAW_TOL = 1e-6;
// A triad's axis length is measured from its rounded end points (to about 1e-6) and scales each
// axis's end (|R| <= 1): the end points within 4 DRAW_TOL; measured at most 1.1e-6.
// |q| - 1 of a reproduced quaternion and of R(q)'s columns: the manifold GMR normalises by
// construction; measured at most 1.2e-15.
const UNIT_TOL = 1e-12;
// An ellipse's covariance rebuilt from its drawn rx, ry (written to 1e-6: off by 5e-7 at most)
// and rotation (to 1e-3 degrees: 5e-4 at most): an entry moves by at most 2 · 5e-7 (rx + ry) for
// the radii and (π / 180) · 5e-4 · |rx² - ry²| for the rotation; covTol is twice their sum.
const covTol = (rx, ry) => 2 * (DRAW_TOL * (rx + ry) + (Math.PI / 180) * 5e-4 * Math.abs(rx * rx - ry * ry));
const PLANES = { 'x-y': [0, 1], 'x-z': [0, 2], 'y-z': [1, 2] };
// The workspace's viewBox (index.html: -1.3 -0.9 2.6 1.8): every drawn point must lie in it, or
// the view's fit is broken (the checks above hold for any map, one that shows nothing included).
const inView = ([X, Y]) => X >= -1.3 && X <= 1.3 && Y >= -0.9 && Y <= 0.9;

// R(q), q = [qx qy qz qw] (Hamilton), written out from the quaternion product q [v 0] q*.
function rotation([x, y, z, w]) {
  return [[w * w + x * x - y * y - z * z, 2 * (x * y - w * z), 2 * (x * z + w * y)],
          [2 * (x * y + w * z), w * w - x * x + y * y - z * z, 2 * (y * z - w * x)],
          [2 * (x * z - w * y), 2 * (y * z + w * x), w * w - x * x - y * y + z * z]];
}
const svgPoint = (m, u, v) => [m.xc + m.scale * (u - m.uc), m.yc - m.scale * (v - m.vc)];
function pathPoints(d) {
  return [...d.matchAll(/[ML](-?[0-9.e-]+),(-?[0-9.e-]+)/g)].map((x) => [Number(x[1]), Number(x[2])]);
}

export async function checkTheViewer({ page, url, tool, dir, shot, log, numbers }) {
  const S = () => page.evaluate(() => window.studioState);
  const idle = () => page.waitForFunction(() => window.studioState.idle, null, { timeout: 20000 });
  const sleeveFile = path.join(dir, 'sleeve-view.json'), skillFile = path.join(dir, 'sleeve-view.skill.json');
  execFileSync(tool, ['generate', 'sleeve', '-o', sleeveFile, '--group', 'learn', '--samples', '60']);
  execFileSync(tool, ['fit', sleeveFile, '-k', '4', '--geometry', 'riemannian', '-o', skillFile, '-q']);
  const demos = JSON.parse(readFileSync(sleeveFile, 'utf8'));
  const skill = JSON.parse(readFileSync(skillFile, 'utf8'));
  const teaching = await S();
  const teachingOf = (s) => ({ task: s.task, markers: s.markers, demos: s.demos.map((d) => d.name), skill: s.skill, history: s.history });

  // the demonstrations alone: drawn, no reproduction yet
  await page.setInputFiles('#open-file', [sleeveFile]);
  await page.waitForFunction(() => window.studioState.viewer && window.studioState.viewer.demos.length === 4);
  await idle();
  let s = await S();
  assert.equal(s.viewer.space, 'R3 × S3');
  assert.deepEqual(s.viewer.parts, { position: 0, orientation: 3, dim: 7, name: 'R3 × S3' });
  assert.equal(s.viewer.reproduction, null, 'no skill: no reproduction');
  assert.equal(await page.locator('[data-testid^=viewer-demo-demo]').count(), 4, 'the 4 demonstrations drawn');
  assert.equal(await page.locator('[data-testid=card-viewer]').isVisible(), true, 'the viewer card shows');
  assert.match(await page.locator('[data-testid=viewer-note]').textContent(), /Teaching and adding are for the plane/);
  for (const id of ['#card-learn', '#card-add', '#card-task', '#legend']) assert.equal(await page.locator(id).isVisible(), false, `${id} hidden while viewing`);

  // the skill: reproduced for demo01's frames and times
  await page.setInputFiles('#open-file', [skillFile]);
  await page.waitForFunction(() => window.studioState.viewer && window.studioState.viewer.reproduction);
  await idle();
  s = await S();
  assert.equal(s.viewer.selected, 'demo01');
  assert.deepEqual(s.viewer.reproduction.frames, demos.demos[0].frames, 'the situation is demo01\'s frames');
  assert.equal(s.viewer.reproduction.geometry, 'riemannian');

  // what the page drew for the state it holds, against the server's answer for its frames
  async function checkDrawn(label) {
    const v = (await S()).viewer;
    const situation = demos.demos.find((d) => d.name === v.selected);
    const res = await fetch(new URL('/api/reproduce', url), { method: 'POST', headers: { 'Content-Type': 'application/json' },
      body: JSON.stringify({ skill, frames: v.frames, t: situation.t, smooth: 1 }) });
    const answer = await res.json();
    assert.equal(res.status, 200, JSON.stringify(answer));
    assert.deepEqual(v.reproduction.mean, answer.mean, `${label}: the page's reproduction is the server's for its frames`);
    assert.deepEqual(v.reproduction.frames, v.frames, `${label}: for the frames shown`);
    const [i, j] = PLANES[v.plane], m = v.map;
    const drawn = pathPoints(await page.locator('[data-testid=viewer-repro]').getAttribute('d'));
    assert.equal(drawn.length, answer.mean.length);
    let worst = 0;
    answer.mean.forEach((y, k) => { const e = svgPoint(m, y[i], y[j]); worst = Math.max(worst, Math.abs(e[0] - drawn[k][0]), Math.abs(e[1] - drawn[k][1])); });
    assert.ok(worst <= DRAW_TOL, `${label}: the drawn path is the answer projected on ${v.plane} (worst ${worst})`);
    const demoPaths = await page.$$eval('[data-testid^=viewer-demo-demo]', (ps) => ps.map((p) => p.getAttribute('d')));
    const outside = [...drawn, ...demoPaths.flatMap(pathPoints)].filter((p) => !inView(p));
    assert.equal(outside.length, 0, `${label}: every drawn point inside the view box (outside: ${JSON.stringify(outside.slice(0, 3))})`);
    // the triads: at round(k (T-1) / (n-1)), each axis the rotated unit axis projected
    const T = answer.mean.length, n = v.triads;
    const samples = [...new Set(Array.from({ length: n }, (_, k) => Math.round(k * (T - 1) / (n - 1))))];
    const lines = await page.$$eval('[data-testid^=viewer-triad-]', (gs) => gs.map((g) => ({ k: Number(g.dataset.sample),
      axes: [...g.querySelectorAll('line')].map((l) => ['x1', 'y1', 'x2', 'y2'].map((a) => Number(l.getAttribute(a)))) })));
    assert.deepEqual(lines.map((x) => x.k), samples, `${label}: a triad at each of the ${samples.length} samples`);
    let worstAxis = 0, worstUnit = 0, length = null, worstLength = 0;
    for (const { k, axes } of lines) {
      const y = answer.mean[k], q = y.slice(3, 7);
      worstUnit = Math.max(worstUnit, Math.abs(Math.hypot(...q) - 1));
      const R = rotation(q);
      for (let c = 0; c < 3; c++) worstUnit = Math.max(worstUnit, Math.abs(Math.hypot(R[0][c], R[1][c], R[2][c]) - 1));
      // rows i and j of R are unit: the drawn axes' squared lengths add up to 2 L^2
      const L = Math.sqrt(axes.reduce((a, [x1, y1, x2, y2]) => a + (x2 - x1) ** 2 + (y2 - y1) ** 2, 0) / 2);
      if (length === null) length = L;
      worstLength = Math.max(worstLength, Math.abs(L - length));
      const o = svgPoint(m, y[i], y[j]);
      axes.forEach(([x1, y1, x2, y2], c) => {
        worstAxis = Math.max(worstAxis, Math.abs(x1 - o[0]), Math.abs(y1 - o[1]),
          Math.abs(x2 - (o[0] + length * R[i][c])), Math.abs(y2 - (o[1] - length * R[j][c])));
      });
    }
    assert.ok(worstUnit <= UNIT_TOL, `${label}: unit quaternions and rotated axes (worst ${worstUnit})`);
    assert.ok(worstLength <= 4 * DRAW_TOL, `${label}: every triad of one length (worst ${worstLength})`);
    assert.ok(worstAxis <= 4 * DRAW_TOL, `${label}: each triad's axes are R(q)'s columns projected (worst ${worstAxis})`);
    // the position covariance: at each triad's sample a 1-sigma ellipse of the answer's sigma
    // (tangent at the mean, [positions; rotation]) restricted to the plane's two positions and
    // mapped by diag(s, -s), against the drawn rx, ry and rotation rebuilt as R diag(rx², ry²) Rᵀ
    assert.deepEqual(v.reproduction.sigma, answer.sigma, `${label}: the page holds the server's covariances`);
    let worstCov = 0;
    if (v.showEllipses) {
      const drawnEllipses = await page.$$eval('[data-testid^=viewer-ellipse-]', (es) => es.map((e) => ({ k: Number(e.dataset.sample),
        cx: Number(e.getAttribute('cx')), cy: Number(e.getAttribute('cy')), rx: Number(e.getAttribute('rx')), ry: Number(e.getAttribute('ry')),
        deg: Number(/rotate\(([^ ]+) /.exec(e.getAttribute('transform'))[1]) })));
      assert.deepEqual(drawnEllipses.map((e) => e.k), samples, `${label}: an ellipse at each triad's sample`);
      for (const e of drawnEllipses) {
        const S = answer.sigma[e.k], s2 = m.scale ** 2;
        const want = [[s2 * S[i][i], -s2 * S[i][j]], [-s2 * S[i][j], s2 * S[j][j]]];
        const th = e.deg * Math.PI / 180, c = Math.cos(th), sn = Math.sin(th);
        const got = [[c * c * e.rx ** 2 + sn * sn * e.ry ** 2, c * sn * (e.rx ** 2 - e.ry ** 2)],
                     [c * sn * (e.rx ** 2 - e.ry ** 2), sn * sn * e.rx ** 2 + c * c * e.ry ** 2]];
        const tol = covTol(e.rx, e.ry);
        for (let a = 0; a < 2; a++) for (let b = 0; b < 2; b++) worstCov = Math.max(worstCov, Math.abs(got[a][b] - want[a][b]) / tol);
        const o = svgPoint(m, answer.mean[e.k][i], answer.mean[e.k][j]);
        assert.ok(Math.abs(e.cx - o[0]) <= DRAW_TOL && Math.abs(e.cy - o[1]) <= DRAW_TOL, `${label}: ellipse ${e.k} centred on the mean`);
      }
      assert.ok(worstCov <= 1, `${label}: each ellipse is the answer's position covariance on the plane (worst ${worstCov} of its rounding bound)`);
    } else {
      assert.equal(await page.locator('[data-testid^=viewer-ellipse-]').count(), 0, `${label}: no ellipse when covariance is off`);
    }
    // the frames' origins as markers
    const markers = await page.$$eval('[data-testid^=viewer-frame-]', (gs) => gs.map((g) => g.getAttribute('transform')));
    assert.equal(markers.length, v.frames.length);
    v.frames.forEach((f, k) => {
      const b = Array.isArray(f.b[0]) ? f.b[0] : f.b;  // a frame moving in time: its first origin
      const e = svgPoint(m, b[i], b[j]);
      const [X, Y] = /translate\(([^ ]+) ([^)]+)\)/.exec(markers[k]).slice(1).map(Number);
      assert.ok(Math.abs(X - e[0]) <= DRAW_TOL && Math.abs(Y - e[1]) <= DRAW_TOL, `${label}: frame ${k + 1}'s marker at its origin`);
      assert.ok(inView([X, Y]), `${label}: frame ${k + 1}'s marker inside the view box (${X}, ${Y})`);
    });
    numbers[`viewer ${label}`] = { worstPath: worst, worstAxis, worstUnit, worstCov, triadLength: length, triads: lines.length };
    return answer;
  }
  const first = await checkDrawn('x-z');
  await shot('14-viewer-sleeve.png');
  await page.selectOption('[data-testid=viewer-plane]', 'x-y');
  await page.waitForFunction(() => window.studioState.viewer.plane === 'x-y');
  await checkDrawn('x-y');
  await shot('14b-viewer-x-y.png');
  // the covariance off and on again
  await page.uncheck('[data-testid=viewer-ellipses]');
  await page.waitForFunction(() => window.studioState.viewer.showEllipses === false);
  await checkDrawn('x-y, covariance off');
  await page.check('[data-testid=viewer-ellipses]');
  await page.waitForFunction(() => window.studioState.viewer.showEllipses === true);

  // drag the hand frame's origin (frame 1) in the x-y plane: the frame moves in x and y, its z
  // stays, and the reproduction follows
  s = await S();
  const b0 = s.viewer.frames[0].b.slice(), to = [b0[0] + 0.08, b0[1] - 0.05];
  const from = await page.evaluate(([u, v]) => window.studioView.viewerToClient(u, v), [b0[0], b0[1]]);
  const target = await page.evaluate(([u, v]) => window.studioView.viewerToClient(u, v), to);
  await page.mouse.move(from[0], from[1]);
  await page.mouse.down();
  await page.mouse.move(target[0], target[1], { steps: 10 });
  await page.mouse.up();
  await page.waitForFunction(() => { const v = window.studioState.viewer; return window.studioState.idle && JSON.stringify(v.reproduction.frames) === JSON.stringify(v.frames); }, null, { timeout: 20000 });
  s = await S();
  const b1 = s.viewer.frames[0].b;
  // one CSS pixel is 1 / (scale * px per SVG unit) metres: within 2 px of the pointer's target
  const px = (await page.locator('#workspace').boundingBox()).width / 2.6;
  const pxMetres = 1 / (s.viewer.map.scale * px);
  assert.ok(Math.abs(b1[0] - to[0]) <= 2 * pxMetres && Math.abs(b1[1] - to[1]) <= 2 * pxMetres, `the frame moved to ${to} (is at ${b1.slice(0, 2)})`);
  assert.deepEqual(b1.slice(2), b0.slice(2), 'its z and quaternion are as they were');
  assert.equal(s.viewer.moved, true);
  const after = await checkDrawn('frame moved');
  const shift = Math.hypot(after.mean[0][0] - first.mean[0][0], after.mean[0][1] - first.mean[0][1]);
  assert.ok(shift > 0.02, `the reproduction's start followed the hand frame (moved ${shift} m)`);
  numbers.viewerStartMoved = shift;
  await shot('14c-viewer-moved.png');

  // another situation: demo03's frames
  await page.selectOption('[data-testid=viewer-situation]', 'demo03');
  await page.waitForFunction(() => window.studioState.idle && window.studioState.viewer.reproduction.situation === 'demo03');
  await checkDrawn('demo03');

  // refused with the reason, the viewer unchanged: a skill of 2 frames (the elbow frame dropped
  // from the demonstrations), a riemannian skill of positions only (no S3 part)
  const two = JSON.parse(JSON.stringify(demos));
  two.frames = 2; delete two.task;
  for (const d of two.demos) d.frames.splice(1, 1);
  const pos = JSON.parse(JSON.stringify(demos));
  pos.dim = 3; pos.space = ['R3'];
  for (const d of pos.demos) { d.y = d.y.map((r) => r.slice(0, 3)); d.frames = d.frames.map((f) => ({ A: f.A.slice(0, 3).map((r) => r.slice(0, 3)), b: f.b.slice(0, 3) })); }
  const refusals = [[two, 'two', /a riemannian skill: it has 2 frames, sleeve-view\.json on the viewer 3/],
                    [pos, 'positions', /a riemannian skill: its space R3 has no orientation \(S3\) part/]];
  for (const [file, name, pattern] of refusals) {
    const demosPath = path.join(dir, `${name}.json`), skillPath = path.join(dir, `${name}.skill.json`);
    writeFileSync(demosPath, JSON.stringify(file));
    execFileSync(tool, ['fit', demosPath, '-k', '3', '--geometry', 'riemannian', '-o', skillPath, '-q']);
    await page.setInputFiles('#open-file', [skillPath]);
    await page.waitForFunction((f) => ((window.studioState.message || {}).text || '').startsWith(f), path.basename(skillPath));
    const r = await S();
    assert.equal(r.message.kind, 'error');
    assert.match(r.message.text, pattern);
    assert.deepEqual(r.viewer.sources, { demos: 'sleeve-view.json', skill: 'sleeve-view.skill.json' }, 'the viewer keeps its files');
    log(`viewer: ${path.basename(skillPath)} refused: ${JSON.stringify(r.message.text)}`);
  }

  // malformed demonstrations (one without frames, one without times) are refused with the
  // reason, the viewer as it was
  const noFrames = JSON.parse(JSON.stringify(demos));
  delete noFrames.demos[1].frames;
  const noTimes = JSON.parse(JSON.stringify(demos));
  delete noTimes.demos[0].t;
  const before = (await S()).viewer;
  for (const [file, name, pattern] of [[noFrames, 'no-frames.json', /demo02 has no frames, not 3/],
                                       [noTimes, 'no-times.json', /demo01 has no times "t"/]]) {
    const p = path.join(dir, name);
    writeFileSync(p, JSON.stringify(file));
    await page.setInputFiles('#open-file', [p]);
    await page.waitForFunction((f) => ((window.studioState.message || {}).text || '').startsWith(f), name);
    const r = await S();
    assert.equal(r.message.kind, 'error');
    assert.match(r.message.text, pattern);
    assert.deepEqual(r.viewer, before, `${name} refused: the viewer unchanged`);
    log(`viewer: ${name} refused: ${JSON.stringify(r.message.text)}`);
  }

  // in view mode Save writes the viewed files, and Ctrl+Z (the teaching skill's undo) does nothing
  const [skillDownload] = await Promise.all([page.waitForEvent('download'), page.click('#save-skill')]);
  const savedSkill = path.join(dir, 'viewer-saved.skill.json');
  await skillDownload.saveAs(savedSkill);
  // compared as JSON text: the page writes with JSON.stringify, which writes the file's -0 as 0
  const sameJson = (a, b) => JSON.stringify(a) === JSON.stringify(b);
  assert.ok(sameJson(JSON.parse(readFileSync(savedSkill, 'utf8')), skill), 'Save skill while viewing saves the viewed skill');
  const [demosDownload] = await Promise.all([page.waitForEvent('download'), page.click('#save-demos')]);
  const savedDemos = path.join(dir, 'viewer-saved.json');
  await demosDownload.saveAs(savedDemos);
  assert.ok(sameJson(JSON.parse(readFileSync(savedDemos, 'utf8')), demos), 'Save demonstrations while viewing saves the viewed ones');
  await page.locator('#workspace').focus().catch(() => {});
  await page.keyboard.press('Control+z');
  s = await S();
  assert.equal(s.undoDepth, teaching.undoDepth, 'Ctrl+Z while viewing undoes nothing');
  assert.deepEqual(s.skill, teaching.skill, 'the teaching skill as it was');
  log(`viewer: Ctrl+Z with the teaching state's undo depth ${teaching.undoDepth}: unchanged`);

  // a situation whose frame moves in time: demo02's elbow frame (frame 2) as one frame per time,
  // its origin moving 0.1 along x over the demonstration. Reproduced with that motion (checkDrawn:
  // the page's reproduction is the server's for the track, bit for bit), its origin's path drawn
  // through every time's origin, the marker at the first; it cannot be dragged (pointer events on
  // its marker change nothing), and the panel says so.
  const movingDemos = JSON.parse(JSON.stringify(demos));
  const md = movingDemos.demos[1], f2 = md.frames[1], T2 = md.t.length;
  md.frames[1] = { A: Array.from({ length: T2 }, () => f2.A),
                   b: Array.from({ length: T2 }, (_, k) => f2.b.map((x, c) => (c === 0 ? x + 0.1 * k / (T2 - 1) : x))) };
  const movingFile = path.join(dir, 'sleeve-moving.json');
  writeFileSync(movingFile, JSON.stringify(movingDemos));
  await page.setInputFiles('#open-file', [movingFile]);
  await page.waitForFunction(() => window.studioState.viewer && window.studioState.viewer.sources.demos === 'sleeve-moving.json');
  await page.selectOption('[data-testid=viewer-situation]', md.name);
  await page.waitForFunction((n) => window.studioState.idle && window.studioState.viewer.reproduction &&
    window.studioState.viewer.reproduction.situation === n, md.name, { timeout: 20000 });
  const moving = await checkDrawn('a frame moving in time');
  s = await S();
  assert.deepEqual(s.viewer.frames[1], md.frames[1], 'the track is the file\'s');
  const [mi, mj] = PLANES[s.viewer.plane];
  const track = pathPoints(await page.locator('[data-testid=viewer-moving-frame-2]').getAttribute('d'));
  assert.equal(track.length, T2, 'the moving origin\'s path has a point per time');
  let worstTrack = 0;
  md.frames[1].b.forEach((b, k) => { const e = svgPoint(s.viewer.map, b[mi], b[mj]); worstTrack = Math.max(worstTrack, Math.abs(e[0] - track[k][0]), Math.abs(e[1] - track[k][1])); });
  assert.ok(worstTrack <= DRAW_TOL, `the path is the track's origins projected (worst ${worstTrack})`);
  assert.equal(await page.locator('[data-testid=viewer-moving-frame-1], [data-testid=viewer-moving-frame-3]').count(), 0, 'constant frames have no path');
  // the motion matters: the reproduction for demo02's constant frames differs
  const still = await (await fetch(new URL('/api/reproduce', url), { method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ skill, frames: demos.demos[1].frames, t: demos.demos[1].t, smooth: 1 }) })).json();
  const apart = Math.max(...moving.mean.map((y, k) => Math.abs(y[0] - still.mean[k][0])));
  assert.ok(apart > 0.01, `reproduced with the motion: x differs from the constant frames' by up to ${apart}`);
  assert.match(await page.locator('[data-testid=viewer-status]').textContent(), /moves in time/);
  const framesBefore = JSON.stringify(s.viewer.frames);
  const marker = page.locator('[data-testid=viewer-frame-2] .viewer-frame-body');
  await marker.dispatchEvent('pointerdown', { isPrimary: true, button: 0, pointerId: 7, clientX: 10, clientY: 10 });
  await marker.dispatchEvent('pointermove', { isPrimary: true, pointerId: 7, clientX: 60, clientY: 40 });
  await marker.dispatchEvent('pointerup', { isPrimary: true, pointerId: 7, clientX: 60, clientY: 40 });
  await idle();
  s = await S();
  assert.equal(JSON.stringify(s.viewer.frames), framesBefore, 'a frame moving in time is not dragged');
  assert.equal(s.viewer.moved, false);
  numbers.viewerMovingFrame = { worstTrack, apart };
  await shot('14d-viewer-moving-frame.png');
  log(`viewer: ${md.name} with its elbow frame moving in time: path worst ${worstTrack}, x apart from the constant frames' up to ${apart}`);

  // the controller: checked, the page asks POST /api/control for the situation's frames and times
  // and draws the run of the linear quadratic tracking controller on the manifold (its poses'
  // positions as a path, its orientation as triads) over the reproduction. The page's run is the
  // server's for the same request bit for bit, its drawn path the poses projected (DRAW_TOL), its
  // triads R(q) of the poses' quaternions; the card says how closely it tracks, computed here
  // again from the answer (positions' largest distance, 2 acos |q . p| largest angle).
  await page.selectOption('[data-testid=viewer-situation]', demos.demos[2].name);
  await idle();
  await page.check('[data-testid=viewer-controller]');
  await page.waitForFunction(() => window.studioState.idle && window.studioState.viewer.reproduction &&
    window.studioState.viewer.reproduction.lqt, null, { timeout: 20000 });
  s = await S();
  const cd = movingDemos.demos[2];
  assert.equal(s.viewer.controller, true);
  const ctlRes = await fetch(new URL('/api/control', url), { method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ skill, frames: s.viewer.frames, t: cd.t, smooth: 1 }) });
  const ctl = await ctlRes.json();
  assert.equal(ctlRes.status, 200, JSON.stringify(ctl));
  // as JSON text: the page's copy comes through JSON, where the server's -0 (the first state's
  // tracking error, -Log of a zero) is 0
  assert.equal(JSON.stringify(s.viewer.reproduction.lqt), JSON.stringify(ctl.lqt), 'the page\'s controller run is the server\'s');
  assert.deepEqual(s.viewer.reproduction.mean, ctl.mean, 'and the reproduction beside it');
  assert.equal(ctl.lqt.geometry, 'riemannian');
  const [ci, cj] = PLANES[s.viewer.plane];
  const ctlPath = pathPoints(await page.locator('[data-testid=viewer-ctl]').getAttribute('d'));
  assert.equal(ctlPath.length, cd.t.length, 'a point per time');
  let worstCtl = 0;
  ctl.lqt.pose.forEach((y, k) => { const e = svgPoint(s.viewer.map, y[ci], y[cj]); worstCtl = Math.max(worstCtl, Math.abs(e[0] - ctlPath[k][0]), Math.abs(e[1] - ctlPath[k][1])); });
  assert.ok(worstCtl <= DRAW_TOL, `the controller's path is its poses projected (worst ${worstCtl})`);
  const ctlTriads = await page.$$eval('[data-testid^=viewer-ctl-triad-]', (gs) => gs.map((g) => ({ k: Number(g.dataset.sample),
    axes: [...g.querySelectorAll('line')].map((l) => ['x1', 'y1', 'x2', 'y2'].map((a) => Number(l.getAttribute(a)))) })));
  assert.equal(ctlTriads.length, s.viewer.triads, 'a triad of the controller\'s orientation at each triad sample');
  let worstCtlAxis = 0;
  for (const { k, axes } of ctlTriads) {
    const y = ctl.lqt.pose[k], R = rotation(y.slice(3, 7)), o = svgPoint(s.viewer.map, y[ci], y[cj]);
    const L = Math.sqrt(axes.reduce((a, [x1, y1, x2, y2]) => a + (x2 - x1) ** 2 + (y2 - y1) ** 2, 0) / 2);
    axes.forEach(([x1, y1, x2, y2], c) => {
      worstCtlAxis = Math.max(worstCtlAxis, Math.abs(x1 - o[0]), Math.abs(y1 - o[1]), Math.abs(x2 - (o[0] + L * R[ci][c])), Math.abs(y2 - (o[1] - L * R[cj][c])));
    });
  }
  assert.ok(worstCtlAxis <= 4 * DRAW_TOL, `the controller's triads are R(q) of its poses (worst ${worstCtlAxis})`);
  let ctlPos = 0, ctlDeg = 0;
  ctl.lqt.pose.forEach((y, k) => {
    const m = ctl.mean[k];
    ctlPos = Math.max(ctlPos, Math.hypot(y[0] - m[0], y[1] - m[1], y[2] - m[2]));
    const dot = Math.abs(y[3] * m[3] + y[4] * m[4] + y[5] * m[5] + y[6] * m[6]);
    ctlDeg = Math.max(ctlDeg, 2 * Math.acos(Math.min(1, dot)) * 180 / Math.PI);
  });
  const status = await page.locator('[data-testid=viewer-status]').textContent();
  assert.ok(status.includes(`within ${ctlPos.toPrecision(2)} of the reproduction's positions and ${ctlDeg.toFixed(1)}° of its orientation`), status);
  assert.ok(ctlPos < 0.05 && ctlDeg < 10, `it tracks the reproduction (${ctlPos}, ${ctlDeg} deg)`);
  numbers.viewerController = { worstCtl, worstCtlAxis, ctlPos, ctlDeg };
  await shot('14e-viewer-controller.png');
  log(`viewer: the controller on the manifold for ${cd.name}: within ${ctlPos} and ${ctlDeg} deg of the reproduction; drawn worst ${worstCtl}, triads ${worstCtlAxis}`);
  await page.uncheck('[data-testid=viewer-controller]');
  await page.waitForFunction(() => window.studioState.idle && window.studioState.viewer.reproduction &&
    !window.studioState.viewer.reproduction.lqt, null, { timeout: 20000 });
  assert.equal(await page.locator('[data-testid=viewer-ctl]').count(), 0, 'unchecked: the controller\'s path is gone');

  // Close: the studio as it was
  await page.click('[data-testid=viewer-close]');
  await page.waitForFunction(() => window.studioState.viewer === null);
  await idle();
  s = await S();
  assert.deepEqual(teachingOf(s), teachingOf(teaching), 'the studio\'s teaching state came back unchanged');
  assert.equal(await page.locator('#card-learn').isVisible(), true);
  assert.equal(await page.locator('[data-testid=viewer-layer] *').count(), 0, 'nothing of the viewer drawn');
  log(`viewer: ${JSON.stringify(Object.fromEntries(Object.entries(numbers).filter(([k]) => k.startsWith('viewer'))))}`);
}
