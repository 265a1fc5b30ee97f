// End-to-end test of the teaching studio in a real browser (issue 11, docs/STUDIO.md).
//
//   TPGMM_TOOL=build/tpgmm node tests/browser/studio.test.mjs
//
// Starts `$TPGMM_TOOL studio --port 0`, drives the page in the system Chromium (env CHROMIUM,
// default /usr/bin/chromium) through playwright-core with real mouse events, and checks what a
// person teaching the sweeping task would see. Screenshots of the main states go to
// $TPGMM_SCREENSHOTS (default ./studio-screenshots). Exit code 0 when every check passes.
// TPGMM_STUDIO_CPU_THROTTLE=N slows the page's CPU N times (CDP Emulation.setCPUThrottlingRate),
// a stand-in for a slow or loaded machine.
import { spawn, execFileSync } from 'node:child_process';
import { mkdtempSync, mkdirSync, rmSync, readFileSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { createHash } from 'node:crypto';
import path from 'node:path';
import assert from 'node:assert/strict';
import { createInterface } from 'node:readline';
import { chromium } from 'playwright-core';
import { checkTheViewer } from './viewer.section.mjs';

const TOOL = process.env.TPGMM_TOOL;
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const SHOTS = path.resolve(process.env.TPGMM_SCREENSHOTS || './studio-screenshots');
const WATCHDOG_S = Number(process.env.TPGMM_STUDIO_TEST_TIMEOUT || 300);

// Strokes are fixed in space and in time: one mouse event per point of a stroke, sent through CDP
// Input.dispatchMouseEvent with its own timestamp, STROKE_DT ms after the one before (the page
// takes a stroke's times from its events, in whole ms). Before, the events were sent by
// page.mouse.move on a 12 ms clock and stamped when Chromium received them, so a loaded machine
// (the sanitizer stage) stretched and compressed a stroke's time axis, and the learned errors and
// distances below with it; the bounds had been loosened from 0.06 to 0.10 for that (d9ab401)
// without a measurement.
const STROKE_DT = 12;     // ms between the events of a stroke (a 83 Hz mouse)
const SAMPLES = 200;
const THROTTLE = Number(process.env.TPGMM_STUDIO_CPU_THROTTLE || 1);
// Bounds, in workspace units (the workspace is 2.6 x 1.8); each one's source:
// - POS_TOL: a sent point from the point the test drew. Chromium reports pointer positions as
//   float32 CSS pixels (below 1024 px: within 3.1e-5 px in x and in y), and the workspace has
//   2.65e-3 world units a pixel at this viewport: within 1.2e-7. Measured: at most 9.0e-8.
const POS_TOL = 1e-6;
// - SPLINE_TOL: the server's demonstration from an independent natural cubic spline (below) over
//   the points the page sent: the same function, other arithmetic; measured at most 2.3e-16.
const SPLINE_TOL = 1e-9;
// - TOOL_TOL: the page's eq. 17 errors from `tpgmm fit` + `tpgmm evaluate` on the same
//   demonstrations: the same library; measured 0 (the tool's JSON prints 17 digits).
const TOOL_TOL = 1e-9;
// - The learning bounds below: the values measured on these fixed strokes + 25 %, rounded up.
//   They are deterministic: every run gave bit-identical strokes (the digest printed at the end),
//   demonstrations and errors (measured for issue 19: 6 runs against the Release server, 3 with
//   the page's CPU throttled 4x, 35-41 s and 88-93 s a run, and one against the clang ASan
//   server, 48 s: the same numbers to the last digit and strokes digest 6b841509d5011e3e in all
//   ten). The margin is for other compilers' rounding and for changes of the library that move a
//   reproduction by less than a quarter of its distance. Since play (section 3b) the legend has a
//   third line when the fifth demonstration is drawn, so the workspace is a little shorter then:
//   that stroke, its error and the digest changed (c0c36e9f7884f34d), the first four and every
//   number before section 4 did not (measured against the page before play: the same to the last
//   digit); two runs, one with the CPU throttled 4x, gave the same numbers, play's included.
// - EVENT_TIME_TOL: a sent point's time (whole ms from the press) from its event's timestamp
//   k STROKE_DT. Equal in every run measured but one: in the ASan stage's section 11, beside the
//   Python tests, one event of a stroke came as 155 ms for 156 (the others exact), so Chromium
//   can move an event's reported time by a millisecond under load; a page that took times from
//   anything but its events would be off by many (a 12 ms step; a loaded machine delivers events
//   tens of ms late). Points off by 1 ms are counted and printed (eventTimesOff).
const EVENT_TIME_TOL = 1;
let eventTimesOff = 0;
function checkEventTime(t, k, what) {
  const d = Math.abs(t - k * STROKE_DT);
  assert.ok(Number.isInteger(t) && d <= EVENT_TIME_TOL, `${what} at its event's time: ${t}, expected ${k * STROKE_DT} (±${EVENT_TIME_TOL} ms)`);
  if (d) eventTimesOff += 1;
}
const ERR_LEARNED = 0.0316;  // eq. 17 of each learned demonstration: measured 0.0174 ... 0.0252
// the reproduction's first sample from the start marker, its nearest from the object marker, its
// last from the dustpan marker; measured: new situation 0.0202, 0.0122, 0.0636; object dragged
// 0.0182, 0.0556, 0.0764
const BOUNDS = {
  'new situation': { start: 0.0253, object: 0.0153, dustpan: 0.0795 },
  'object dragged': { start: 0.0228, object: 0.0695, dustpan: 0.0955 },
};

// Play (section 3b), the same numbers in every run (see above). PLAY_TOL: the page's closed loop (JavaScript) from the server's plan x
// (Eigen): the same law and dynamics summed in another order; measured at most 4.7e-15.
const PLAY_TOL = 1e-9;
const PUSH_AT = 60, PUSH = 0.15, HOLD = 10, MOVE_AT = 30;  // samples (0-based) and workspace units
// Bounds: the values measured on the fixed strokes + 25 %, rounded up. The push, held at
// sample 61 to 71 (0.1998 off the reproduction at the release): 0.0134 off 20 samples after the
// release, 8.7e-5 at the end. The object moved at sample 31: the executed path passes 0.0423 from
// its new position (the plan before the move 0.2050; the new reproduction itself 0.0297).
const PUSH_BOUNDS = { later20: 0.0168, end: 1.1e-4 };
// The reaching task (section 11): its 4 strokes start on the start marker and end on their
// targets (drawn to them: within POS_TOL), fixed in space and time as the others, so the
// reproduction's distances from the markers are the model's alone and the same in every run.
// Bounds: the values measured + 25 %, rounded up, as above. Measured: the new situation (start
// turned towards the target) ends 0.0539 from the target; with the target moved by 0.271 it ends
// 0.0206 from it (the end moved 0.267 with it) and starts 0.0092 from the start marker. For scale:
// the learned demonstrations' eq. 17 errors are 0.0398 ... 0.0506 (K = 4 from 4 strokes). Played
// (LQT, undisturbed) in the moved situation the executed path ends 0.0206 from the target, as the
// reproduction does.
const REACH_BOUNDS = { endBefore: 0.068, end: 0.026, start: 0.012, playEnd: 0.026 };
const MOVED_BOUND = 0.053;

if (!TOOL) {
  console.error('studio.test.mjs: set TPGMM_TOOL to the tpgmm binary (e.g. TPGMM_TOOL=build/tpgmm)');
  process.exit(2);
}

const t0 = Date.now();
const log = (msg) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1).padStart(5)} s] ${msg}`);
const others = [];
const dirsToRemove = [];
let server = null, context = null, userDataDir = null, failed = false, activePage = null, touchBrowser = null;
const numbers = {};  // the measured values behind the bounds, printed in full at the end
const sentStrokes = new Map();  // name -> the body of the page's POST /api/demonstration
const taskStrokes = new Map();  // the same of section 11's page, in the order sent
let handleRetries = 0;  // marker handles read again (handleBox)

const watchdog = setTimeout(() => {
  console.error(`studio.test.mjs: timed out after ${WATCHDOG_S} s`);
  if (server) server.kill('SIGKILL');
  process.exit(1);
}, WATCHDOG_S * 1000);

// ---------------------------------------------------------------- the server
function startServer(extra = [], main = true) {
  return new Promise((resolve, reject) => {
    const child = spawn(TOOL, ['studio', '--port', '0', ...extra], { stdio: ['ignore', 'pipe', 'pipe'] });
    if (main) server = child; else others.push(child);
    const exited = new Promise((res) => child.on('exit', (code, signal) => res({ code, signal })));
    child.exited = exited;
    child.stderr.on('data', (d) => process.stderr.write(`[server] ${d}`));
    const lines = createInterface({ input: child.stdout });
    let first = true;
    lines.on('line', (line) => {
      if (first) {
        first = false;
        const m = /^tpgmm studio: (http:\/\/[^/\s]+\/)$/.exec(line);
        if (!m) reject(new Error(`the server's first line is not 'tpgmm studio: http://HOST:PORT/': ${JSON.stringify(line)}`));
        else resolve(main ? m[1] : { url: m[1], child });
      } else {
        process.stdout.write(`[server] ${line}\n`);
      }
    });
    child.on('error', reject);
    exited.then(({ code, signal }) => { if (first) reject(new Error(`the server exited (code ${code}, signal ${signal}) before printing its URL`)); });
    setTimeout(() => reject(new Error('no URL from the server within 10 s')), 10000);
  });
}

// The page fits (issue 22 item 4). At 1280 x 800 every column header of the compare table is in
// the viewport and inside the table's box, or the box scrolls horizontally (overflow-x auto or
// scroll, scrollWidth > clientWidth) and the header lies within its scroll width; the workspace
// keeps the world's aspect 2.6 : 1.8 there and on a narrow window (700 x 800), where it takes the
// window's width instead of shrinking beside the panel. The viewport and the panel's scroll are
// given back afterwards.
async function checkTheFit(p, columns) {
  const before = p.viewportSize();
  const panelTop = await p.evaluate(() => document.querySelector('#panel').scrollTop);
  const world = () => p.evaluate(() => {
    const r = document.querySelector('#background').getBoundingClientRect();
    return { x: r.x, y: r.y, width: r.width, height: r.height, innerWidth: window.innerWidth };
  });
  const aspect = (w, size) => {
    assert.ok(Math.abs(w.width / w.height - 2.6 / 1.8) < 1e-3 * (2.6 / 1.8),
              `${size}: the workspace keeps its aspect (${w.width} x ${w.height})`);
    assert.ok(w.x >= 0 && w.x + w.width <= w.innerWidth + 0.5, `${size}: the workspace is inside the window (${w.x} + ${w.width} of ${w.innerWidth})`);
  };
  await p.setViewportSize({ width: 1280, height: 800 });
  await p.locator('#compare-table').scrollIntoViewIfNeeded();
  const fit = await p.evaluate(() => {
    const box = document.querySelector('#compare-result .table-scroll');
    const b = box.getBoundingClientRect();
    return {
      scrollWidth: box.scrollWidth, clientWidth: box.clientWidth, overflowX: getComputedStyle(box).overflowX,
      box: { left: b.left, right: b.right }, innerWidth: window.innerWidth,
      headers: [...document.querySelectorAll('#compare-table thead th')].map((th) => {
        const r = th.getBoundingClientRect();
        return { text: th.textContent, left: r.left, right: r.right };
      }),
    };
  });
  assert.equal(fit.headers.length, columns, 'one header per column');
  assert.ok(fit.box.left >= 0 && fit.box.right <= fit.innerWidth + 0.5, `the compare table's box is in the window (${fit.box.left} ... ${fit.box.right})`);
  const scrolls = ['auto', 'scroll'].includes(fit.overflowX) && fit.scrollWidth > fit.clientWidth;
  for (const h of fit.headers) {
    const inView = h.left >= fit.box.left - 0.5 && h.right <= fit.box.right + 0.5;
    const reachable = scrolls && h.left >= fit.box.left - 0.5 && h.right - fit.box.left <= fit.scrollWidth + 0.5;
    assert.ok(inView || reachable, `1280 x 800: the compare column "${h.text}" (${h.left.toFixed(1)} ... ${h.right.toFixed(1)}) is neither in view (${fit.box.left.toFixed(1)} ... ${fit.box.right.toFixed(1)}) nor in a scroll container (overflow-x ${fit.overflowX}, ${fit.scrollWidth} / ${fit.clientWidth} px)`);
  }
  log(`1280 x 800: the compare table's ${fit.headers.length} columns ${scrolls ? 'scroll' : 'fit'}: ${fit.scrollWidth} px of ${fit.clientWidth} (last header ${fit.headers.at(-1).right.toFixed(1)}, box right ${fit.box.right.toFixed(1)})`);
  const wide = await world();
  aspect(wide, '1280 x 800');
  await p.screenshot({ path: path.join(SHOTS, '06b-compare-1280x800.png') });
  log('screenshot 06b-compare-1280x800.png');
  await p.setViewportSize({ width: 700, height: 800 });
  await p.evaluate(() => window.scrollTo(0, 0));
  const narrow = await world();
  aspect(narrow, '700 x 800');
  assert.ok(narrow.width >= 0.9 * narrow.innerWidth, `700 x 800: the workspace takes the window's width (${narrow.width} of ${narrow.innerWidth})`);
  log(`workspace ${wide.width.toFixed(0)} x ${wide.height.toFixed(0)} at 1280 x 800, ${narrow.width.toFixed(0)} x ${narrow.height.toFixed(0)} at 700 x 800 (2.6 : 1.8 both)`);
  await p.screenshot({ path: path.join(SHOTS, '06c-narrow-700x800.png') });
  log('screenshot 06c-narrow-700x800.png');
  await p.setViewportSize(before);
  await p.evaluate((top) => { window.scrollTo(0, 0); document.querySelector('#panel').scrollTop = top; }, panelTop);
}

// Every input, select and button has a name a screen reader reads: for those in the accessibility
// tree, Chromium's computed name (CDP Accessibility.getPartialAXTree) holds a letter (a bare "×"
// or "↻" does not count); those out of it (display: none for now) carry one in the DOM
// (aria-label, a <label>, or their text).
async function checkAccessibleNames(p, session, when) {
  const { root } = await session.send('DOM.getDocument', { depth: 0 });
  const { nodeIds } = await session.send('DOM.querySelectorAll', { nodeId: root.nodeId, selector: 'input, select, button, textarea' });
  const bad = [];
  let read = 0, hidden = 0;
  for (const nodeId of nodeIds) {
    const { node } = await session.send('DOM.describeNode', { nodeId });
    const attrs = Object.fromEntries((node.attributes || []).flatMap((v, i, a) => (i % 2 ? [] : [[v, a[i + 1]]])));
    const what = `<${node.localName}${attrs.id ? ` id=${attrs.id}` : ''}${attrs['data-testid'] ? ` data-testid=${attrs['data-testid']}` : ''}>`;
    const { nodes } = await session.send('Accessibility.getPartialAXTree', { nodeId, fetchRelatives: false });
    const ax = nodes[0];
    if (ax && !ax.ignored) {
      const name = ax.name ? String(ax.name.value).trim() : '';
      if (/[A-Za-z]/.test(name)) read++; else bad.push(`${what} is read as "${name}"`);
      continue;
    }
    hidden++;
    const { object } = await session.send('DOM.resolveNode', { nodeId });
    const { result } = await session.send('Runtime.callFunctionOn', {
      objectId: object.objectId, returnByValue: true,
      functionDeclaration: 'function () { return [this.getAttribute("aria-label"), ...[...(this.labels || [])].map((l) => l.textContent), this.tagName === "BUTTON" ? this.textContent : ""].join(" "); }',
    });
    if (!/[A-Za-z]/.test(result.value || '')) bad.push(`${what} (hidden) has no label`);
  }
  assert.deepEqual(bad, [], `${when}: controls without a name a screen reader reads`);
  log(`${when}: ${read + hidden} controls, each with an accessible name (${read} read from the accessibility tree, ${hidden} hidden now)`);
}

async function shot2(p, name) { await p.screenshot({ path: path.join(SHOTS, name) }); log(`screenshot ${name}`); }

// ---------------------------------------------------------------- geometry
const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1]);
function nearest(line, p) {
  let best = Infinity, at = null, k = -1;
  line.forEach((q, i) => { const d = dist(q, p); if (d < best) { best = d; at = q; k = i; } });
  return { d: best, at, k };
}
// The natural cubic spline through a stroke's [t, x, y] points over t, at `samples` uniform times
// from the first to the last: written here from the first derivatives (Hermite form), apart from
// the server's (src/spline.cpp: second derivatives), to check the demonstration it answers.
function splineResample(stroke, samples) {
  const n = stroke.length, t = stroke.map((q) => q[0]);
  const h = []; for (let i = 0; i + 1 < n; i++) h.push(t[i + 1] - t[i]);
  const out = Array.from({ length: samples }, () => []);
  for (const c of [1, 2]) {
    const y = stroke.map((q) => q[c]);
    const d = h.map((hi, i) => (y[i + 1] - y[i]) / hi);
    // slopes m: 2 m0 + m1 = 3 d0; h(i) m(i-1) + 2 (h(i-1) + h(i)) m(i) + h(i-1) m(i+1) =
    // 3 (h(i) d(i-1) + h(i-1) d(i)); m(n-2) + 2 m(n-1) = 3 d(n-2) (zero second derivative at the ends)
    const a = [], b = [], e = [], r = [];
    a[0] = 0; b[0] = 2; e[0] = 1; r[0] = 3 * d[0];
    for (let i = 1; i < n - 1; i++) { a[i] = h[i]; b[i] = 2 * (h[i - 1] + h[i]); e[i] = h[i - 1]; r[i] = 3 * (h[i] * d[i - 1] + h[i - 1] * d[i]); }
    a[n - 1] = 1; b[n - 1] = 2; e[n - 1] = 0; r[n - 1] = 3 * d[n - 2];
    for (let i = 1; i < n; i++) { const w = a[i] / b[i - 1]; b[i] -= w * e[i - 1]; r[i] -= w * r[i - 1]; }
    const m = new Array(n); m[n - 1] = r[n - 1] / b[n - 1];
    for (let i = n - 2; i >= 0; i--) m[i] = (r[i] - e[i] * m[i + 1]) / b[i];
    for (let k = 0, i = 0; k < samples; k++) {
      const x = k === samples - 1 ? t[n - 1] : t[0] + (t[n - 1] - t[0]) * k / (samples - 1);
      while (i < n - 2 && x > t[i + 1]) i++;
      const u = (x - t[i]) / h[i], u2 = u * u, u3 = u2 * u;
      out[k].push((2 * u3 - 3 * u2 + 1) * y[i] + (u3 - 2 * u2 + u) * h[i] * m[i] + (-2 * u3 + 3 * u2) * y[i + 1] + (u3 - u2) * h[i] * m[i + 1]);
    }
  }
  return out;
}
// A sweeping stroke: start -> object -> dustpan, two quadratic Bezier arcs bulging by b1, b2
// (fractions of each segment's length, to the left of travel), n points per arc.
function sweep(S, O, D, b1, b2, n = 24) {
  const arc = (A, B, bulge, first) => {
    const m = [(A[0] + B[0]) / 2, (A[1] + B[1]) / 2];
    const d = [B[0] - A[0], B[1] - A[1]];
    const c = [m[0] - d[1] * bulge, m[1] + d[0] * bulge];
    const pts = [];
    for (let i = first ? 0 : 1; i <= n; i++) {
      const s = i / n, u = 1 - s;
      pts.push([u * u * A[0] + 2 * u * s * c[0] + s * s * B[0], u * u * A[1] + 2 * u * s * c[1] + s * s * B[1]]);
    }
    return pts;
  };
  return arc(S, O, b1, true).concat(arc(O, D, b2, false));
}

// ---------------------------------------------------------------- the page
async function main() {
  mkdirSync(SHOTS, { recursive: true });
  const url = await startServer();
  log(`server at ${url}`);

  userDataDir = mkdtempSync(path.join(tmpdir(), 'tpgmm-studio-chromium-'));
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1440, height: 900 },
    deviceScaleFactor: 1,
    acceptDownloads: true,
  });
  const page = context.pages()[0] || await context.newPage();
  activePage = page;
  const cdp = await context.newCDPSession(page);
  if (THROTTLE > 1) {
    await cdp.send('Emulation.setCPUThrottlingRate', { rate: THROTTLE });
    log(`the page's CPU throttled ${THROTTLE}x (CDP Emulation.setCPUThrottlingRate)`);
  }
  const pageErrors = [];
  // what the page sends: every stroke's points, and a JSON content type on every body (the
  // server refuses other API bodies with 415)
  page.on('request', (r) => {
    if (r.method() !== 'POST' && r.method() !== 'PUT') return;
    const type = r.headers()['content-type'];
    if (type !== 'application/json') pageErrors.push(`${r.method()} ${r.url()} sent Content-Type ${JSON.stringify(type)}`);
    if (r.url().endsWith('/api/demonstration')) { const b = r.postDataJSON(); sentStrokes.set(b.name, b); }
  });
  page.on('pageerror', (e) => pageErrors.push(e.message));
  // the browser logs every 4xx/5xx answer as 'Failed to load resource'; the failing requests below are meant
  page.on('console', (m) => { if (m.type() === 'error' && !m.text().startsWith('Failed to load resource')) pageErrors.push(`console: ${m.text()}`); });
  page.on('dialog', (d) => d.accept());
  // concurrency of /api/reproduce as the browser sees it
  let reproInFlight = 0, reproMaxInFlight = 0, reproCount = 0;
  page.on('request', (r) => { if (r.url().endsWith('/api/reproduce')) { reproCount++; reproInFlight++; reproMaxInFlight = Math.max(reproMaxInFlight, reproInFlight); } });
  const reproDone = (r) => { if (r.url().endsWith('/api/reproduce')) reproInFlight--; };
  page.on('requestfinished', reproDone);
  page.on('requestfailed', reproDone);

  await page.goto(url);
  await page.waitForFunction(() => window.studioState && window.studioState.info && window.studioState.idle);
  const info = (await page.evaluate(() => window.studioState)).info;
  const techniques = info.techniques.map((t) => t.name);
  log(`page up; techniques ${techniques.join(', ')}`);
  assert.ok(techniques.length >= 3, 'the registry lists the techniques');
  const methodOptions = await page.$$eval('#method option', (os) => os.map((o) => o.value));
  assert.deepEqual(methodOptions, techniques, 'the page lists every technique of /api/info');

  const S = () => page.evaluate(() => window.studioState);
  const idle = () => page.waitForFunction(() => window.studioState.idle, null, { timeout: 20000 });
  const toClient = (p) => page.evaluate(([x, y]) => window.studioView.worldToClient(x, y), p);
  const shot = async (name) => { await page.screenshot({ path: path.join(SHOTS, name) }); log(`screenshot ${name}`); };
  // wait until the drawn reproduction is the one for the page's current markers
  const reproductionCurrent = () => page.waitForFunction(() => {
    const s = window.studioState;
    if (!s.idle || !s.reproduction) return false;
    return JSON.stringify(s.reproduction.markers) === JSON.stringify(s.markers);
  }, null, { timeout: 20000 });

  // A marker dragged to world point `to`: by its body, a stroke-start marker by its move grip (its
  // body starts strokes), the grip taken at its centre and moved by the same offset.
  async function dragMarker(key, to, { hold = null } = {}) {
    const s = await S();
    const kind = s.task.frames.find((f) => f.name === key).kind;
    let from = await toClient(s.markers[key].at);
    let target = await toClient(to);
    if (kind === 'stroke-start') {
      await idle();
      const g = await page.locator(`[data-testid="marker-${key}-grip"]`).boundingBox();
      const grip = [g.x + g.width / 2, g.y + g.height / 2];
      target = [target[0] + grip[0] - from[0], target[1] + grip[1] - from[1]];
      from = grip;
    }
    await page.mouse.move(from[0], from[1]);
    await page.mouse.down();
    await page.mouse.move(target[0], target[1], { steps: 12 });
    if (hold) await hold();
    await page.mouse.up();
    const after = (await S()).markers[key].at;
    assert.ok(dist(after, to) < 0.004, `${key} marker dragged to ${to} (is at ${after})`);
  }
  // The page draws its markers anew on every change (renderMarkers replaces their elements), so
  // a handle's box read while it redraws can come back null (seen once in a run of this test:
  // TypeError at handle.x): wait until the page is idle and read it again.
  async function handleBox(key) {
    for (let k = 0; k < 50; k++) {
      await idle();
      const box = await page.locator(`[data-testid=marker-${key}-handle]`).boundingBox();
      if (box) return box;
      handleRetries++;
      await new Promise((r) => setTimeout(r, 20));
    }
    throw new Error(`the ${key} marker's handle has no box on the page`);
  }
  async function turnMarker(key, angle) {
    const handle = await handleBox(key);
    const s = await S();
    const at = s.markers[key].at;
    const target = await toClient([at[0] + 0.25 * Math.cos(angle), at[1] + 0.25 * Math.sin(angle)]);
    await page.mouse.move(handle.x + handle.width / 2, handle.y + handle.height / 2);
    await page.mouse.down();
    await page.mouse.move(target[0], target[1], { steps: 8 });
    await page.mouse.up();
    const got = (await S()).markers[key].angle;
    assert.ok(Math.abs(Math.atan2(Math.sin(got - angle), Math.cos(got - angle))) < 0.03, `${key} turned to ${angle} (is ${got})`);
  }
  // Press at client point c[0], move through c[1..], release: event k carries the timestamp
  // T0 + k STROKE_DT. Event k is sent once that time has passed (a timestamp never lies in the
  // future, as with a real mouse); when the machine is slow it arrives late, but its time and
  // position are what the stroke says. touch: the same as a finger (CDP Input.dispatchTouchEvent
  // touchStart, touchMove, touchEnd: Playwright's page.touchscreen only taps) on a page of a
  // context with hasTouch.
  async function strokeThrough(c, { shift = false, touch = false, session = cdp, pg = page } = {}) {
    const T0 = Date.now();
    const at = async (k) => {
      const wait = T0 + k * STROKE_DT - Date.now();
      if (wait > 0) await new Promise((r) => setTimeout(r, wait));
      return (T0 + k * STROKE_DT) / 1000;
    };
    if (touch) {
      for (let k = 0; k < c.length; k++) {
        const timestamp = await at(k);
        await session.send('Input.dispatchTouchEvent', { type: k ? 'touchMove' : 'touchStart', timestamp,
          touchPoints: [{ x: c[k][0], y: c[k][1], id: 1, radiusX: 1, radiusY: 1, force: 1 }] });
      }
      await session.send('Input.dispatchTouchEvent', { type: 'touchEnd', touchPoints: [], timestamp: await at(c.length) });
      return;
    }
    const send = async (type, p, k, buttons) => {
      const timestamp = await at(k);
      await session.send('Input.dispatchMouseEvent', {
        type, x: p[0], y: p[1], timestamp, modifiers: shift ? 8 : 0,
        button: type === 'mouseMoved' && !buttons ? 'none' : 'left', buttons, clickCount: type === 'mouseMoved' ? 0 : 1,
      });
    };
    await send('mouseMoved', c[0], 0, 0);
    await send('mousePressed', c[0], 0, 1);
    for (let k = 1; k < c.length; k++) await send('mouseMoved', c[k], k, 1);
    await send('mouseReleased', c[c.length - 1], c.length, 0);
    await pg.mouse.move(c[c.length - 1][0], c[c.length - 1][1]);  // playwright's mouse is there too
  }
  async function drawStroke(points, { shift = false } = {}) {
    const before = (await S()).demos.length;
    const c = [];
    for (const p of points) c.push(await toClient(p));
    await strokeThrough(c, { shift });
    await page.waitForFunction((n) => window.studioState.demos.length === n + 1 || (window.studioState.message || {}).kind === 'error', before, { timeout: 10000 });
    await idle();
    const s = await S();
    assert.equal(s.demos.length, before + 1, `the stroke became a demonstration (message: ${JSON.stringify(s.message)})`);
    return s.demos[s.demos.length - 1];
  }
  // place the markers by dragging, then draw start -> object -> dustpan
  async function demonstrate(situation, shape, opts) {
    const { start, object, dustpan } = situation;
    await dragMarker('object', object);
    await dragMarker('start', start);
    await dragMarker('dustpan', dustpan);
    // a person starts the stroke beside the start marker (pressing on it would move it), or on
    // it with Shift held
    const begin = opts && opts.shift ? start : [start[0] - 0.05, start[1] - 0.04];
    const drawn = sweep(begin, object, dustpan, shape[0], shape[1]);
    const demo = await drawStroke(drawn, opts);
    const s = await S();
    // what the page sent is what was drawn: one point per event, at its event's time
    const sent = sentStrokes.get(demo.name).stroke;
    assert.equal(sent.length, drawn.length, `${demo.name}: one stroke point per mouse event`);
    let offset = 0;
    sent.forEach((q, k) => {
      checkEventTime(q[0], k, `${demo.name}: point ${k + 1}`);
      offset = Math.max(offset, dist([q[1], q[2]], drawn[k]));
    });
    assert.ok(offset < POS_TOL, `${demo.name}: the sent points are the drawn ones (max offset ${offset})`);
    const spline = splineResample(sent, SAMPLES);
    const splineDev = Math.max(...spline.map((p, k) => dist(p, demo.y[k])));
    assert.ok(splineDev < SPLINE_TOL, `${demo.name}: the demonstration is the spline of the sent points (max deviation ${splineDev})`);
    log(`${demo.name}: ${sent.length} points over ${sent[sent.length - 1][0]} ms, max offset ${offset.toExponential(1)} from the drawn points, spline ${splineDev.toExponential(1)}`);
    // snapping: start to the stroke's first sample, dustpan to its last; the object stays
    assert.ok(dist(s.markers.start.at, begin) < 0.01, `start snapped to the stroke's start (${s.markers.start.at} vs ${begin})`);
    assert.ok(dist(s.markers.dustpan.at, dustpan) < 0.01, `dustpan snapped to the stroke's end (${s.markers.dustpan.at} vs ${dustpan})`);
    assert.ok(dist(s.markers.object.at, object) < 0.004, 'the object marker stays');
    assert.equal(demo.y.length, SAMPLES, 'resampled to 200 samples');
    assert.equal(demo.t[0], 0); assert.equal(demo.t[SAMPLES - 1], 1);
    assert.equal(demo.frames.length, 3);
    assert.ok(dist(demo.frames[1].b, s.markers.object.at) < 1e-12, 'the object frame is the object marker');
    assert.ok(dist(demo.y[0], begin) < 0.01 && dist(demo.y[SAMPLES - 1], dustpan) < 0.01, 'the demonstration runs from the stroke start to its end');
    return demo;
  }
  function checkPasses(repro, markers, label) {
    const m = repro.mean;
    const dStart = dist(m[0], markers.start.at), dEnd = dist(m[m.length - 1], markers.dustpan.at);
    const near = nearest(m, markers.object.at);
    log(`${label}: start ${dStart.toFixed(4)}, object ${near.d.toFixed(4)} (sample ${near.k + 1}), dustpan ${dEnd.toFixed(4)}`);
    numbers[label] = { start: dStart, object: near.d, dustpan: dEnd };
    const b = BOUNDS[label];
    assert.ok(dStart < b.start, `${label}: the reproduction starts within ${b.start} of the start marker (${dStart})`);
    assert.ok(near.d < b.object, `${label}: the reproduction passes within ${b.object} of the object (${near.d})`);
    assert.ok(dEnd < b.dustpan, `${label}: the reproduction ends within ${b.dustpan} of the dustpan (${dEnd})`);
    return near;
  }

  // ------------------------------------------------------------ 1. four demonstrations
  const situations = [
    { start: [-0.95, -0.35], object: [-0.15, 0.30], dustpan: [0.85, -0.20] },
    { start: [-0.85, -0.05], object: [0.10, 0.42], dustpan: [0.95, -0.40] },
    { start: [-1.05, -0.50], object: [0.00, 0.12], dustpan: [0.75, -0.05] },
    { start: [-0.80, -0.20], object: [0.25, 0.30], dustpan: [1.00, -0.15] },
  ];
  const shapes = [[0.18, 0.22], [0.10, 0.30], [0.25, 0.15], [0.15, 0.25]];
  await turnMarker('start', 0.3);
  await turnMarker('dustpan', 2.9);
  await dragMarker('object', situations[0].object);
  await shot('01-markers.png');
  for (let i = 0; i < 4; i++) {
    await demonstrate(situations[i], shapes[i], { shift: i % 2 === 0 });
    log(`demonstration ${i + 1} drawn`);
  }
  let s = await S();
  assert.deepEqual(s.demos.map((d) => d.status), ['new', 'new', 'new', 'new']);
  await shot('02-demonstrations.png');

  // ------------------------------------------------------------ 2. learn, reproduce
  assert.equal(await page.inputValue('#k'), '4', 'K defaults to 4 (the paper\'s)');
  await page.click('#learn');
  await page.waitForFunction(() => window.studioState.skill !== null, null, { timeout: 20000 });
  await reproductionCurrent();
  s = await S();
  assert.equal(s.skill.model.priors.length, 4, 'K = 4');
  assert.deepEqual(s.demos.map((d) => d.status), ['learned', 'learned', 'learned', 'learned']);
  // the page's eq. 17 errors are the tool's: `tpgmm evaluate` of the page's skill, and `tpgmm fit`
  // + `tpgmm evaluate` from the same demonstrations
  const toolDir = mkdtempSync(path.join(tmpdir(), 'tpgmm-studio-tool-'));
  dirsToRemove.push(toolDir);
  const learnedFile = path.join(toolDir, 'learned.json'), pageSkillFile = path.join(toolDir, 'page.skill.json');
  const toolSkillFile = path.join(toolDir, 'tool.skill.json');
  writeFileSync(learnedFile, JSON.stringify({ format: 'tpgmm.demonstrations', version: 1, dim: 2, frames: 3,
    demos: s.demos.map(({ name, t, y, frames }) => ({ name, t, y, frames })) }));
  writeFileSync(pageSkillFile, JSON.stringify(s.skill));
  execFileSync(TOOL, ['fit', learnedFile, '-k', '4', '--reg', await page.inputValue('#reg'), '-o', toolSkillFile, '-q']);
  const smooth = await page.inputValue('#smooth');
  const toolErrors = (file) => JSON.parse(execFileSync(TOOL, ['evaluate', file, learnedFile, '--format', 'json', '--smooth', smooth], { encoding: 'utf8' })).demos;
  const ofPageSkill = toolErrors(pageSkillFile), ofToolSkill = toolErrors(toolSkillFile);
  s.demos.forEach((d, i) => {
    assert.equal(ofPageSkill[i].name, d.name);
    assert.ok(Math.abs(d.error - ofPageSkill[i].error) <= TOOL_TOL, `${d.name}: the page's error ${d.error} is tpgmm evaluate's ${ofPageSkill[i].error}`);
    assert.ok(Math.abs(d.error - ofToolSkill[i].error) <= TOOL_TOL, `${d.name}: the page's error ${d.error} is tpgmm fit + evaluate's ${ofToolSkill[i].error}`);
  });
  log(`learned: eq. 17 errors ${s.demos.map((d) => d.error.toFixed(6)).join(', ')} (tpgmm fit + evaluate: largest difference ${Math.max(...s.demos.map((d, i) => Math.abs(d.error - ofToolSkill[i].error))).toExponential(1)})`);
  numbers.learned = s.demos.map((d) => d.error);
  s.demos.forEach((d) => assert.ok(d.error < ERR_LEARNED, `${d.name}: eq. 17 error ${d.error} below ${ERR_LEARNED} (measured + 25 %)`));
  assert.equal(s.reproduction.mean.length, SAMPLES);
  assert.equal(s.reproduction.products.length, 4, 'four product Gaussians');
  assert.equal(await page.locator('[data-testid^=product-]').count(), 4, 'the product Gaussians are drawn');
  assert.ok(await page.locator('.repro-ellipse').count() >= 19, 'GMR ellipses along the reproduction');
  // a new situation inside the demonstrated ones: drag every marker there
  const fresh = { start: [-0.9, -0.3], object: [0.05, 0.3], dustpan: [0.9, -0.2] };
  await dragMarker('start', fresh.start);
  await dragMarker('dustpan', fresh.dustpan);
  await dragMarker('object', fresh.object);
  await reproductionCurrent();
  s = await S();
  const before = checkPasses(s.reproduction, s.markers, 'new situation');
  // the line drawn is the reproduction in the state
  const drawn = await page.getAttribute('[data-testid=repro-path]', 'd');
  const firstDrawn = drawn.slice(1).split('L')[0].split(',').map(Number);
  assert.ok(dist(firstDrawn, s.reproduction.mean[0]) < 1e-4, 'the drawn line is the reproduction');
  await shot('03-learned.png');

  // ------------------------------------------------------------ 3. drag the object: live reproduction
  const moved = [fresh.object[0] + 0.18, fresh.object[1] - 0.12];
  const countBefore = reproCount;
  reproMaxInFlight = 0;
  let mid = null;
  await dragMarker('object', moved, {
    hold: async () => {
      // while the mouse is still down, the reproduction has followed
      await page.waitForFunction((m) => {
        const r = window.studioState.reproduction;
        return r && Math.hypot(r.markers.object.at[0] - m[0], r.markers.object.at[1] - m[1]) < 1e-3;
      }, moved, { timeout: 5000 });
      mid = (await S()).reproduction;
    },
  });
  assert.ok(mid, 'the reproduction updated while the marker was held');
  await reproductionCurrent();
  s = await S();
  const after = checkPasses(s.reproduction, s.markers, 'object dragged');
  const delta = [moved[0] - fresh.object[0], moved[1] - fresh.object[1]];
  const shift = [after.at[0] - before.at[0], after.at[1] - before.at[1]];
  const along = (shift[0] * delta[0] + shift[1] * delta[1]) / Math.hypot(...delta);
  log(`object moved by ${Math.hypot(...delta).toFixed(3)}; the nearest sample moved ${along.toFixed(3)} along it; ${reproCount - countBefore} reproduce requests, at most ${reproMaxInFlight} in flight; the last: ${s.reproduction.ms.toFixed(2)} ms in the server, ${s.reproduction.roundTrip.toFixed(1)} ms round trip`);
  assert.ok(along > 0.6 * Math.hypot(...delta), `the reproduction's point nearest the object follows it (${along} of ${Math.hypot(...delta)})`);
  assert.ok(reproMaxInFlight <= 1, `at most one reproduce request in flight (saw ${reproMaxInFlight})`);
  assert.ok(reproCount - countBefore >= 2, 'several reproductions during one drag');
  await shot('04-object-dragged.png');

  // ------------------------------------------------------------ 3b. play: the skill under the LQT controller
  // The page runs the closed loop one control sample per animation frame over the server's plan
  // (POST /api/control). Nothing below depends on the machine's speed: the first run waits for the
  // sample count the page reaches by itself; the others step the loop by sample count
  // (studioView.playClock('manual') + playStep(n)), so the push and the object's move happen at
  // fixed samples and every number is the same in every run.
  const controlBodies = [];
  let controlInFlight = 0, controlMaxInFlight = 0;
  page.on('request', (r) => {
    if (!r.url().endsWith('/api/control')) return;
    controlBodies.push(r.postDataJSON());
    controlInFlight++; controlMaxInFlight = Math.max(controlMaxInFlight, controlInFlight);
  });
  const controlDone = (r) => { if (r.url().endsWith('/api/control')) controlInFlight--; };
  page.on('requestfinished', controlDone);
  page.on('requestfailed', controlDone);
  const controlDirect = async (body) => {
    const res = await fetch(new URL('api/control', url), { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
    assert.equal(res.status, 200, 'a direct /api/control');
    return res.json();
  };
  // the page's loop, written again: x <- A x + B (-K_k x + f_k) from sample k0 + j on
  const runLaw = (a, x0, from, to) => {
    const xs = [x0.slice()];
    for (let k = from; k < to; k++) {
      const j = k - a.k0, x = xs[xs.length - 1];
      const u = a.lqt.f[j].map((fi, i) => fi - a.lqt.K[j][i].reduce((v, kc, c) => v + kc * x[c], 0));
      xs.push(a.A.map((row, r) => row.reduce((v, ac, c) => v + ac * x[c], 0) + a.B[r].reduce((v, bc, c) => v + bc * u[c], 0)));
    }
    return xs;
  };
  const maxDiff = (a, b) => Math.max(...a.map((row, k) => Math.max(...row.map((v, i) => Math.abs(v - b[k][i])))));
  const pos = (x) => [x[0], x[1]];
  const playStep = (n) => page.evaluate((m) => window.studioView.playStep(m), n);
  const playing = () => page.waitForFunction(() => (window.studioState.play || {}).status === 'playing', null, { timeout: 20000 });

  // A. undisturbed, on the page's own clock: the executed path is the plan
  assert.equal(await page.textContent('#play'), '▶ Play', 'the Play button');
  await page.click('#play');
  await page.waitForFunction(() => (window.studioState.play || {}).status === 'done', null, { timeout: 120000 });
  await idle();
  s = await S();
  let pl = s.play;
  assert.equal(await page.textContent('#play'), '▶ Play', 'Play again once it ended');
  assert.equal(pl.executed.length, SAMPLES, 'one executed state per sample');
  assert.equal(controlBodies.length, 1, 'one /api/control request for a play without moved markers');
  const bodyA = controlBodies[0];
  assert.deepEqual([bodyA.order, bodyA.r, bodyA.samples, bodyA.k0, bodyA.x0], [2, 1e-3, SAMPLES, undefined, undefined]);
  const planA = await controlDirect(bodyA);
  assert.deepEqual(pl.plan.x, planA.lqt.x, 'the plan the page holds is /api/control\'s answer');
  assert.deepEqual(s.reproduction.mean, planA.mean, 'the reproduction drawn behind is the answer\'s GMR');
  const execA = maxDiff(pl.executed, planA.lqt.x);
  numbers.playPlan = execA;
  log(`play, undisturbed: ${pl.executed.length} samples, the executed states from /api/control's x within ${execA.toExponential(1)}; ends ${dist(pos(pl.executed[SAMPLES - 1]), s.markers.dustpan.at).toFixed(4)} from the dustpan`);
  assert.ok(execA < PLAY_TOL, `undisturbed, the executed states are the plan's x (max difference ${execA}, tolerance ${PLAY_TOL})`);
  assert.equal(await page.locator('[data-testid=exec-path]').count(), 1, 'the executed path stays drawn');
  assert.equal(await page.locator('[data-testid=play-point]').count(), 0, 'no point once it ended');

  // B. a push at sample 60: grab the point, pull it across the path, hold it 10 samples, release
  await page.evaluate(() => window.studioView.playClock('manual'));
  await page.click('#play');
  await playing();
  assert.equal(await playStep(PUSH_AT), PUSH_AT);
  s = await S();
  pl = s.play;
  assert.ok(maxDiff(pl.executed, planA.lqt.x.slice(0, PUSH_AT + 1)) < PLAY_TOL, 'the same plan again up to the push');
  const grabAt = pos(pl.x);
  const tangent = [planA.mean[PUSH_AT + 1][0] - planA.mean[PUSH_AT - 1][0], planA.mean[PUSH_AT + 1][1] - planA.mean[PUSH_AT - 1][1]];
  const nAlong = Math.hypot(...tangent);
  const pushTo = [grabAt[0] - PUSH * tangent[1] / nAlong, grabAt[1] + PUSH * tangent[0] / nAlong];  // to the left of travel
  const c0 = await toClient(grabAt), c1 = await toClient(pushTo);
  await page.mouse.move(c0[0], c0[1]);
  await page.mouse.down();
  await page.mouse.move(c1[0], c1[1], { steps: 6 });
  await playStep(HOLD);
  s = await S();
  assert.ok(s.play.held, 'the point is held');
  assert.ok(dist(pos(s.play.x), pushTo) < 1e-3, `held where the pointer is (${pos(s.play.x)} vs ${pushTo})`);
  await shot('10-play-push.png');
  await page.mouse.up();
  const released = PUSH_AT + HOLD;
  await playStep(SAMPLES);
  await idle();
  s = await S();
  pl = s.play;
  assert.equal(pl.status, 'done');
  assert.equal(pl.plans, 1, 'a push needs no new plan');
  assert.equal(controlBodies.length, 2, 'one request for this play');
  const heldSamples = pl.pushed.map((h, k) => (h ? k : -1)).filter((k) => k >= 0);
  assert.deepEqual(heldSamples, Array.from({ length: HOLD + 1 }, (_, i) => PUSH_AT + i), 'held from the push to the release');
  for (let k = PUSH_AT + 1; k <= released; k++) assert.deepEqual(pl.executed[k].slice(2), [0, 0], `held at sample ${k}: at rest`);
  // after the release, the same law from the released state
  const afterRelease = runLaw(planA, pl.executed[released], released, SAMPLES - 1);
  const lawDiff = maxDiff(pl.executed.slice(released), afterRelease);
  const offRepro = (k) => dist(pos(pl.executed[k]), planA.mean[k]);
  const push = { atRelease: offRepro(released), later20: offRepro(released + 20), later40: offRepro(released + 40), end: offRepro(SAMPLES - 1), law: lawDiff };
  numbers.playPush = push;
  log(`play, pushed ${PUSH} at sample ${PUSH_AT + 1} and held ${HOLD}: ${push.atRelease.toFixed(4)} off the reproduction at the release, ${push.later20.toFixed(4)} 20 samples later, ${push.later40.toFixed(4)} 40 later, ${push.end.toFixed(4)} at the end; after the release the page's law within ${lawDiff.toExponential(1)} of the same gains run here`);
  assert.ok(lawDiff < PLAY_TOL, `after the release the same gains from the released state (${lawDiff})`);
  assert.ok(push.atRelease > 0.8 * PUSH, `the executed path deviates (${push.atRelease} off the reproduction)`);
  assert.ok(push.later20 < PUSH_BOUNDS.later20 && push.later20 < 0.1 * push.atRelease, `it returns: ${push.later20} off 20 samples after the release (bound ${PUSH_BOUNDS.later20}; ${push.atRelease} at the release)`);
  assert.ok(push.end < PUSH_BOUNDS.end, `it ends on the reproduction (${push.end} off, bound ${PUSH_BOUNDS.end})`);
  await shot('11-play-pushed.png');

  // C. the object dragged during play, at sample 30: the page asks for the new plan and follows it
  await page.click('#play');
  await playing();
  await playStep(MOVE_AT);
  const movedBefore = controlBodies.length;
  controlMaxInFlight = 0;
  const newObject = [0.05, 0.38];
  await dragMarker('object', newObject);
  await page.waitForFunction(() => {
    const st = window.studioState;
    return st.idle && st.play && st.play.plan && JSON.stringify(st.play.plan.markers) === JSON.stringify(st.markers);
  }, null, { timeout: 20000 });
  s = await S();
  pl = s.play;
  const sentC = controlBodies.slice(movedBefore);  // during the drag
  assert.ok(sentC.length >= 1, 'a new /api/control request for the moved object');
  assert.ok(controlMaxInFlight <= 1, `at most one /api/control request in flight (saw ${controlMaxInFlight})`);
  for (const b of sentC) {
    assert.equal(b.k0, MOVE_AT, 'each from the sample reached');
    assert.deepEqual(b.x0, pl.executed[MOVE_AT], 'and the state there');
  }
  assert.equal(pl.plan.k0, MOVE_AT);
  assert.ok(dist(pl.plan.markers.object.at, newObject) < 0.004, 'the plan is the moved object\'s');
  assert.ok(dist(s.reproduction.markers.object.at, newObject) < 0.004, 'and so is the reproduction drawn behind');
  const planC = await controlDirect(sentC[sentC.length - 1]);
  assert.deepEqual(pl.plan.x, planC.lqt.x, 'the plan the page holds is /api/control\'s answer');
  await playStep(SAMPLES);
  await idle();
  s = await S();
  pl = s.play;
  assert.equal(pl.status, 'done');
  const execC = maxDiff(pl.executed.slice(MOVE_AT), planC.lqt.x);
  const nearNew = nearest(pl.executed.map(pos), newObject), nearOld = nearest(planA.lqt.x.map(pos), newObject);
  const nearRepro = nearest(planC.mean, newObject);
  numbers.playMoved = { requests: sentC.length, plan: execC, object: nearNew.d, before: nearOld.d, reproduction: nearRepro.d };
  log(`play, object moved to ${newObject} at sample ${MOVE_AT + 1}: ${sentC.length} /api/control requests, at most ${controlMaxInFlight} in flight; the executed path passes ${nearNew.d.toFixed(4)} from the new object (sample ${nearNew.k + 1}; the unmoved plan ${nearOld.d.toFixed(4)}, the new reproduction ${nearRepro.d.toFixed(4)}) and is the new plan within ${execC.toExponential(1)}`);
  assert.ok(execC < PLAY_TOL, `from the move on the executed states are the new plan's (${execC})`);
  assert.ok(nearNew.d < MOVED_BOUND, `the executed path passes within ${MOVED_BOUND} of the moved object (${nearNew.d})`);
  assert.ok(nearNew.d < 0.5 * nearOld.d, `closer to the moved object than the plan before the move (${nearNew.d} vs ${nearOld.d})`);
  await shot('12-play-object-moved.png');
  // Stop ends a play early and keeps its path
  await page.click('#play');
  await playing();
  await playStep(5);
  assert.equal(await page.textContent('#play'), '■ Stop', 'the button stops a play');
  await page.click('#play');
  s = await S();
  assert.equal(s.play.status, 'stopped');
  assert.equal(s.play.executed.length, 6, 'the path so far is kept');
  assert.equal(await playStep(5), 5, 'a stopped play does not go on');
  assert.equal(await page.textContent('#play'), '▶ Play');
  assert.equal(await page.locator('[data-testid=exec-path]').count(), 1, 'its path stays drawn');
  assert.equal(await page.locator('[data-testid=play-point]').count(), 0);
  await page.evaluate(() => window.studioView.playClock('frames'));

  // ------------------------------------------------------------ 4. a fifth demonstration elsewhere
  const fifth = { start: [-1.0, 0.2], object: [-0.25, 0.62], dustpan: [0.55, 0.05] };
  const demo5 = await demonstrate(fifth, [0.3, 0.1]);
  await idle();
  s = await S();
  const d5 = s.demos.find((d) => d.name === demo5.name);
  assert.equal(d5.status, 'new');
  const existingError = d5.error;
  assert.equal(typeof existingError, 'number');
  const listed = Number(await page.getAttribute(`[data-testid=demo-error-${demo5.name}]`, 'data-value'));
  assert.equal(listed, existingError, 'the list shows the existing skill\'s error on the new demonstration');
  log(`${demo5.name}: the existing skill's error ${existingError.toFixed(4)}`);
  numbers.fifth = existingError;
  await reproductionCurrent();
  await shot('05-fifth-demonstration.png');
  const baseSkill = JSON.stringify(s.skill);

  // ------------------------------------------------------------ 5. compare every technique + batch
  await page.click('#compare');
  await page.waitForSelector('[data-testid=compare-result]:not(.hidden)', { timeout: 30000 });
  await reproductionCurrent();
  s = await S();
  assert.ok(s.compare, 'comparison shown');
  const keys = s.compare.entries.map((e) => e.key);
  assert.deepEqual(keys, ['existing', ...techniques, 'batch']);
  const cell = async (demo, key) => Number(await page.getAttribute(`[data-testid=cmp-${demo}-${key}]`, 'data-value'));
  assert.equal(await cell(demo5.name, 'existing'), existingError, 'the table\'s existing column');
  const compared = {};
  assert.equal(s.compare.entries[0].error, null, `the existing skill evaluated (${s.compare.entries[0].error})`);
  for (const key of [...techniques, 'batch']) {
    const e = s.compare.entries.find((x) => x.key === key);
    assert.equal(e.error, null, `${key} ran (${e.error})`);
    compared[key] = await cell(demo5.name, key);
    log(`compare: ${key} error on ${demo5.name} ${compared[key].toFixed(4)} (existing ${existingError.toFixed(4)}), ${e.ms.toFixed(0)} ms`);
    assert.ok(compared[key] < existingError, `${key}: the added demonstration's error in the table (${compared[key]}) falls below the existing skill's (${existingError})`);
    assert.ok(e.reproduction && e.reproduction.mean.length === SAMPLES, `${key}: its reproduction is drawn`);
    assert.equal(await page.locator(`[data-testid=compare-path-${key}]`).count(), 1, `${key}: overlaid line`);
    assert.equal(await page.locator(`[data-testid=legend-${key}]`).count(), 1, `${key}: in the legend`);
  }
  for (const d of s.compare.learnedNames) assert.ok(Number.isFinite(await cell(d, 'batch')), `learned row ${d}`);
  await shot('06-compare.png');
  await checkTheFit(page, keys.length + 1);
  await checkAccessibleNames(page, cdp, 'with the comparison shown');
  await page.click('#compare-close');

  // ------------------------------------------------------------ 6. add by each technique, undo
  for (const key of techniques) {
    await page.selectOption('#method', key);
    const hist = (await S()).history.length;
    await page.click('#add');
    await page.waitForFunction((n) => window.studioState.history.length === n + 1 || (window.studioState.message || {}).kind === 'error', hist, { timeout: 30000 });
    await idle();
    s = await S();
    assert.equal(s.history.length, hist + 1, `added by ${key} (message: ${JSON.stringify(s.message)})`);
    const h = s.history[s.history.length - 1];
    assert.ok(h.method.includes(key) && h.demos.includes(demo5.name) && Number.isFinite(h.ms), `history entry ${JSON.stringify(h)}`);
    const row = s.demos.find((d) => d.name === demo5.name);
    assert.equal(row.status, 'added');
    assert.ok(row.error < existingError, `${key}: error ${row.error} below the existing skill's ${existingError}`);
    assert.ok(Math.abs(row.error - compared[key]) < 1e-9, `${key}: the same skill as in the comparison (${row.error} vs ${compared[key]})`);
    assert.notEqual(JSON.stringify(s.skill), baseSkill);
    log(`add by ${key}: error ${row.error.toFixed(4)}, ${h.ms.toFixed(0)} ms`);
    if (key === techniques[techniques.length - 1]) await shot('07-added.png');
    await page.click('#undo');
    await page.waitForFunction((n) => window.studioState.history.length === n, hist);
    await idle();
    s = await S();
    assert.equal(JSON.stringify(s.skill), baseSkill, `undo after ${key} restores the previous skill (same JSON)`);
    assert.equal(s.demos.find((d) => d.name === demo5.name).status, 'new');
  }

  // ------------------------------------------------------------ 7. keep one addition, save, tpgmm info
  const keep = techniques.includes('generative') ? 'generative' : techniques[0];
  await page.selectOption('#method', keep);
  await page.click('#add');
  await page.waitForFunction(() => window.studioState.history.length === 2, null, { timeout: 30000 });
  await idle();
  s = await S();
  const [download] = await Promise.all([page.waitForEvent('download'), page.click('#save-skill')]);
  const dl = mkdtempSync(path.join(tmpdir(), 'tpgmm-studio-dl-'));
  const file = path.join(dl, download.suggestedFilename());
  await download.saveAs(file);
  assert.deepEqual(JSON.parse(readFileSync(file, 'utf8')), s.skill, 'the downloaded file is the page\'s skill');
  const summary = JSON.parse(execFileSync(TOOL, ['info', file, '--format', 'json'], { encoding: 'utf8' }));
  log(`tpgmm info ${path.basename(file)}: K ${summary.K}, memory_demos ${summary.memory_demos}, sample_count ${summary.sample_count}`);
  assert.equal(summary.K, 4);
  assert.equal(summary.frames, 3);
  assert.equal(summary.dim, 2);
  assert.equal(summary.memory_demos, 5, 'the skill remembers the five demonstrations');
  assert.equal(summary.sample_count, 5 * SAMPLES);
  const [demosDownload] = await Promise.all([page.waitForEvent('download'), page.click('#save-demos')]);
  const demosFile = path.join(dl, demosDownload.suggestedFilename());
  await demosDownload.saveAs(demosFile);
  const savedDemos = JSON.parse(readFileSync(demosFile, 'utf8'));
  assert.equal(savedDemos.format, 'tpgmm.demonstrations');
  assert.equal(savedDemos.demos.length, 5);
  const savedSkill = s.skill;

  // ------------------------------------------------------------ 8. a failing request keeps everything
  const skillBefore = JSON.stringify(s.skill);
  const demosBefore = JSON.stringify(s.demos.map((d) => d.y));
  await page.fill('#k', '1000');
  await page.click('#learn');
  await page.waitForSelector('[data-testid=message]:not(.hidden)', { timeout: 10000 });
  await idle();
  const shown = await page.textContent('[data-testid=message-text]');
  const direct = await fetch(new URL('api/fit', url), {
    method: 'POST', headers: { 'Content-Type': 'application/json' },
    body: JSON.stringify({ demonstrations: { format: 'tpgmm.demonstrations', version: 1, dim: 2, frames: 3,
      demos: s.demos.map(({ name, t, y, frames }) => ({ name, t, y, frames })) }, k: 1000, reg: Number(await page.inputValue('#reg')) }),
  });
  const answer = await direct.json();
  log(`K = 1000: ${direct.status} ${JSON.stringify(answer.error)}; the page shows ${JSON.stringify(shown)}`);
  assert.equal(direct.status, 400);
  assert.equal(shown, answer.error, 'the page shows the server\'s message verbatim');
  assert.ok(await page.isVisible('[data-testid=message]'));
  s = await S();
  assert.equal(s.message.kind, 'error');
  assert.equal(s.demos.length, 5, 'the demonstrations are kept');
  assert.equal(JSON.stringify(s.demos.map((d) => d.y)), demosBefore);
  assert.equal(JSON.stringify(s.skill), skillBefore, 'the skill is kept');
  await shot('08-error.png');
  await page.fill('#k', '4');

  // a stroke whose request fails stays on the page and can be sent again
  await page.route('**/api/demonstration', (route) => route.fulfill({ status: 500, contentType: 'application/json', body: '{"error": "injected failure"}' }));
  const c = [];
  for (const p of sweep([-0.9, -0.1], [0.0, 0.2], [0.8, -0.1], 0.2, 0.2)) c.push(await toClient(p));
  await strokeThrough(c);
  await page.waitForFunction(() => window.studioState.strokes.some((x) => x.status === 'failed'));
  s = await S();
  assert.equal(await page.textContent('[data-testid=message-text]'), 'injected failure');
  assert.equal(s.demos.length, 5);
  await page.unroute('**/api/demonstration');
  await page.click('[data-testid^=stroke-retry-]');
  await page.waitForFunction(() => window.studioState.demos.length === 6 && window.studioState.strokes.length === 0);
  await idle();

  // ------------------------------------------------------------ 9. cancel a running addition
  // model addition by Nelder-Mead with no tolerance runs for minutes: cancel it from the page
  s = await S();
  const skillBeforeCancel = JSON.stringify(s.skill);
  const histBeforeCancel = s.history.length;
  await page.selectOption('#method', 'addition');
  await page.selectOption('[data-testid=option-optimizer]', 'neldermead');
  await page.fill('[data-testid=option-max_evaluations]', '1000000');
  await page.fill('[data-testid=option-ftol_rel]', '0');
  await page.fill('[data-testid=option-xtol_rel]', '0');
  await page.click('#add');
  await page.waitForSelector('#cancel:not(.hidden)');
  await page.waitForTimeout(300);
  await page.click('#cancel');
  await page.waitForFunction(() => window.studioState.jobs.length === 0, null, { timeout: 20000 });
  await idle();
  s = await S();
  log(`cancelled: the page says ${JSON.stringify(s.message)}`);
  assert.equal(s.message && s.message.text, 'addition cancelled', 'the server\'s 409 message is shown');
  assert.equal(JSON.stringify(s.skill), skillBeforeCancel, 'a cancelled addition leaves the skill');
  assert.equal(s.history.length, histBeforeCancel);
  assert.equal(s.demos.find((d) => d.name === 'demo06').status, 'new');

  // a demonstration is removed from the page by its button
  await page.click('[data-testid=demo-remove-demo06]');
  await idle();
  s = await S();
  assert.deepEqual(s.demos.map((d) => d.name), ['demo01', 'demo02', 'demo03', 'demo04', 'demo05'], 'demo06 removed');
  assert.equal(JSON.stringify(s.skill), skillBeforeCancel, 'removing a demonstration leaves the skill');

  // ------------------------------------------------------------ 10. files: upload, --dir save/overwrite/open
  const dir = mkdtempSync(path.join(tmpdir(), 'tpgmm-studio-dir-'));
  const second = await startServer(['--dir', dir], false);
  const page2 = await context.newPage();
  const dialogs = [];
  page2.on('dialog', (d) => { dialogs.push(d.message()); d.accept(); });
  page2.on('pageerror', (e) => pageErrors.push(e.message));
  await page2.goto(second.url);
  await page2.waitForFunction(() => window.studioState && window.studioState.info && window.studioState.idle);
  assert.ok(await page2.isVisible('[data-testid=server-files]'), 'with --dir the page shows the server\'s files');
  const S2 = () => page2.evaluate(() => window.studioState);
  const idle2 = () => page2.waitForFunction(() => window.studioState.idle, null, { timeout: 20000 });
  await page2.setInputFiles('#open-file', [demosFile]);
  await page2.waitForFunction(() => window.studioState.demos.length === 5);
  await page2.setInputFiles('#open-file', [file]);
  await page2.waitForFunction(() => window.studioState.skill !== null);
  await idle2();
  let s2 = await S2();
  assert.deepEqual(s2.skill, savedSkill, 'the uploaded skill');
  assert.deepEqual(s2.demos.map((d) => d.status), ['learned', 'learned', 'learned', 'learned', 'added'], 'states from the skill\'s history');
  assert.ok(s2.reproduction, 'the uploaded skill reproduces');
  await page2.fill('#server-name', 'sweep.skill.json');
  await page2.click('#server-save-skill');
  await page2.waitForSelector('[data-testid="server-file-sweep.skill.json"]');
  assert.equal(dialogs.length, 0, 'a new name needs no confirmation');
  await page2.click('#server-save-skill');
  await page2.waitForFunction(() => (window.studioState.message || {}).text === 'saved sweep.skill.json on the server');
  assert.equal(dialogs.length, 1, 'overwriting asks first');
  assert.match(dialogs[0], /sweep\.skill\.json/);
  assert.deepEqual(JSON.parse(readFileSync(path.join(dir, 'sweep.skill.json'), 'utf8')), savedSkill, 'the file on the server');
  await page2.click('[data-testid="server-open-sweep.skill.json"]');
  await page2.waitForFunction(() => window.studioState.history.length === 2);
  await idle2();
  s2 = await S2();
  assert.deepEqual(s2.skill, savedSkill, 'opened from the server');
  await shot2(page2, '09-files.png');
  await checkAccessibleNames(page2, await page2.context().newCDPSession(page2), 'with --dir');
  await page2.close();
  // (stopped after the browser: an idle keep-alive connection holds the server's stop for 5 s)
  dirsToRemove.push(dir);
  rmSync(dl, { recursive: true, force: true });

  // ------------------------------------------------------------ 11. a task of one's own, by mouse and by touch
  // A page in a context with touch (hasTouch), 1280 x 800. First a finger: a stroke started on the
  // start marker of the sweeping task draws a demonstration (pointer events of type touch).
  // Then the page again, a reaching task defined through the task card (the sweeping task less
  // its dustpan, the object renamed target), taught with 4 mouse strokes each started on the start
  // marker (a press there draws: issue 22 item 3), learned and reproduced for a new situation;
  // its demonstrations saved and opened again restore the task and the markers.
  touchBrowser = await chromium.launch({ executablePath: CHROMIUM, headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking', '--disable-component-update', '--disable-sync'] });
  const tctx = await touchBrowser.newContext({ viewport: { width: 1280, height: 800 }, deviceScaleFactor: 1, hasTouch: true, acceptDownloads: true });
  const page3 = await tctx.newPage();
  activePage = page3;
  const cdp3 = await tctx.newCDPSession(page3);
  if (THROTTLE > 1) await cdp3.send('Emulation.setCPUThrottlingRate', { rate: THROTTLE });
  const sent3 = new Map();
  page3.on('request', (r) => {
    if (r.method() !== 'POST' || !r.url().endsWith('/api/demonstration')) return;
    const b = r.postDataJSON();
    sent3.set(b.name, b); taskStrokes.set(`${taskStrokes.size}:${b.name}`, b);
  });
  page3.on('pageerror', (e) => pageErrors.push(e.message));
  page3.on('console', (m) => { if (m.type() === 'error' && !m.text().startsWith('Failed to load resource')) pageErrors.push(`console: ${m.text()}`); });
  page3.on('dialog', (d) => d.accept());
  const S3 = () => page3.evaluate(() => window.studioState);
  const idle3 = () => page3.waitForFunction(() => window.studioState.idle, null, { timeout: 20000 });
  const toClient3 = (p) => page3.evaluate(([x, y]) => window.studioView.worldToClient(x, y), p);
  const open3 = async () => {
    await page3.waitForFunction(() => window.studioState && window.studioState.info && window.studioState.idle);
    // the pointer types the workspace saw pressed
    await page3.evaluate(() => { window.pressedTypes = []; document.querySelector('#workspace').addEventListener('pointerdown', (e) => window.pressedTypes.push(e.pointerType)); });
  };
  await page3.goto(url);
  await open3();
  // a stroke's points sent as drawn: one per event, at its event's time, where it was drawn
  const checkSent = (name, drawn) => {
    const sent = sent3.get(name).stroke;
    assert.equal(sent.length, drawn.length, `${name}: one stroke point per event`);
    let offset = 0;
    sent.forEach((q, k) => { checkEventTime(q[0], k, `${name}: point ${k + 1}`); offset = Math.max(offset, dist([q[1], q[2]], drawn[k])); });
    assert.ok(offset < POS_TOL, `${name}: the sent points are the drawn ones (max offset ${offset})`);
    return sent;
  };
  const draw3 = async (points, opts) => {
    const before = (await S3()).demos.length;
    const c = [];
    for (const p of points) c.push(await toClient3(p));
    await strokeThrough(c, Object.assign({ session: cdp3, pg: page3 }, opts));
    await page3.waitForFunction((n) => window.studioState.demos.length === n + 1 || (window.studioState.message || {}).kind === 'error', before, { timeout: 10000 });
    await idle3();
    const st = await S3();
    assert.equal(st.demos.length, before + 1, `the stroke became a demonstration (message: ${JSON.stringify(st.message)})`);
    return st.demos[st.demos.length - 1];
  };
  let s3 = await S3();
  {
    const m = s3.markers;
    const drawn = sweep(m.start.at, m.object.at, m.dustpan.at, 0.2, 0.2);
    const demo = await draw3(drawn, { touch: true });
    const sent = checkSent(demo.name, drawn);
    s3 = await S3();
    assert.deepEqual(await page3.evaluate(() => window.pressedTypes), ['touch'], 'the finger pressed as a touch pointer');
    assert.ok(dist([sent[0][1], sent[0][2]], m.start.at) < POS_TOL, 'the touch stroke started on the start marker');
    assert.ok(dist(demo.y[0], m.start.at) < 1e-6 && dist(demo.y[SAMPLES - 1], m.dustpan.at) < 1e-6, 'and drew from it (the demonstration runs from the marker) instead of moving it');
    log(`touch: ${demo.name} drawn by a finger from the start marker: ${sent.length} points over ${sent.at(-1)[0]} ms, the demonstration from ${demo.y[0].map((v) => v.toFixed(3))} to ${demo.y[SAMPLES - 1].map((v) => v.toFixed(3))}`);
    await shot2(page3, '10-touch-stroke.png');
  }

  // the reaching task through the card's controls
  await page3.reload();
  await open3();
  s3 = await S3();
  assert.equal(s3.taskFixed, false);
  const objectAt = s3.markers.object.at;
  await page3.click('[data-testid=task-remove-3]');
  await page3.fill('[data-testid=task-name-2]', 'target');
  await page3.press('[data-testid=task-name-2]', 'Tab');
  await idle3();
  s3 = await S3();
  const REACHING = { frames: [{ name: 'start', kind: 'stroke-start' }, { name: 'target', kind: 'point' }] };
  assert.deepEqual(s3.task, REACHING, 'the task card made the reaching task');
  assert.deepEqual(Object.keys(s3.markers).sort(), ['start', 'target'], 'a marker per frame, keyed by name');
  assert.deepEqual(s3.markers.target.at, objectAt, 'the renamed frame kept its marker');
  assert.equal(await page3.inputValue('[data-testid=task-preset]'), 'reaching', 'the card names the preset the task is');
  assert.equal(await page3.locator('[data-testid=marker-dustpan]').count(), 0, 'the removed frame\'s marker is gone');
  assert.equal(await page3.textContent('[data-testid=marker-label-target]'), 'target', 'the marker is labelled with its name');
  await checkAccessibleNames(page3, cdp3, 'with the task card open');
  await shot2(page3, '11-task-reaching.png');
  const drag3 = async (key, to) => {
    const st = await S3();
    let from = await toClient3(st.markers[key].at), target = await toClient3(to);
    if (st.task.frames.find((f) => f.name === key).kind === 'stroke-start') {
      const g = await page3.locator(`[data-testid="marker-${key}-grip"]`).boundingBox();
      target = [target[0] + g.x + g.width / 2 - from[0], target[1] + g.y + g.height / 2 - from[1]];
      from = [g.x + g.width / 2, g.y + g.height / 2];
    }
    await page3.mouse.move(from[0], from[1]);
    await page3.mouse.down();
    await page3.mouse.move(target[0], target[1], { steps: 10 });
    await page3.mouse.up();
    await idle3();
    const after = (await S3()).markers[key].at;
    assert.ok(dist(after, to) < 0.004, `${key} marker dragged to ${to} (is at ${after})`);
  };
  // start -> target, one quadratic arc bulging by b (a fraction of its length, to the left)
  const reach = (A, B, b, n = 36) => {
    const c = [(A[0] + B[0]) / 2 - (B[1] - A[1]) * b, (A[1] + B[1]) / 2 + (B[0] - A[0]) * b];
    return Array.from({ length: n + 1 }, (_, i) => { const t = i / n, u = 1 - t; return [u * u * A[0] + 2 * u * t * c[0] + t * t * B[0], u * u * A[1] + 2 * u * t * c[1] + t * t * B[1]]; });
  };
  const reachings = [
    { start: [-0.9, -0.4], target: [0.6, 0.3], bulge: 0.15 },
    { start: [-0.7, 0.1], target: [0.8, -0.2], bulge: -0.2 },
    { start: [-1.0, -0.1], target: [0.5, 0.5], bulge: 0.1 },
    { start: [-0.8, -0.5], target: [0.9, 0.1], bulge: -0.15 },
  ];
  for (const r of reachings) {
    await drag3('target', r.target);
    await drag3('start', r.start);
    const m = (await S3()).markers;
    const drawn = reach(m.start.at, m.target.at, r.bulge);
    const demo = await draw3(drawn);
    checkSent(demo.name, drawn);
    s3 = await S3();
    assert.equal(demo.frames.length, 2, `${demo.name}: two frames, the task's`);
    assert.ok(dist(demo.frames[1].b, m.target.at) < 1e-12, `${demo.name}: the target frame is the target marker`);
    assert.ok(dist(demo.y[0], m.start.at) < 1e-6, `${demo.name}: drawn from the start marker (a press on it draws)`);
    assert.ok(dist(s3.markers.start.at, m.start.at) < 1e-6, `${demo.name}: the start marker stays where the stroke began`);
    assert.ok(dist(demo.y[SAMPLES - 1], m.target.at) < 1e-6, `${demo.name}: the stroke ends on the target`);
  }
  assert.equal((await S3()).taskFixed, true, 'the task is fixed after the first demonstration');
  assert.ok(await page3.isDisabled('[data-testid=task-add]'), 'no frame can be added then');
  await page3.click('#learn');
  await page3.waitForFunction(() => window.studioState.skill !== null, null, { timeout: 20000 });
  await idle3();
  s3 = await S3();
  assert.equal(s3.skill.model.mu.length, 2, 'the skill has the task\'s 2 frames');
  const learnedErrors = s3.demos.map((d) => d.error);
  log(`reaching: learned from ${s3.demos.length} demonstrations, eq. 17 errors ${learnedErrors.map((e) => e.toFixed(4)).join(', ')}`);
  // a new situation inside the demonstrated ones, then the target moved
  const current3 = () => page3.waitForFunction(() => {
    const st = window.studioState;
    return st.idle && st.reproduction && JSON.stringify(st.reproduction.markers) === JSON.stringify(st.markers);
  }, null, { timeout: 20000 });
  // (the start marker turned towards the target, as a person starting the motion towards it)
  await drag3('start', [-0.85, -0.2]);
  await drag3('target', [0.7, 0.25]);
  {
    const h = await page3.locator('[data-testid=marker-start-handle]').boundingBox();
    const angle = Math.atan2(0.25 + 0.2, 0.7 + 0.85);
    const to = await toClient3([-0.85 + 0.25 * Math.cos(angle), -0.2 + 0.25 * Math.sin(angle)]);
    await page3.mouse.move(h.x + h.width / 2, h.y + h.height / 2);
    await page3.mouse.down();
    await page3.mouse.move(to[0], to[1], { steps: 8 });
    await page3.mouse.up();
    await idle3();
    const got = (await S3()).markers.start.angle;
    assert.ok(Math.abs(got - angle) < 0.01, `start turned to ${angle} (is ${got})`);
  }
  await current3();
  const endBefore = (await S3()).reproduction.mean.at(-1);
  const endBeforeOff = dist(endBefore, [0.7, 0.25]);
  const movedTarget = [0.72, -0.02];
  await drag3('target', movedTarget);
  await current3();
  s3 = await S3();
  const mean3 = s3.reproduction.mean;
  const reachNumbers = { start: dist(mean3[0], s3.markers.start.at), end: dist(mean3.at(-1), movedTarget),
    endBefore: endBeforeOff, endMoved: dist(mean3.at(-1), endBefore), targetMoved: dist(movedTarget, [0.7, 0.25]), learned: learnedErrors };
  numbers.reaching = reachNumbers;
  log(`reaching, new situation: the reproduction ends ${endBeforeOff.toFixed(4)} from the target; the target moved by ${reachNumbers.targetMoved.toFixed(3)}: it ends ${reachNumbers.end.toFixed(4)} from it (its end moved ${reachNumbers.endMoved.toFixed(3)}), starts ${reachNumbers.start.toFixed(4)} from the start marker`);
  assert.ok(endBeforeOff < REACH_BOUNDS.endBefore, `the reproduction ends within ${REACH_BOUNDS.endBefore} of the target (${endBeforeOff})`);
  assert.ok(reachNumbers.end < REACH_BOUNDS.end, `the reproduction ends within ${REACH_BOUNDS.end} of the moved target (${reachNumbers.end})`);
  assert.ok(reachNumbers.endMoved > 0.8 * reachNumbers.targetMoved, `the reproduction's end follows the target (${reachNumbers.endMoved} of ${reachNumbers.targetMoved})`);
  assert.ok(reachNumbers.start < REACH_BOUNDS.start, `the reproduction starts within ${REACH_BOUNDS.start} of the start marker (${reachNumbers.start})`);
  await shot2(page3, '12-reaching-reproduced.png');

  // play on the reaching task: the same closed loop (section 3b) over /api/control's plan for the
  // task's markers; undisturbed, on the page's own clock, the executed states are the plan's
  const control3 = [];
  page3.on('request', (r) => { if (r.url().endsWith('/api/control')) control3.push(r.postDataJSON()); });
  await page3.click('#play');
  await page3.waitForFunction(() => (window.studioState.play || {}).status === 'done', null, { timeout: 120000 });
  await idle3();
  s3 = await S3();
  assert.equal(s3.play.executed.length, SAMPLES, 'reaching, play: one executed state per sample');
  assert.equal(control3.length, 1, 'reaching, play: one /api/control request');
  assert.deepEqual(control3[0].task, REACHING, 'reaching, play: the request carries the task');
  assert.deepEqual(control3[0].markers, s3.markers, 'reaching, play: for the markers shown');
  const plan3 = await (await fetch(new URL('api/control', url), { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(control3[0]) })).json();
  const exec3 = Math.max(...s3.play.executed.map((x, k) => Math.max(...x.map((v, i) => Math.abs(v - plan3.lqt.x[k][i])))));
  const playEnd3 = dist([s3.play.executed.at(-1)[0], s3.play.executed.at(-1)[1]], movedTarget);
  numbers.reaching.playPlan = exec3; numbers.reaching.playEnd = playEnd3;
  log(`reaching, play: ${s3.play.executed.length} samples, the executed states from /api/control's x within ${exec3.toExponential(1)}; ends ${playEnd3.toFixed(4)} from the target`);
  assert.ok(exec3 < PLAY_TOL, `reaching, play: the executed states are the plan's x (max difference ${exec3}, tolerance ${PLAY_TOL})`);
  assert.ok(playEnd3 < REACH_BOUNDS.playEnd, `reaching, play: the executed path ends within ${REACH_BOUNDS.playEnd} of the target (${playEnd3})`);
  assert.equal(await page3.locator('[data-testid=exec-path]').count(), 1, 'reaching, play: the executed path stays drawn');
  await shot2(page3, '12b-reaching-played.png');

  // a fifth reaching stroke in this situation, then every technique and batch compared on it
  const fifth3 = await draw3(reach(s3.markers.start.at, movedTarget, 0.12));
  assert.equal(fifth3.status, 'new');
  const existing3 = fifth3.error;
  await page3.click('#compare');
  await page3.waitForSelector('[data-testid=compare-result]:not(.hidden)', { timeout: 30000 });
  await current3();
  s3 = await S3();
  assert.deepEqual(s3.compare.entries.map((e) => e.key), ['existing', ...techniques, 'batch'], 'reaching, compare: every technique and batch');
  const compared3 = {};
  for (const e of s3.compare.entries) {
    assert.equal(e.error, null, `reaching, compare: ${e.key} ran (${e.error})`);
    compared3[e.key] = Number(await page3.getAttribute(`[data-testid=cmp-${fifth3.name}-${e.key}]`, 'data-value'));
    if (e.key === 'existing') continue;
    assert.ok(e.reproduction && e.reproduction.mean.length === SAMPLES, `reaching, compare: ${e.key}'s reproduction`);
    assert.deepEqual(e.reproduction.markers, s3.markers, `reaching, compare: ${e.key} reproduced for the markers shown`);
    assert.equal(await page3.locator(`[data-testid=compare-path-${e.key}]`).count(), 1, `reaching, compare: ${e.key}'s line drawn`);
    assert.ok(compared3[e.key] < existing3, `reaching, compare: ${e.key}'s error on the new stroke (${compared3[e.key]}) below the existing skill's (${existing3})`);
  }
  assert.equal(compared3.existing, existing3, 'reaching, compare: the existing column is the list\'s error');
  numbers.reaching.compared = compared3;
  log(`reaching, compare on ${fifth3.name}: ${Object.entries(compared3).map(([k, v]) => `${k} ${v.toFixed(4)}`).join(', ')}`);
  await shot2(page3, '12c-reaching-compared.png');
  await checkTheFit(page3, s3.compare.entries.length + 1);
  await page3.click('#compare-close');

  // saved and opened again: the task and the markers come back
  const [reachDownload] = await Promise.all([page3.waitForEvent('download'), page3.click('#save-demos')]);
  const reachDir = mkdtempSync(path.join(tmpdir(), 'tpgmm-studio-reach-'));
  dirsToRemove.push(reachDir);
  const reachFile = path.join(reachDir, 'reaching.json');
  await reachDownload.saveAs(reachFile);
  const reachSaved = JSON.parse(readFileSync(reachFile, 'utf8'));
  assert.deepEqual(reachSaved.task, REACHING, 'the saved file carries the task');
  assert.equal(reachSaved.frames, 2);
  await page3.reload();
  await open3();
  await page3.setInputFiles('#open-file', [reachFile]);
  await page3.waitForFunction(() => window.studioState.demos.length === 5);
  await idle3();
  s3 = await S3();
  assert.deepEqual(s3.task, REACHING, 'the re-opened file restores the task');
  const lastFrames = reachSaved.demos.at(-1).frames;
  const A0 = Array.isArray(lastFrames[0].A[0][0]) ? lastFrames[0].A[0] : lastFrames[0].A;
  const b0 = Array.isArray(lastFrames[0].b[0]) ? lastFrames[0].b[0] : lastFrames[0].b;
  // (the angle: Chromium's atan2 and Node's may differ in the last bit)
  assert.deepEqual(Object.keys(s3.markers).sort(), ['start', 'target'], 'the re-opened markers are the task\'s');
  assert.deepEqual(s3.markers.start.at, b0, 'the start marker at its last demonstration\'s start frame');
  assert.ok(Math.abs(s3.markers.start.angle - Math.atan2(A0[1][0], A0[0][0])) < 1e-12, `the start marker turned as that frame (${s3.markers.start.angle})`);
  assert.deepEqual(s3.markers.target, { at: lastFrames[1].b }, 'the target marker at its last demonstration\'s target frame');
  assert.equal(await page3.locator('[data-testid=marker-target]').count(), 1, 'the target marker is drawn');
  assert.equal(s3.taskFixed, true);
  await shot2(page3, '13-reaching-reopened.png');
  // the sweeping skill (3 frames) on the reaching page (2) is refused with the reason
  const sweepSkillFile = path.join(reachDir, 'sweep.skill.json');
  writeFileSync(sweepSkillFile, JSON.stringify(savedSkill));
  await page3.setInputFiles('#open-file', [sweepSkillFile]);
  await page3.waitForFunction(() => (window.studioState.message || {}).kind === 'error');
  s3 = await S3();
  assert.equal(s3.skill, null, 'a skill of another task is not taken');
  assert.match(s3.message.text, /the skill has 3 frames, the page's task 2/);
  log(`a 3-frame skill on the reaching page: ${JSON.stringify(s3.message.text)}`);
  // the orientation task's files (3-D positions and quaternions; a riemannian skill fitted by the
  // tool) open in the viewer (section 12 checks what it draws), the teaching state waiting under
  // it; reopening the 2-D file returns to the studio with its task
  const sleeveFile = path.join(reachDir, 'sleeve.json'), sleeveSkillFile = path.join(reachDir, 'sleeve.skill.json');
  execFileSync(TOOL, ['generate', 'sleeve', '-o', sleeveFile, '--group', 'learn', '--samples', '50']);
  execFileSync(TOOL, ['fit', sleeveFile, '-k', '3', '--geometry', 'riemannian', '-o', sleeveSkillFile, '-q']);
  for (const file of [sleeveSkillFile, sleeveFile]) {
    await page3.setInputFiles('#open-file', [file]);
    await page3.waitForFunction((f) => ((window.studioState.message || {}).text || '').startsWith(f), path.basename(file));
    await idle3();
    s3 = await S3();
    assert.equal(s3.message.kind, 'info', s3.message.text);
    assert.match(s3.message.text, /opened in the viewer/);
    assert.equal(s3.viewer.space, 'R3 × S3');
    assert.equal(s3.skill, null, `${path.basename(file)}: no skill taken into the studio`);
    assert.equal(s3.demos.length, 5, `${path.basename(file)}: the page's demonstrations stay`);
    assert.deepEqual(s3.task, REACHING, `${path.basename(file)}: the task stays`);
    assert.equal(await page3.locator('#card-learn').isVisible(), false, 'the viewer hides Learn');
    if (file === sleeveSkillFile) {
      // the skill alone: its situations are its memory's demonstrations (times stored as a grid
      // {t0, t1, T}, rebuilt as the library's reader does), reproduced for the first
      await page3.waitForFunction(() => window.studioState.idle && window.studioState.viewer.reproduction);
      s3 = await S3();
      const sleeveDemos = JSON.parse(readFileSync(sleeveFile, 'utf8')).demos;
      assert.deepEqual(s3.viewer.situations, sleeveDemos.map((d) => d.name), 'the skill\'s remembered demonstrations');
      assert.deepEqual(s3.viewer.reproduction.t, sleeveDemos[0].t, 'reproduced at demo01\'s own times');
      assert.deepEqual(s3.viewer.reproduction.frames, sleeveDemos[0].frames, 'for demo01\'s frames');
    }
    log(`${path.basename(file)} on the page: ${JSON.stringify(s3.message.text)}`);
  }
  assert.deepEqual(s3.viewer.sources, { skill: 'sleeve.skill.json', demos: 'sleeve.json' });
  await page3.setInputFiles('#open-file', [reachFile]);
  await page3.waitForFunction(() => window.studioState.viewer === null && window.studioState.demos.length === 5);
  await idle3();
  s3 = await S3();
  assert.deepEqual(s3.task, REACHING, 'the 2-D file reopened: the studio with its task');
  assert.equal(await page3.locator('#card-learn').isVisible(), true, 'Learn is back');
  assert.equal(await page3.locator('[data-testid=marker-target]').isVisible(), true, 'the markers are back');
  log(`reaching: saved and opened again: task ${JSON.stringify(s3.task)}, markers ${JSON.stringify(s3.markers)}`);
  activePage = page;

  // ------------------------------------------------------------ 12. the viewer of the orientation task's files
  await checkTheViewer({ page, url, tool: TOOL, dir: reachDir, shot, log, numbers });

  assert.deepEqual(pageErrors, [], 'no errors in the page\'s console');
  log('all checks passed');
}

async function cleanup() {
  try { if (context) await context.close(); } catch (e) { console.error(`closing the browser: ${e.message}`); failed = true; }
  try { if (touchBrowser) await touchBrowser.close(); } catch (e) { console.error(`closing the touch browser: ${e.message}`); failed = true; }
  if (userDataDir) rmSync(userDataDir, { recursive: true, force: true });
  for (const c of others) {
    if (c.exitCode !== null || c.signalCode !== null) continue;
    c.kill('SIGTERM');
    const timer = setTimeout(() => c.kill('SIGKILL'), 5000);
    const { code, signal } = await c.exited;
    clearTimeout(timer);
    if (code !== 0) { console.error(`the --dir server did not exit 0 on SIGTERM (code ${code}, signal ${signal})`); failed = true; }
  }
  for (const d of dirsToRemove) rmSync(d, { recursive: true, force: true });
  if (server && server.exitCode === null) {
    server.kill('SIGTERM');
    const timer = setTimeout(() => server.kill('SIGKILL'), 5000);
    const { code, signal } = await server.exited;
    clearTimeout(timer);
    log(`server stopped by SIGTERM: exit code ${code}${signal ? ', signal ' + signal : ''}`);
    if (code !== 0) { console.error(`the server did not exit 0 on SIGTERM (code ${code}, signal ${signal})`); failed = true; }
  }
}

try {
  await main();
} catch (e) {
  failed = true;
  console.error(`FAILED: ${e.stack || e.message}`);
  if (activePage) {
    try { await activePage.screenshot({ path: path.join(SHOTS, 'failure.png') }); console.error(`the page at the failure: ${path.join(SHOTS, 'failure.png')}`); } catch (_) { /* no page */ }
  }
} finally {
  // a digest of every stroke the page sent (times and positions): equal digests, equal strokes
  numbers.handleRetries = handleRetries;
  numbers.eventTimesOff = eventTimesOff;  // points 1 ms from their event's time (EVENT_TIME_TOL)
  numbers.strokes = createHash('sha256').update(JSON.stringify([...sentStrokes.values()].map((b) => b.stroke))).digest('hex').slice(0, 16);
  // and section 11's (the touch stroke and the reaching strokes)
  numbers.taskStrokes = createHash('sha256').update(JSON.stringify([...taskStrokes.values()].map((b) => b.stroke))).digest('hex').slice(0, 16);
  log(`numbers ${JSON.stringify(numbers)}`);
  await cleanup();
  clearTimeout(watchdog);
  log(failed ? 'studio browser test FAILED' : 'studio browser test passed');
  process.exit(failed ? 1 : 0);
}
