// Live dragging in a real browser (issue 22 item 2, docs/STUDIO.md "Live dragging").
//
//   TPGMM_TOOL=build/tpgmm node tests/browser/latency.test.mjs
//
// Starts `$TPGMM_TOOL studio --port 0`, draws 6 sweeping strokes in the system Chromium (env
// CHROMIUM, default /usr/bin/chromium) through playwright-core, learns the skill (K 4, T 200),
// then holds the object marker and drags it TPGMM_LATENCY_MOVES times (default 100), one mouse
// move at a time, each once the answer to the one before is drawn. For every answer it reads the
// page's own numbers (window.studioLatency, studio/live.js: the request's stringify, fetch, parse,
// render, the round trip to the drawn answer, the server's "ms" and the sizes) and writes their
// medians and quantiles to the log, the numbers in full to $TPGMM_SCREENSHOTS/latency.json, and
// screenshots to $TPGMM_SCREENSHOTS (default ./studio-screenshots).
//
// It checks correctness, never speed (the sanitizer stage is several times slower): every move
// is answered and drawn, the skill goes by its key after the first answer, and the drawn
// reproduction for the final marker positions equals a direct POST /api/reproduce with the whole
// skill (the same server code on the same numbers: bit for bit). TPGMM_LATENCY_FULL_SKILL=1
// serves (--static) a copy of studio/ whose live.js never sends the key: the whole skill on every
// move, as the page did before the key, the number to compare with.
// TPGMM_LATENCY_ACCEPT_ENCODING=VALUE sends that Accept-Encoding instead of Chromium's (which
// offers br: httplib then compresses every answer with Brotli at its default quality 11, about
// 50 ms for a 32 kB reproduction; "identity" measures the answers uncompressed).
// TPGMM_STUDIO_CPU_THROTTLE=N slows the page's CPU N times, as in studio.test.mjs.
// TPGMM_LATENCY_STATIC=DIR serves the page from DIR (--static) instead of the copy compiled into
// the tool: a page being edited, or an older one to compare with, against the same server.
// TPGMM_LATENCY_TRACE=FILE writes a Chromium trace of the drag (devtools.timeline, loading,
// scheduler, compositor) to FILE, for chrome://tracing or a script: where a round trip's time
// goes on the page's threads.
import { spawn } from 'node:child_process';
import { cpSync, mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { loadavg, tmpdir } from 'node:os';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import assert from 'node:assert/strict';
import { createInterface } from 'node:readline';
import { chromium } from 'playwright-core';

const TOOL = process.env.TPGMM_TOOL;
const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
const SHOTS = path.resolve(process.env.TPGMM_SCREENSHOTS || './studio-screenshots');
const WATCHDOG_S = Number(process.env.TPGMM_STUDIO_TEST_TIMEOUT || 300);
const MOVES = Number(process.env.TPGMM_LATENCY_MOVES || 100);
const FULL_SKILL = process.env.TPGMM_LATENCY_FULL_SKILL === '1';
const THROTTLE = Number(process.env.TPGMM_STUDIO_CPU_THROTTLE || 1);
const ACCEPT_ENCODING = process.env.TPGMM_LATENCY_ACCEPT_ENCODING || '';
const STROKE_DT = 12;  // ms between a stroke's mouse events, stamped on each (as studio.test.mjs)

if (!TOOL) {
  console.error('latency.test.mjs: set TPGMM_TOOL to the tpgmm binary (e.g. TPGMM_TOOL=build/tpgmm)');
  process.exit(2);
}
assert.ok(Number.isInteger(MOVES) && MOVES >= 2, `TPGMM_LATENCY_MOVES must be an integer >= 2, got ${process.env.TPGMM_LATENCY_MOVES}`);

const t0 = Date.now();
const log = (msg) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1).padStart(5)} s] ${msg}`);
let server = null, context = null, userDataDir = null, staticDir = null;
const watchdog = setTimeout(() => {
  console.error(`latency.test.mjs: timed out after ${WATCHDOG_S} s`);
  if (server) server.kill('SIGKILL');
  process.exit(1);
}, WATCHDOG_S * 1000);

function startServer(extra) {
  return new Promise((resolve, reject) => {
    server = spawn(TOOL, ['studio', '--port', '0', ...extra], { stdio: ['ignore', 'pipe', 'pipe'] });
    server.stderr.on('data', (d) => process.stderr.write(`[server] ${d}`));
    const lines = createInterface({ input: server.stdout });
    let first = true;
    lines.on('line', (line) => {
      if (!first) { process.stdout.write(`[server] ${line}\n`); return; }
      first = false;
      const m = /^tpgmm studio: (http:\/\/[^/\s]+\/)$/.exec(line);
      if (m) resolve(m[1]); else reject(new Error(`the server's first line is not its URL: ${JSON.stringify(line)}`));
    });
    server.on('error', reject);
    server.on('exit', (code, signal) => { if (first) reject(new Error(`the server exited (code ${code}, signal ${signal})`)); });
    setTimeout(() => reject(new Error('no URL from the server within 10 s')), 10000);
  });
}

const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1]);
// A sweeping stroke start -> object -> dustpan: each leg the straight line bent to its left by a
// half sine of height bulge × the leg's length, n points a leg after the first point.
function sweep(S, O, D, bulges, n = 24) {
  const pts = [S];
  for (const [leg, [A, B]] of [[S, O], [O, D]].entries()) {
    const d = [B[0] - A[0], B[1] - A[1]];
    for (let i = 1; i <= n; i++) {
      const u = i / n, h = bulges[leg] * Math.sin(Math.PI * u);
      pts.push([A[0] + u * d[0] - h * d[1], A[1] + u * d[1] + h * d[0]]);
    }
  }
  return pts;
}
// The q-quantile of xs (nearest rank).
const quantile = (xs, q) => { const s = xs.slice().sort((a, b) => a - b); return s[Math.min(s.length - 1, Math.max(0, Math.ceil(q * s.length) - 1))]; };

async function main() {
  mkdirSync(SHOTS, { recursive: true });
  const extra = [];
  if (process.env.TPGMM_LATENCY_STATIC) extra.push('--static', process.env.TPGMM_LATENCY_STATIC);
  if (FULL_SKILL) {
    staticDir = mkdtempSync(path.join(tmpdir(), 'tpgmm-latency-page-'));
    cpSync(fileURLToPath(new URL('../../studio', import.meta.url)), staticDir, { recursive: true });
    const live = path.join(staticDir, 'live.js'), text = readFileSync(live, 'utf8');
    const keyed = 'key = skillKeys.get(skill);';
    assert.ok(text.includes(keyed), 'live.js looks up the skill\'s key (the line this mode changes)');
    writeFileSync(live, text.replace(keyed, 'key = undefined;'));
    extra.push('--static', staticDir);
  }
  const url = await startServer(extra);
  log(`server at ${url}${FULL_SKILL ? ' (the page sends the whole skill on every move)' : ''}`);
  userDataDir = mkdtempSync(path.join(tmpdir(), 'tpgmm-latency-chromium-'));
  context = await chromium.launchPersistentContext(userDataDir, {
    executablePath: CHROMIUM,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
           '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1440, height: 900 },
    deviceScaleFactor: 1,
  });
  const page = context.pages()[0] || await context.newPage();
  const cdp = await context.newCDPSession(page);
  if (THROTTLE > 1) {
    await cdp.send('Emulation.setCPUThrottlingRate', { rate: THROTTLE });
    log(`the page's CPU throttled ${THROTTLE}x`);
  }
  const pageErrors = [];
  if (ACCEPT_ENCODING) {
    await page.setExtraHTTPHeaders({ 'Accept-Encoding': ACCEPT_ENCODING });
    log(`Accept-Encoding: ${ACCEPT_ENCODING}`);
  }
  page.on('pageerror', (e) => pageErrors.push(e.message));
  page.on('console', (m) => { if (m.type() === 'error') pageErrors.push(`console: ${m.text()}`); });
  await page.goto(url);
  await page.waitForFunction(() => window.studioState && window.studioState.info && window.studioState.idle);
  const S = () => page.evaluate(() => window.studioState);
  const idle = () => page.waitForFunction(() => window.studioState.idle, null, { timeout: 30000 });
  const toClient = (p) => page.evaluate(([x, y]) => window.studioView.worldToClient(x, y), p);
  const shot = async (name) => { await page.screenshot({ path: path.join(SHOTS, name) }); log(`screenshot ${name}`); };

  async function dragObject(to) {
    const from = await toClient((await S()).markers.object.at);
    const target = await toClient(to);
    await page.mouse.move(from[0], from[1]);
    await page.mouse.down();
    await page.mouse.move(target[0], target[1], { steps: 8 });
    await page.mouse.up();
    await idle();
    const at = (await S()).markers.object.at;
    assert.ok(dist(at, to) < 0.004, `the object marker dragged to ${to} (is at ${at})`);
  }
  // press, move through the points, release; event k stamped k STROKE_DT ms after the press
  async function drawStroke(points) {
    const before = (await S()).demos.length;
    const c = [];
    for (const p of points) c.push(await toClient(p));
    // [type, point, its event number, buttons held]: hover, press, the moves, release
    const events = [['mouseMoved', c[0], 0, 0], ['mousePressed', c[0], 0, 1],
      ...c.slice(1).map((p, i) => ['mouseMoved', p, i + 1, 1]), ['mouseReleased', c[c.length - 1], c.length, 0]];
    const T0 = Date.now();
    for (const [type, [x, y], k, buttons] of events) {
      const at = T0 + k * STROKE_DT;  // never a timestamp in the future
      if (at > Date.now()) await new Promise((r) => setTimeout(r, at - Date.now()));
      const button = type === 'mouseMoved' && !buttons ? 'none' : 'left';
      await cdp.send('Input.dispatchMouseEvent', { type, x, y, timestamp: at / 1000, modifiers: 0, button, buttons,
                                                   clickCount: type === 'mouseMoved' ? 0 : 1 });
    }
    await page.mouse.move(c[c.length - 1][0], c[c.length - 1][1]);
    await page.waitForFunction((n) => window.studioState.demos.length === n + 1 || (window.studioState.message || {}).kind === 'error', before, { timeout: 20000 });
    await idle();
    const s = await S();
    assert.equal(s.demos.length, before + 1, `the stroke became a demonstration (message: ${JSON.stringify(s.message)})`);
  }

  // ------------------------------------------------------------ 6 demonstrations, learn
  // Each stroke starts well away from every marker (pressing on the start marker would move it):
  // the start and dustpan markers snap to the stroke's ends.
  const situations = [
    { start: [-0.95, -0.35], object: [-0.15, 0.30], dustpan: [0.85, -0.20], bulges: [0.18, 0.22] },
    { start: [-0.80, -0.05], object: [0.10, 0.42], dustpan: [0.95, -0.40], bulges: [0.10, 0.30] },
    { start: [-1.05, -0.55], object: [0.00, 0.12], dustpan: [0.75, -0.05], bulges: [0.25, 0.15] },
    { start: [-0.70, -0.25], object: [0.25, 0.30], dustpan: [1.00, -0.15], bulges: [0.15, 0.25] },
    { start: [-1.00, 0.05], object: [-0.05, 0.45], dustpan: [0.80, -0.30], bulges: [0.20, 0.20] },
    { start: [-0.85, -0.45], object: [0.15, 0.20], dustpan: [0.90, 0.00], bulges: [0.12, 0.28] },
  ];
  for (const [i, sit] of situations.entries()) {
    await dragObject(sit.object);
    const m = (await S()).markers;
    for (const key of Object.keys(m)) {
      if (key === 'object') continue;
      assert.ok(dist(m[key].at, sit.start) > 0.1, `stroke ${i + 1} starts away from the ${key} marker`);
    }
    await drawStroke(sweep(sit.start, sit.object, sit.dustpan, sit.bulges));
  }
  assert.equal(await page.inputValue('#k'), '4', 'K defaults to 4');
  await page.click('#learn');
  await page.waitForFunction(() => window.studioState.skill !== null, null, { timeout: 60000 });
  await idle();
  let s = await S();
  assert.equal(s.skill.memory.demos.length, 6, 'the skill is learned from 6 demonstrations');
  assert.equal(s.skill.model.priors.length, 4, 'K = 4');
  assert.equal(s.reproduction.t.length, 200, 'T = 200 samples');
  const skill = s.skill;
  await shot('latency-01-learned.png');

  // ------------------------------------------------------------ the drag
  const before = await page.evaluate(() => window.studioLatency.length);
  const centre = s.markers.object.at;
  const from = await toClient(centre);
  await page.mouse.move(from[0], from[1]);
  await page.mouse.down();
  let tracer = null; const traceEvents = [];
  if (process.env.TPGMM_LATENCY_TRACE) {
    tracer = await context.newCDPSession(page);
    tracer.on('Tracing.dataCollected', (e) => traceEvents.push(...e.value));
    await tracer.send('Tracing.start', { categories: 'devtools.timeline,disabled-by-default-devtools.timeline,toplevel,loading,netlog,blink.user_timing,blink,cc,renderer.scheduler,input', transferMode: 'ReportEvents' });
  }
  const dragT0 = Date.now(), load0 = loadavg()[0];
  for (let i = 1; i <= MOVES; i++) {
    // a circle of radius 0.2 around where the object was, in MOVES steps
    const a = (2 * Math.PI * i) / MOVES;
    const p = await toClient([centre[0] + 0.2 * Math.sin(a), centre[1] + 0.2 * (1 - Math.cos(a))]);
    await page.mouse.move(p[0], p[1]);
    await page.waitForFunction((n) => window.studioLatency.length >= n, before + i, { timeout: 30000, polling: 'raf' });
    if (i === Math.floor(MOVES / 4)) await shot('latency-02-dragging.png');
  }
  const dragS = (Date.now() - dragT0) / 1000;
  if (tracer) {
    const done = new Promise((r) => tracer.once('Tracing.tracingComplete', r));
    await tracer.send('Tracing.end'); await done;
    writeFileSync(process.env.TPGMM_LATENCY_TRACE, JSON.stringify({ traceEvents }));
  }
  await page.mouse.up();
  await idle();
  const all = await page.evaluate(() => window.studioLatency);
  const answers = all.slice(before);
  assert.ok(answers.length >= MOVES, `every move answered and drawn (${answers.length} of ${MOVES})`);
  s = await S();
  await shot('latency-03-dropped.png');
  assert.deepEqual(s.reproduction.markers, s.markers, 'the drawn reproduction is the final markers\'');
  assert.ok(dist(s.markers.object.at, centre) < 0.01, `the drag came back round to the start (${s.markers.object.at})`);
  if (!FULL_SKILL) {
    assert.ok(answers.every((x) => x.byKey === true), 'the skill went by its key on every move');
    assert.ok(answers.every((x) => x.sent < 2000), `the bodies by key are small (largest ${Math.max(...answers.map((x) => x.sent))} characters)`);
  } else {
    assert.ok(answers.every((x) => x.byKey === false), 'the whole skill went on every move');
  }
  // a direct request with the whole skill for the final markers: the drawn numbers, bit for bit
  const body = { skill, markers: s.markers, samples: 200 };
  if (s.task !== undefined) body.task = s.task;
  const res = await fetch(new URL('api/reproduce', url), { method: 'POST', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
  assert.equal(res.status, 200, 'the direct /api/reproduce answers');
  const direct = await res.json();
  assert.deepEqual(s.reproduction.mean, direct.mean, 'the drawn mean is the direct reproduction\'s');
  assert.deepEqual(s.reproduction.sigma, direct.sigma, 'the drawn covariances are the direct reproduction\'s');
  assert.deepEqual(s.reproduction.products, direct.products, 'the drawn product Gaussians are the direct reproduction\'s');
  assert.deepEqual(pageErrors, [], 'no page errors');

  // ------------------------------------------------------------ the numbers
  const fields = ['drawn', 'roundTrip', 'ms', 'stringify', 'fetch', 'parse', 'render'];
  const summary = {};
  for (const f of fields) {
    const xs = answers.map((x) => x[f]);
    summary[f] = { median: quantile(xs, 0.5), p90: quantile(xs, 0.9), max: Math.max(...xs) };
  }
  const sizes = { sent: quantile(answers.map((x) => x.sent), 0.5), received: quantile(answers.map((x) => x.received), 0.5) };
  let encoding = null;
  {
    const r = await fetch(new URL('api/reproduce', url), { method: 'POST', headers: { 'Content-Type': 'application/json', 'Accept-Encoding': ACCEPT_ENCODING || 'gzip, deflate, br' }, body: JSON.stringify(body) });
    encoding = r.headers.get('content-encoding');
    await r.arrayBuffer();
  }
  log(`load average ${load0.toFixed(2)} at the drag's start, ${loadavg()[0].toFixed(2)} at its end (2 cores); the answers' Content-Encoding ${encoding || 'none'}`);
  log(`${answers.length} answers to ${MOVES} moves in ${dragS.toFixed(1)} s (${(answers.length / dragS).toFixed(1)} a second, the test's own waits included); body ${sizes.sent} characters, answer ${sizes.received}`);
  log(`ms (median / p90 / max): ${fields.map((f) => `${f} ${summary[f].median.toFixed(2)} / ${summary[f].p90.toFixed(2)} / ${summary[f].max.toFixed(2)}`).join('; ')}`);
  log(`transfer and the HTTP layers (fetch - server ms), median ${quantile(answers.map((x) => x.fetch - x.ms), 0.5).toFixed(2)} ms`);
  writeFileSync(path.join(SHOTS, 'latency.json'), JSON.stringify({ moves: MOVES, fullSkill: FULL_SKILL, throttle: THROTTLE, acceptEncoding: ACCEPT_ENCODING, encoding, load: [load0, loadavg()[0]], summary, sizes, answers }, null, 1));
  log('latency.test.mjs: all checks passed');
}

async function cleanup() {
  clearTimeout(watchdog);
  if (context) await context.close().catch(() => {});
  if (server) { server.kill('SIGTERM'); await new Promise((r) => { server.once('exit', r); setTimeout(r, 5000); }); }
  if (userDataDir) rmSync(userDataDir, { recursive: true, force: true });
  if (staticDir) rmSync(staticDir, { recursive: true, force: true });
}

main().then(async () => { await cleanup(); process.exit(0); },
  async (e) => { console.error(`latency.test.mjs: FAILED: ${e.stack || e}`); await cleanup(); process.exit(1); });
