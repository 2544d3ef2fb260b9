// The editor's page in a real browser: Debian's chromium, driven headless by playwright-core,
// against tbt-editor served on loopback with tbt-sim (real time) and tbt-interpreter running —
// all three started here. Walks the teaching loop through the page only (except creating the
// first motion over the API): the robot is drawn, play moves it, pause stops it, a click on the
// head lights its sensor, pedal (space) + slider + release teaches the shown touch, the same
// click later moves the neck as taught, undo restores it, the taught example is listed and
// disabled with a click, the robot is drawn at the editor's base pose and Stand up resets it, the
// CoG estimate is drawn under the robot and a push that throws it over is flagged "falling", and
// a lost interpreter shows the banner (and the estimate goes). A screenshot of
// each step goes to --out.
//
// node page_test.mjs --sim EXE --interpreter EXE --editor EXE --port N --out DIR --web DIR
// (TBT_DOMAIN_ID in the environment picks the DDS domain of every process.)
// Exit 0 passed, 1 failed (with the reason), 77 skipped (no chromium or no playwright-core).
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';
import { parseArgs } from 'node:util';
import { pathToFileURL } from 'node:url';

const SKIP = 77;
const CHROMIUM = '/usr/bin/chromium';
const DEADLINE_S = 420;   // below the ctest TIMEOUT, so the processes are always stopped here
const started = Date.now();

const { values: opt } = parseArgs({
  options: {
    sim: { type: 'string' }, interpreter: { type: 'string' }, editor: { type: 'string' },
    port: { type: 'string' }, out: { type: 'string' }, web: { type: 'string' },
  },
});
for (const k of ['sim', 'interpreter', 'editor', 'port', 'out', 'web']) {
  if (!opt[k]) { console.error(`page_test: --${k} is required`); process.exit(2); }
}
const playwrightPath = path.join(opt.web, 'node_modules', 'playwright-core', 'index.mjs');
if (!fs.existsSync(CHROMIUM)) {
  console.log(`SKIP: ${CHROMIUM} is missing (apt-get install chromium, or deploy/bootstrap.sh)`);
  process.exit(SKIP);
}
if (!fs.existsSync(playwrightPath)) {
  console.log(`SKIP: ${playwrightPath} is missing (run deploy/web_setup.sh: npm ci in ${opt.web})`);
  process.exit(SKIP);
}
const { chromium } = await import(pathToFileURL(playwrightPath).href);

const base = `http://127.0.0.1:${opt.port}`;
fs.rmSync(opt.out, { recursive: true, force: true });
fs.mkdirSync(opt.out, { recursive: true });
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'tbt-web-test-'));
const log = (...a) => console.log(`[${((Date.now() - started) / 1000).toFixed(1)}s]`, ...a);

// ---- processes ----------------------------------------------------------------------------------

const procs = [];
function start(name, exe, args) {
  const out = fs.openSync(path.join(opt.out, `${name}.log`), 'w');
  const p = spawn(exe, args, { stdio: ['ignore', out, out], env: process.env });
  p.exitInfo = null;
  p.on('exit', (code, signal) => { p.exitInfo = { code, signal }; });
  p.on('error', (e) => { p.exitInfo = { error: e.message }; });
  p.tbtName = name;
  procs.push(p);
  return p;
}

async function stopAll() {
  await Promise.all(procs.map((p) => new Promise((resolve) => {
    if (p.exitInfo) return resolve();
    const t = setTimeout(() => { p.kill('SIGKILL'); }, 5000);
    p.once('exit', () => { clearTimeout(t); resolve(); });
    p.kill('SIGTERM');
  })));
}

// ---- waiting: always bounded, always on a condition ---------------------------------------------

async function until(what, fn, timeoutS = 10, everyMs = 100) {
  const end = Date.now() + timeoutS * 1000;
  let last;
  for (;;) {
    try { last = await fn(); } catch (e) { last = `error: ${e.message}`; }
    if (last && !String(last).startsWith('error:')) return last;
    for (const p of procs) {
      if (p.exitInfo && !p.expectedExit) throw new Error(`${p.tbtName} exited (${JSON.stringify(p.exitInfo)}) while waiting for: ${what}`);
    }
    if (Date.now() > end) throw new Error(`timed out after ${timeoutS} s waiting for: ${what} (last: ${JSON.stringify(last)})`);
    await new Promise((r) => setTimeout(r, everyMs));
  }
}

async function api(method, p, body) {
  const res = await fetch(base + p, {
    method, headers: body ? { 'Content-Type': 'application/json' } : {},
    body: body ? JSON.stringify(body) : undefined,
  });
  const text = await res.text();
  if (!res.ok) throw new Error(`${method} ${p}: ${res.status} ${text}`);
  try { return JSON.parse(text); } catch { return text; }
}

function check(cond, what) {
  if (!cond) throw new Error(`assertion failed: ${what}`);
  log('ok:', what);
}

// ---- the test -----------------------------------------------------------------------------------

let context = null;
let page = null;
let shot = 0;
const pageErrors = [];
const pedalBodies = [];   // what the page sent to POST /api/pedal
const keyframeRequests = [];   // the page's POSTs under /api/keyframes: { path, body }

// The window sizes every step is looked at: the smallest the layout is made for, and a common
// large one. The steps run at the first.
const SIZES = [[1366, 768], [1920, 1080]];
const settle = () => page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
async function setSize([width, height]) {
  await page.setViewportSize({ width, height });
  await settle();
}

// A screenshot of the step at each window size, then back to the first.
async function screenshot(name) {
  ++shot;
  for (const size of SIZES) {
    if (SIZES.length > 1) await setSize(size);
    const file = path.join(opt.out, `${String(shot).padStart(2, '0')}_${name}_${size[0]}x${size[1]}.png`);
    await page.screenshot({ path: file });
    log('screenshot', file);
  }
  await setSize(SIZES[0]);
}

// The element's box in the viewport, for the layout checks.
const boxOf = (sel) => page.evaluate((q) => {
  const r = document.querySelector(q).getBoundingClientRect();
  return { x: r.x, y: r.y, w: r.width, h: r.height, right: r.right, bottom: r.bottom };
}, sel);

// Waits on the page itself (the page's own state from the event stream, its scene, its DOM).
function onPage(what, fn, arg, timeoutS = 10) {
  return page.waitForFunction(fn, arg, { timeout: timeoutS * 1000, polling: 50 })
    .then((h) => h.jsonValue())
    .catch((e) => { throw new Error(`timed out after ${timeoutS} s waiting on the page for: ${what} (${e.message.split('\n')[0]})`); });
}

const pageState = () => page.evaluate(() => window.tbt.state());
const drawn = (joint) => page.evaluate((j) => window.tbt.sceneInfo().angles[j], joint);

// Press the robot on the screen where the sensor's patch is drawn: mouse down, hold, up. The
// page turns the press into a touch of the virtual finger (press time = touch duration).
// The pointer down on the sensor's patch in the 3D view; returns the page's clock then.
async function pointerDownOn(sensor) {
  const pos = await page.evaluate((id) => window.tbt.sensorScreenPos(id), sensor);
  const picked = await page.evaluate(([x, y]) => window.tbt.pickAt(x, y), [pos.x, pos.y]);
  check(picked && picked.sensor === sensor, `the press at (${pos.x.toFixed(0)}, ${pos.y.toFixed(0)}) picks sensor ${sensor} (got ${JSON.stringify(picked)})`);
  await page.mouse.move(pos.x, pos.y);
  const down = await page.evaluate(() => performance.now());
  await page.mouse.down();
  return down;
}

async function pressSensor(sensor, holdMs) {
  await pointerDownOn(sensor);
  await page.waitForTimeout(holdMs);   // the press itself lasts this long (it is the input)
  const released = await page.evaluate(() => performance.now());
  await page.mouse.up();
  return released;
}

async function clickTimeline(t) {
  const x = await page.evaluate((tt) => window.tbt.timelineX(tt), t);
  const box = await page.locator('#timeline').boundingBox();
  await page.mouse.click(x, box.y + box.height - 14);   // below the marks: a seek, not a keyframe
}

// The robot is where the editor holds it: every drawn joint within tol of the posture at the
// playhead (the motion's joints are the robot's here).
async function settled(tol = 0.03) {
  return onPage('the robot to reach the posture at the playhead', ([tol]) => {
    const s = window.tbt.state(), a = window.tbt.sceneInfo().angles, m = window.tbt.motion();
    if (!s || !m || s.mode !== 'pause') return false;
    return m.joints.every((j, k) => Math.abs(a[j] - s.posture[k]) < tol);
  }, [tol], 15);
}

async function run() {
  const robotDir = path.join(tmp, 'interp');
  const editorDir = path.join(tmp, 'editor');
  fs.mkdirSync(robotDir);
  fs.mkdirSync(editorDir);
  // The user's totals from an earlier run: the page counts on from them.
  fs.mkdirSync(path.join(editorDir, 'motions'));
  fs.writeFileSync(path.join(editorDir, 'motions', 'counters.teacher.json'),
    JSON.stringify({ format: 'tbt-counters', version: 1, user: 'teacher', touches: 3, taught: 2, teach_failed: 0 }));
  log(`domain ${process.env.TBT_DOMAIN_ID ?? '(default)'}, port ${opt.port}, output ${opt.out}`);
  start('sim', opt.sim, []);
  const interpreter = start('interpreter', opt.interpreter,
    ['--data-dir', robotDir, '--user', 'teacher']);
  start('editor', opt.editor, ['--http-port', opt.port, '--data-dir', editorDir, '--web', opt.web]);
  await until('the editor to see the robot and the interpreter (GET /api/state health)', async () => {
    const s = await api('GET', '/api/state');
    return s.health.robot && s.health.interpreter && s.health.simulator;
  }, 40, 200);
  log('the editor sees the robot, simulator and interpreter');

  // The page's files come gzip-compressed even to a client that also accepts brotli (httplib's
  // brotli at its best quality took 3 s of CPU for three.js on every load).
  const served = await fetch(base + '/vendor/three.js', { headers: { 'Accept-Encoding': 'gzip, deflate, br' } });
  await served.arrayBuffer();
  check(served.ok && served.headers.get('content-encoding') === 'gzip',
    `the bundled three.js is served, gzip (${served.status}, ${served.headers.get('content-encoding')})`);
  const robot = await api('GET', '/api/robot');
  const urdf = await api('GET', '/api/robot/urdf');
  const linksWithBoxes = [...urdf.matchAll(/<link name="([^"]+)">/g)].map((m) => m[1]);
  const names = robot.motors.map((m) => m.name);
  // The head-top sensor: the head's patch facing up (same rule as the C++ tests' helper).
  const skin = await api('GET', '/api/robot/skin');
  const top = skin.split('\n').map((l) => l.split(',')).find((f) => f[2] === 'head' && Number(f[8]) > 0.9);
  check(top, 'the skin map has a head-top sensor');
  const head = Number(top[0]);
  const neck = 'm01.neckP';
  const arm = 'm16.lShP';

  // --- 1. the page loads with the robot drawn ---
  const profile = path.join(tmp, 'chromium-profile');
  context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: SIZES[0][0], height: SIZES[0][1] },
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking',
      '--disable-component-update', '--disable-sync', '--no-first-run'],
  });
  page = context.pages()[0] || await context.newPage();
  const consoleLog = fs.createWriteStream(path.join(opt.out, 'browser-console.log'));
  page.on('console', (m) => consoleLog.write(`${m.type()}: ${m.text()}\n`));
  page.on('pageerror', (e) => { pageErrors.push(e.message); consoleLog.write(`pageerror: ${e.message}\n`); });
  page.on('requestfailed', (r) => consoleLog.write(`requestfailed: ${r.url()}\n`));
  page.on('request', (r) => {
    if (r.method() === 'POST' && new URL(r.url()).pathname === '/api/pedal') pedalBodies.push(JSON.parse(r.postData()));
    if (r.method() === 'POST' && new URL(r.url()).pathname.startsWith('/api/keyframes')) {
      keyframeRequests.push({ path: new URL(r.url()).pathname, body: r.postData() ? JSON.parse(r.postData()) : null });
    }
  });
  await page.goto(base + '/');
  // Page load: measured and reported (the page's own performance.now() from navigation start),
  // not asserted: it depends on the machine.
  const firstState = await onPage('the first state shown', () => window.tbt && window.tbt.timing.firstState, null, 20);
  await onPage('the page to start (window.tbt.ready)', () => window.tbt && window.tbt.ready, null, 20);
  const timing = await page.evaluate(() => window.tbt.timing);
  fs.writeFileSync(path.join(opt.out, 'timing.json'), JSON.stringify(timing, null, 1));
  log(`page load (cold): first state ${(firstState / 1000).toFixed(2)} s, first 3D frame ${(timing.firstFrame / 1000).toFixed(2)} s ` +
      `(three.js module ${((timing.viewModule - timing.viewImport) / 1000).toFixed(2)} s)`);
  const scene = await onPage('the robot drawn and posed from the joints event', () => {
    const i = window.tbt.sceneInfo();
    return i.webgl && Object.keys(i.angles).length && window.tbt.stateCount > 0 ? i : false;
  });
  check(scene.webgl, 'WebGL works in headless chromium');
  check(linksWithBoxes.every((l) => scene.links.includes(l)),
    `every URDF link with geometry is drawn (${linksWithBoxes.length}: ${scene.links.length} drawn)`);
  check(scene.sensorMeshes === robot.sensors.length, `every sensor has a patch (${scene.sensorMeshes} of ${robot.sensors.length})`);
  // The user's totals are kept across runs, the curve is this run's: an empty curve says so.
  const empty = await onPage('the counters panel shows the earlier totals', () => {
    const e = document.querySelector('[data-testid="plot-empty"]');
    return document.querySelector('#touches').textContent === '3' && e ? e.textContent : false;
  }, null, 10);
  check(empty === 'none since the editor started (3 before)', `the empty curve says the touches were earlier ("${empty}")`);
  check(names.every((n) => n in scene.angles), 'every motor joint is posed');
  const [cx, cy, cz] = scene.com;
  check(Math.abs(cx) < 0.06 && Math.abs(cy) < 0.06 && cz > 0.1 && cz < 0.4,
    `the centre of mass is drawn over the feet (${scene.com.map((v) => v.toFixed(3)).join(', ')})`);
  // The CoG estimate (tbt-interpreter's rt/tbt/cog_state, relayed by the editor): drawn on the
  // floor with its support polygon under the drawn soles, balanced with a positive margin.
  const cogStanding = await onPage('the CoG estimate drawn under the robot, balanced', () => {
    const i = window.tbt.cogInfo();
    return i.shown === 'balanced' && i.drawn && i.drawn.visible && i.last.support_margin > 0 ? i : false;
  }, null, 15);
  const cogDrawn = cogStanding.drawn;
  check(cogDrawn.support.length >= 3 && cogDrawn.misfit < 0.01,
    `the estimate's support polygon (${cogDrawn.support.length} points) lies under the drawn soles (their centroids ${(cogDrawn.misfit * 1000).toFixed(1)} mm apart)`);
  const insidePolygon = (p, poly) => poly.every((a, k) => {
    const b = poly[(k + 1) % poly.length];
    return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0;   // counter-clockwise
  });
  check(insidePolygon(cogDrawn.cog, cogDrawn.support) && insidePolygon(cogDrawn.capture, cogDrawn.support),
    `the CoG's projection and the capture point are drawn inside it (${cogDrawn.cog.map((v) => v.toFixed(3)).join(', ')})`);
  check(cogStanding.readout.text === 'balanced' && /^margin [1-9]\d* mm · height \d+ mm · speed 0\.0\d m\/s$/.test(cogStanding.readout.numbers),
    `the readout: "${cogStanding.readout.text}", "${cogStanding.readout.numbers}"`);
  const apiCog = (await api('GET', '/api/state')).cog;
  check(apiCog && apiCog.frame === 'odom' && apiCog.state === 'balanced' && apiCog.support_margin > 0 && apiCog.support.length >= 3,
    `GET /api/state has the estimate (${apiCog && apiCog.state}, margin ${apiCog && (apiCog.support_margin * 1000).toFixed(0)} mm, ${apiCog && apiCog.support.length} support points)`);
  await page.uncheck('#show-cog');
  await onPage('the CoG drawing hidden by its toggle (the readout stays)', () => {
    const i = window.tbt.cogInfo();
    return i.drawn && !i.drawn.visible && i.readout.state === 'balanced';
  });
  check(await page.evaluate(() => localStorage.getItem('tbt.showCog')) === '0', 'the toggle is kept for the next load');
  await page.check('#show-cog');
  await onPage('the CoG drawn again', () => window.tbt.cogInfo().drawn.visible);
  const sliders = await page.locator('[data-testid^="slider-"]').count();
  check(sliders === names.length, `a slider per joint (${sliders})`);
  const limbs = await page.locator('#sliders details.limb > summary').allTextContents();
  check(['head', 'waist', 'left leg', 'right leg', 'left arm', 'right arm'].every((l) => limbs.includes(l)),
    `sliders grouped by limb: ${limbs.join(', ')}`);
  // The banner may say the simulator runs behind real time (a loaded machine): no process lost.
  check((await page.locator('#banner').getAttribute('data-lost')) === '' &&
        !(await page.locator('#banner').textContent()).includes('LOST'),
    'no lost-process banner while all run');
  check((await page.locator('#user').textContent()) === 'teacher', 'the user profile in use is shown');
  // Sliders: readable names from the description's codes, the limits at the ends.
  const neckInfo = robot.motors.find((m) => m.name === 'm01.neckP');
  const neckName = await page.locator('[data-testid="name-m01.neckP"]').textContent();
  check(neckName.startsWith('neck pitch') && neckName.includes('m01.neckP'), `the neck pitch slider is named readably: "${neckName}"`);
  check((await page.locator('[data-testid="name-m00.neckY"]').textContent()).startsWith('neck yaw'), 'm00.neckY reads "neck yaw"');
  check((await page.locator('[data-testid="name-m16.lShP"]').textContent()).startsWith('left shoulder pitch'), 'm16.lShP reads "left shoulder pitch"');
  const [lo, hi] = [await page.locator('[data-testid="min-m01.neckP"]').textContent(), await page.locator('[data-testid="max-m01.neckP"]').textContent()];
  check(lo === `${(neckInfo.lower * 180 / Math.PI).toFixed(0)}°` && hi === `${(neckInfo.upper * 180 / Math.PI).toFixed(0)}°`,
    `the neck pitch limits are shown at the slider's ends (${lo} … ${hi})`);

  // Layout: the robot, the interpretation and the sliders visible together, at both sizes.
  for (const size of SIZES) {
    await setSize(size);
    const [vw, vh] = size;
    const boxes = {};
    for (const [k, q] of Object.entries({ view: '#view-3d', interp: '#interp-box', sliders: '#sliders-box', skin: '#skin-map', timeline: '#timeline', tracks: '#tl-tracks-box', log: '#log-box' })) boxes[k] = await boxOf(q);
    const inside = (b) => b.x >= 0 && b.y >= 0 && b.right <= vw + 0.5 && b.w > 0 && b.h > 0 && b.y < vh;
    check(Object.values(boxes).every(inside), `at ${vw}x${vh} every panel is on screen: ${JSON.stringify(Object.fromEntries(Object.entries(boxes).map(([k, b]) => [k, [b.x, b.y, b.w, b.h].map(Math.round)])))}`);
    check(boxes.view.w >= 360 && boxes.view.h >= 280, `at ${vw}x${vh} the 3D view is ${Math.round(boxes.view.w)}x${Math.round(boxes.view.h)} px`);
    const column = await boxOf('#side-b');
    const slidersShown = Math.min(boxes.sliders.bottom, column.bottom) - Math.max(boxes.sliders.y, column.y);
    check(slidersShown >= 200 && boxes.interp.bottom <= boxes.timeline.y, `at ${vw}x${vh} the sliders show ${Math.round(slidersShown)} px, beside the interpretation`);
    check(boxes.interp.right <= boxes.sliders.x + 1 || boxes.interp.bottom <= boxes.sliders.y + 1, 'the interpretation and the sliders do not overlap');
    const slider = await boxOf('[data-testid="slider-m01.neckP"]');
    check(slider.w >= 150, `at ${vw}x${vh} a slider is ${Math.round(slider.w)} px long (neck pitch: ${(slider.w / ((neckInfo.upper - neckInfo.lower) * 180 / Math.PI)).toFixed(1)} px per degree)`);
  }
  // Narrower than the layout is made for (1024x700): one column, the sliders right after the
  // interpretation, still reachable without scrolling.
  await setSize([1024, 700]);
  const narrow = { interp: await boxOf('#interp-box'), sliders: await boxOf('#sliders-box'), side: await boxOf('#side') };
  check(narrow.sliders.y >= narrow.interp.bottom && narrow.sliders.y < narrow.side.bottom - 80 && narrow.sliders.x < narrow.side.right,
    `at 1024x700 the sliders follow the interpretation in one column (interpretation ends at ${Math.round(narrow.interp.bottom)}, sliders start at ${Math.round(narrow.sliders.y)} px)`);
  await setSize(SIZES[0]);
  // The side panel's width follows its drag bar.
  const sideBefore = await boxOf('#side');
  const bar = await boxOf('#side-resizer');
  await page.mouse.move(bar.x + bar.w / 2, bar.y + 100);
  await page.mouse.down();
  await page.mouse.move(bar.x + bar.w / 2 - 120, bar.y + 100, { steps: 6 });
  await page.mouse.up();
  const sideAfter = await boxOf('#side');
  check(Math.abs(sideAfter.w - sideBefore.w - 120) < 8, `dragging the side panel's bar 120 px widens it from ${Math.round(sideBefore.w)} to ${Math.round(sideAfter.w)} px`);
  await page.mouse.move(bar.x + bar.w / 2 - 120, bar.y + 100);
  await page.mouse.down();
  await page.mouse.move(bar.x + bar.w / 2, bar.y + 100, { steps: 6 });
  await page.mouse.up();

  // The skin map: every sensor once, in the view its patch faces; a colour scale with values.
  const cells = await page.evaluate(() => window.tbt.skinMapInfo());
  check(cells.filter(Boolean).length === robot.sensors.length, `the skin map draws every sensor (${cells.filter(Boolean).length})`);
  const viewOf = (name) => cells[robot.sensors.find((x) => x.name === name).id].view;
  check(viewOf('s80.headTopF') === 'top' && viewOf('s43.upBack') === 'back' && viewOf('s16.lHeelIn') === 'underside' &&
    viewOf('s37.chest') === 'front', 'the head top, the back, the soles and the chest are in their views of the unfolded skin');
  const scale = await page.locator('#skin-scale .scale-label').allTextContents();
  check(scale[0] === '0' && scale.at(-1) === '1' && scale.some((t) => t.includes('pressed')), `the colour scale has values: ${scale.join(' · ')}`);
  await page.hover(`[data-testid="skin-cell-${head}"]`);
  const hoverText = await onPage('the hovered patch named with its pressure', () => {
    const t = document.querySelector('#skin-hover').textContent;
    return t.includes('of full scale') ? t : false;
  });
  check(hoverText.startsWith(`${robot.sensors[head].name} (head top front, head): 0.`), `hovering a patch of the map: ${hoverText}`);
  const pos = await page.evaluate((id) => window.tbt.sensorScreenPos(id), head);
  await page.mouse.move(pos.x, pos.y);
  const hover3d = await onPage('the patch under the pointer in the 3D view named', (name) => {
    const t = document.querySelector('#hover-info').textContent;
    return t.startsWith(name) ? t : false;
  }, robot.sensors[head].name);
  check(/N$/.test(hover3d), `hovering the head top in 3D: ${hover3d}`);
  await page.mouse.move(5, 5);
  await screenshot('loaded');

  // --- 2. save and load through the page, then play moves the robot ---
  const zero = names.map(() => 0);
  const up = names.map((n) => (n === arm ? -1.0 : 0));
  await api('PUT', '/api/motion', {
    format: 'tbt-motion', version: 1, name: 'web_test', joints: names, interpolation: 'linear',
    keyframes: [{ time: 0, position: zero }, { time: 0.6, position: up }, { time: 1.2, position: zero },
      { time: 3.0, position: zero }],
  });
  await page.fill('#save-name', 'web_test');
  await page.click('#save');
  await onPage('the saved motion in the list', () => [...document.querySelectorAll('#motion-list option')].some((o) => o.value === 'web_test'));
  check((await api('GET', '/api/motions')).motions.includes('web_test'), 'Save wrote the motion');
  // New, with nothing unsaved: no question, one keyframe standing straight.
  const dialogs = [];
  const answer = (accept) => page.once('dialog', (d) => { dialogs.push(d.message()); return accept ? d.accept() : d.dismiss(); });
  await page.click('#new-motion');
  await onPage('the new motion shown (1 keyframe mark)', () =>
    window.tbt.state().motion === 'untitled' && document.querySelectorAll('[data-testid^="keyframe-"]').length === 1);
  check(dialogs.length === 0, `New asked nothing with the motion saved: ${dialogs}`);
  check((await api('GET', '/api/motion')).keyframes[0].position.every((q) => q === 0), 'the new keyframe stands straight');
  // Saved under another motion's name: asked first; dismissed, that file stays as it was.
  await page.fill('#save-name', 'web_test');
  answer(false);
  await page.click('#save');
  await onPage('Save refused in the log', () => document.querySelector('#log').textContent.includes("the saved 'web_test' is kept"));
  check(dialogs.length === 1 && dialogs[0].includes("'web_test' is saved already"), `Save asked before replacing web_test: ${dialogs}`);
  check((await api('GET', '/api/state')).motion === 'untitled', 'a dismissed Save saved nothing');
  dialogs.length = 0;
  // Unsaved edits: Load asks first; dismissed, nothing is replaced.
  await api('POST', '/api/joints', { [names[0]]: 0.3 });
  await onPage('the edit shown unsaved', () => window.tbt.state().saved === false);
  await page.selectOption('#motion-list', 'web_test');
  answer(false);
  await page.click('#load');
  await onPage('Load refused in the log', () => document.querySelector('#log').textContent.includes('not loaded'));
  check(dialogs.length === 1 && dialogs[0].includes("'untitled' has unsaved changes"), `Load asked about the unsaved edit: ${dialogs}`);
  check((await api('GET', '/api/state')).motion === 'untitled', 'a dismissed Load replaced nothing');
  answer(true);
  await page.click('#load');
  await onPage('the loaded motion on the timeline (4 keyframe marks)', () =>
    window.tbt.state().motion === 'web_test' && document.querySelectorAll('[data-testid^="keyframe-"]').length === 4);
  check(dialogs.length === 2, 'Load asked again');
  // Saved under its own file's name: nothing to ask.
  await page.fill('#save-name', 'web_test');
  await page.click('#save');
  await onPage('saved as web_test in the log', () => document.querySelector('#log').textContent.includes('saved ') &&
    window.tbt.state().file === 'web_test');
  check(dialogs.length === 2, `Save over the motion's own file asked: ${dialogs}`);
  log('ok: New, then Load past an unsaved edit once confirmed, brought the saved motion back (4 keyframes on the timeline)');
  await settled();
  const armBefore = await drawn(arm);
  await page.click('#play');
  await onPage(`the robot's ${arm} drawn moving when playing`, ([j, a0]) =>
    Math.abs(window.tbt.sceneInfo().angles[j] - a0) > 0.4, [arm, armBefore], 10);
  check(['play', 'soft_start'].includes((await pageState()).mode), 'the editor is playing');
  await screenshot('playing');

  // --- 3. pause ---
  await page.click('#pause');
  await onPage('mode pause', () => window.tbt.state().mode === 'pause');
  const paused = await pageState();
  const count = await page.evaluate(() => window.tbt.stateCount);
  await onPage('10 more state events', (c) => window.tbt.stateCount >= c + 10, count);
  const later = await pageState();
  check(later.mode === 'pause' && Math.abs(later.playhead - paused.playhead) < 1e-9,
    `paused: the playhead stays at ${paused.playhead.toFixed(2)} s`);
  await screenshot('paused');

  // --- 4. a click on the head lights its sensor ---
  await clickTimeline(0);
  await onPage('the playhead at 0 after a click on the timeline', () => window.tbt.state().playhead < 0.015);
  await settled();
  // How hard a click presses: the "press" slider, 15 % of full scale unless chosen (harder on an
  // arm topples the simulated robot); this press at 50 %, which the skin then reads.
  check(await page.locator('[data-testid="press-force-value"]').textContent() === '15 %',
    'a click presses with 15 % of full scale by default');
  await page.locator('[data-testid="press-force"]').fill('0.5');
  check(await page.locator('[data-testid="press-force-value"]').textContent() === '50 %',
    'the press slider set to 50 %');
  check(await page.evaluate(() => localStorage.getItem('tbt.pressForce')) === '0.5',
    'the press strength is kept for the next load');
  // "hold the robot": a steady hand on the simulated trunk, as the simulator reports it.
  check(!(await page.locator('[data-testid="hold"]').isChecked()), 'the robot is not held at first');
  await page.locator('[data-testid="hold"]').check();
  await onPage('the editor\'s health says the robot is held', () => window.tbt.state().health.held === true);
  check(await page.locator('[data-testid="hold"]').isChecked(), 'the hold box stays checked');
  await page.locator('[data-testid="hold"]').uncheck();
  await onPage('the editor\'s health says the robot is let go', () => window.tbt.state().health.held === false);
  const touchesBefore = (await pageState()).touches;
  // The finger presses while the pointer is down: the skin reads it, live, before the release.
  const down = await pointerDownOn(head);
  const lit = await onPage(`the head-top patch (sensor ${head}) drawn red while the pointer is down`, ([id, t]) => {
    const i = window.tbt.sceneInfo(), m = window.tbt.skinMapInfo()[id];
    return i.lastRed[id] > t && i.red.includes(id) && m.pressure >= 0.25 ? { ...i, mapFill: m.fill } : false;
  }, [head, down], 15);  // a bound for a loaded machine (software WebGL), like the others
  const live = await onPage('the touch shown live: the skin reading while the finger presses', () => {
    const i = document.querySelector('#touch-info');
    return i.dataset.pressing === '1' && Number(i.dataset.peak) >= 0.25 && /^touching /.test(i.textContent) ? i.textContent : false;
  }, null, 10);
  check(/touching s80\.headTopF \(head top front\): the skin reads 0\.\d\d \(\d+\.\d N\)/.test(live), `live pressure while pressing: ${live}`);
  // Held past the finger's first window (1 s): still pressing, renewed, not lifted.
  const heldLive = await onPage('the skin reading 1.6 s after the pointer went down', (t) => {
    const i = document.querySelector('#touch-info');
    return performance.now() - t > 1600 && i.dataset.pressing === '1' ? Number(i.dataset.live) : false;
  }, down, 10);
  check(heldLive >= 0.25, `the press held 1.6 s still reads ${heldLive.toFixed(2)} (renewed while the pointer is down)`);
  await page.mouse.up();
  const liftedText = await onPage('the readout says the finger lifted', () => {
    const i = document.querySelector('#touch-info');
    return /the finger lifted$/.test(i.textContent) ? i.textContent : false;
  }, null, 10);
  check(/^s80\.headTopF \(head top front\): peak 0\.\d\d/.test(liftedText), `after the release: ${liftedText}`);
  check(Number(await page.evaluate(() => document.querySelector('#touch-info').dataset.live)) < 0.1,
    'the skin reads nothing once the finger lifted');
  const mapCell = lit.mapFill;
  const rgb = mapCell.match(/\d+/g).map(Number);
  // At least the colour of "pressed" (0.25 of full scale: rgb(193,55,84)), whatever instant of the
  // press the page sampled (a loaded machine samples the rise or the fall as often as the top).
  check(rgb[0] >= 193 && rgb[2] <= 85, `the head top is red on the skin map too (${mapCell})`);
  await screenshot('touch_head_red');
  const c = lit.colors[head];
  // The same bound as the map's: the colour of "pressed" at least (the 3D view samples the press
  // at its own instant: rgb 0.77 0.22 0.31, 197/57/79 of 255, is 0.27 of full scale).
  check(c[0] >= 192.5 / 255 && c[1] < 0.35 && c[2] <= 85.5 / 255, `the pressed patch is red (rgb ${c.map((x) => x.toFixed(2)).join(' ')})`);
  const sensorLink = Object.fromEntries(robot.sensors.map((s) => [s.id, s.link]));
  const feet = new Set(['l_foot', 'r_foot']);
  const elsewhere = lit.red.filter((id) => sensorLink[id] !== 'head' && !feet.has(sensorLink[id]));
  check(elsewhere.length === 0, `only the head (and the soles carrying the weight) are red (others: ${elsewhere})`);
  await onPage('the final interpretation of the press (touches + 1)', (n) => window.tbt.state().touches === n + 1, touchesBefore, 15);
  await onPage('the interpretation panel', () => /episode \d+$/.test(document.querySelector('#interp-episode').textContent));
  const headName = robot.sensors.find((s) => s.id === head).name;
  const readText = await onPage('the panel names the sensor the skin read', (name) => {
    const t = document.querySelector('#interp-touch').textContent;
    return t.includes(name) ? t : false;
  }, headName);
  check(/^touch read: /.test(readText), `the panel shows the touch as read: ${readText}`);
  check((await pageState()).keyframes === 4, 'an untaught press adds no keyframe');
  check((await pageState()).touches === touchesBefore + 1, 'a press held 1.6 s (renewed every 0.2 s) is one touch');

  // --- 5. pedal (space) + slider + release teaches ---
  const teachDeg = 17;                             // ≈ 0.3 rad (the slider's step is 0.5°)
  const shownEpisode = await onPage('the shown episode, final', () => {
    const e = window.tbt.shownEpisode();
    return e && e.final ? e.episode : false;
  });
  await page.keyboard.down('Space');
  await onPage('mode teach while the space key is held', () => window.tbt.state().mode === 'teach');
  check(await page.locator('#teaching').isVisible(), 'the page says it is teaching');
  check(/TEACHING/.test(await page.locator('#teaching').textContent()), 'the teaching banner reads TEACHING');
  const pressedBody = pedalBodies.filter((b) => b.pressed).at(-1);
  check(pressedBody && pressedBody.episode === shownEpisode,
    `the pedal asks to teach the episode the panel shows (${JSON.stringify(pressedBody)}, shown ${shownEpisode})`);
  const teachText = await onPage('the page says which touch is taught', ([ep, name]) => {
    const t = document.querySelector('#teach-touch');
    return !t.hidden && t.textContent.startsWith(`Teaching touch #${ep}: ${name} `) ? t.textContent : false;
  }, [shownEpisode, headName]);
  check(/^Teaching touch #\d+: \S+ \d\.\d\d/.test(teachText), `the touch to be taught is shown: ${teachText}`);
  await page.fill(`[data-testid="slider-${neck}"]`, String(teachDeg));   // the range input itself
  await onPage(`the posture's ${neck} at ${teachDeg}° and the robot drawn there`, ([j, d]) => {
    const s = window.tbt.state(), m = window.tbt.motion();
    const k = m.joints.indexOf(j);
    return Math.abs(s.posture[k] - d * Math.PI / 180) < 0.01 &&
      Math.abs(window.tbt.sceneInfo().angles[j] - d * Math.PI / 180) < 0.04;
  }, [neck, teachDeg], 10);
  const box = Number(await page.inputValue(`[data-testid="value-${neck}"]`));
  check(Math.abs(box - teachDeg) < 0.06, `the ${neck} number box beside the slider shows ${box}°`);
  await screenshot('teaching');
  await page.keyboard.up('Space');
  await onPage('taught + 1 after the release', () => window.tbt.state().taught === 3 && window.tbt.state().mode === 'pause', null, 15);
  await onPage('the counters panel shows the taught instruction', () =>
    document.querySelector('#taught').textContent === '3' && document.querySelector('[data-testid="plot-taught"]'), null, 5);
  await screenshot('taught');

  // --- 6. the same click later changes the posture as taught ---
  await clickTimeline(2.0);
  await onPage('the playhead near 2 s', () => Math.abs(window.tbt.state().playhead - 2.0) < 0.05);
  await settled();
  const at = await pageState();
  const kNeck = names.indexOf(neck);
  const neckBefore = at.posture[kNeck];
  const keyframesBefore = at.keyframes;
  const motionBefore = JSON.stringify((await api('GET', '/api/motion')).keyframes);
  await pressSensor(head, 1000);
  const after = await onPage('the taught change applied at the playhead (touches + 1, a keyframe more)', ([n, k]) => {
    const s = window.tbt.state();
    return s.touches === n + 1 && s.keyframes === k + 1 ? s : false;
  }, [at.touches, keyframesBefore], 15);
  const change = after.posture[kNeck] - neckBefore;
  const taughtRad = teachDeg * Math.PI / 180;
  check(Math.abs(change - taughtRad) < 0.07, `the neck pitch goes up by about the taught ${taughtRad.toFixed(3)} rad (by ${change.toFixed(3)})`);
  await onPage(`the ${neck} slider follows`, ([j, v]) => Math.abs(Number(document.querySelector(`[data-testid="slider-${j}"]`).value) - v) < 0.6,
    [neck, after.posture[kNeck] * 180 / Math.PI]);
  const row = await onPage('the interpretation panel lists the neck change and its example', (j) => {
    const r = document.querySelector(`#interp-change tr[data-joint="${j}"]`);
    return r && document.querySelector('#interp-examples .example') ? r.textContent : false;
  }, neck);
  check(/\+1[3-9]\.\d°|\+2[0-1]\.\d°/.test(row), `the panel shows the predicted change: ${row}`);
  await onPage('the robot drawn at the new neck pitch', ([j, v]) => Math.abs(window.tbt.sceneInfo().angles[j] - v) < 0.07,
    [neck, after.posture[kNeck]], 10);
  await screenshot('taught_touch_applied');

  // --- 7. undo restores it ---
  await page.click('#undo');
  await onPage('undo: the keyframe count back', (k) => window.tbt.state().keyframes === k, keyframesBefore);
  const undone = await pageState();
  check(Math.abs(undone.posture[kNeck] - neckBefore) < 1e-6, `undo restores the neck posture (${undone.posture[kNeck].toFixed(3)})`);
  check(JSON.stringify((await api('GET', '/api/motion')).keyframes) === motionBefore, 'undo restores the keyframes exactly');
  await onPage('the robot drawn back', ([j, v]) => Math.abs(window.tbt.sceneInfo().angles[j] - v) < 0.05, [neck, neckBefore], 10);
  await screenshot('undone');

  // --- 7a'. the skin map's patch presses as the 3D one does (then undone again) ---
  const cell = page.locator(`[data-testid="skin-cell-${head}"]`);
  const cellBox = await cell.boundingBox();
  check(cellBox && cellBox.width > 0, 'the head-top patch is drawn on the skin map');
  const atMap = await pageState();
  await page.mouse.move(cellBox.x + cellBox.width / 2, cellBox.y + cellBox.height / 2);
  await page.mouse.down();
  await page.waitForTimeout(1000);
  await page.mouse.up();
  const mapped = await onPage('a press on the skin map: the taught change applied (touches + 1, a keyframe more)', ([n, k]) => {
    const s = window.tbt.state();
    return s.touches === n + 1 && s.keyframes === k + 1 ? s : false;
  }, [atMap.touches, keyframesBefore], 15);
  const mapChange = mapped.posture[kNeck] - atMap.posture[kNeck];
  check(Math.abs(mapChange - taughtRad) < 0.07, `the skin map's press raises the neck pitch as taught (by ${mapChange.toFixed(3)})`);
  await page.click('#undo');
  await onPage('undo: the keyframe count back again', (k) => window.tbt.state().keyframes === k, keyframesBefore);

  // --- 7a''. Shift keeps a finger down: two patches pressed together are one touch ---
  const backPatch = (robot.sensors.find((s) => s.name === 's43.upBack') || { id: -1 }).id;
  check(backPatch >= 0, 'the robot has an upper-back patch');
  // Held: two fingers at the press slider's 50 % (5 N on the upper back) topple the robot unheld.
  await page.locator('[data-testid="hold"]').check();
  await onPage('held for the two-finger touch', () => window.tbt.state().health.held === true);
  const atCombo = await pageState();
  await page.keyboard.down('Shift');
  for (const id of [head, backPatch]) {
    const b = await page.locator(`[data-testid="skin-cell-${id}"]`).boundingBox();
    await page.mouse.move(b.x + b.width / 2, b.y + b.height / 2);
    await page.mouse.down();
    await page.waitForTimeout(300);
    await page.mouse.up();
  }
  const both = await onPage('both fingers kept down while Shift is held', () => {
    const t = document.querySelector('#touch-info');
    return t.dataset.pressing === '1' && t.textContent.includes('with') ? t.textContent : false;
  }, null, 5);
  check(both.includes(headName) && both.includes('s43.upBack'), `the view names both fingers: ${both}`);
  await page.keyboard.up('Shift');
  const combo = await onPage('one touch of both patches after Shift is released', (n) => {
    const s = window.tbt.state();
    const t = document.querySelector('#interp-touch').textContent;
    return s.touches > n ? `${s.touches - n} touch(es): ${t}` : false;
  }, atCombo.touches, 15);
  check(combo.startsWith('1 touch') && combo.includes(headName) && combo.includes('s43.upBack'),
    `one touch, and the interpretation's touch holds both patches: ${combo}`);
  await page.waitForTimeout(1500);
  check((await pageState()).touches === atCombo.touches + 1, 'the two fingers were one touch, not two');
  if ((await pageState()).keyframes !== keyframesBefore) {
    await page.click('#undo');
    await onPage('undo: the keyframes back after the two-finger touch', (k) => window.tbt.state().keyframes === k, keyframesBefore);
  }
  await page.locator('[data-testid="hold"]').uncheck();
  await onPage('let go after the two-finger touch', () => window.tbt.state().health.held === false);

  // --- 7a. a press beside the taught patch is read as that patch (the interpreter's near patches) ---
  const beside = (robot.sensors.find((s) => s.name === 's81.headTopB') || { id: -1 }).id;
  check(beside >= 0 && beside !== head, 'the head top has a back patch');
  const at7 = await pageState();
  await pressSensor(beside, 1000);
  const nearRead = await onPage('the untaught head-top back patch answered as the taught front one', (n) => {
    const t = document.querySelector('#interp-touch');
    return window.tbt.state().touches === n + 1 && t.dataset.readAs ? t.textContent : false;
  }, at7.touches, 15);
  check(nearRead.includes(`read as ${headName}, the nearest taught patch`), `the panel says how it read the press: ${nearRead}`);
  const nearAfter = await onPage('its change applied (a keyframe more)', (k) => {
    const s = window.tbt.state();
    return s.keyframes === k + 1 ? s : false;
  }, at7.keyframes, 15);
  check(nearAfter.posture[kNeck] - at7.posture[kNeck] > 0.2,
    `the neck pitch goes up as taught on the front patch (by ${(nearAfter.posture[kNeck] - at7.posture[kNeck]).toFixed(3)})`);
  await page.click('#undo');
  await onPage('undo: the keyframe count back again', (k) => window.tbt.state().keyframes === k, at7.keyframes);

  // --- 7b. the taught example is listed, and disabling it is one click ---
  const listed = await onPage('the taught example listed with its touch and change', ([name, j]) => {
    const rows = [...document.querySelectorAll('#examples .ex-row')];
    if (rows.length !== 1) return false;
    const t = rows[0].textContent;
    return t.includes(name) && t.includes(j) ? { id: Number(rows[0].dataset.testid.split('-')[1]), text: t } : false;
  }, [headName, neck]);
  check(/change: m01\.neckP \+1[6-8]\.\d°/.test(listed.text), `the example shows the shown change in degrees: ${listed.text}`);
  await page.click(`[data-testid="example-toggle-${listed.id}"]`);
  await onPage('the example shown disabled', (id) => {
    const r = document.querySelector(`[data-testid="example-${id}"]`);
    return r && r.dataset.state === 'disabled' &&
      document.querySelector(`[data-testid="example-toggle-${id}"]`).textContent === 'enable';
  }, listed.id);
  const afterDisable = await api('GET', '/api/examples');
  check(afterDisable.examples.length === 1 && afterDisable.examples[0].state === 'disabled',
    `the editor lists example #${listed.id} disabled`);
  await screenshot('example_disabled');

  // --- 8. keyframes on the timeline: drag one, add one at the playhead, delete it ---
  const times = () => page.evaluate(() => window.tbt.motion().keyframes.map((k) => k.time));
  const from = await page.evaluate((t) => ({ x: window.tbt.timelineX(t), y: window.tbt.timelineMarkY() }),
    (await times()).at(-1));
  const to = await page.evaluate(() => window.tbt.timelineX(2.5));
  await page.mouse.move(from.x, from.y);
  await page.mouse.down();
  await page.mouse.move(to, from.y, { steps: 8 });
  await page.mouse.up();
  await onPage('the dragged keyframe at 2.5 s', () => {
    const t = window.tbt.motion().keyframes.map((k) => k.time);
    return t.some((x) => Math.abs(x - 2.5) < 0.015) && !t.some((x) => Math.abs(x - 3.0) < 0.015);
  });
  log('ok: dragging the last mark moved its keyframe to 2.5 s');
  const n = (await times()).length;
  await page.click('#kf-add');
  await onPage('a keyframe added at the playhead', ([k, t]) => window.tbt.motion().keyframes.length === k + 1 &&
    window.tbt.motion().keyframes.some((f) => Math.abs(f.time - t) < 1e-6), [n, undone.playhead]);
  await onPage('the new keyframe selected', () => document.querySelector('.tl-key.selected') !== null);
  await page.click('#kf-delete');
  await onPage('the selected keyframe deleted', (k) => window.tbt.motion().keyframes.length === k, n);
  log('ok: + keyframe added one at the playhead, delete removed it');
  await screenshot('keyframes_edited');

  // --- 8c. the timeline: tracks and curves, zoom, select / copy / paste / delete, keys ---
  const tl = () => page.evaluate(() => window.tbt.timelineInfo());
  const limbRows = ['head', 'waist', 'left leg', 'right leg', 'left arm', 'right arm'].map((l) => `limb:${l}`);
  let tli = await tl();
  check(limbRows.every((r) => tli.rows.includes(r)), `a track per limb: ${tli.rows.join(', ')}`);
  await page.click('[data-testid="track-toggle-left-arm"]');
  tli = await onPage('the left arm track opened into a track per joint', () => {
    const i = window.tbt.timelineInfo();
    return ['joint:m16.lShP', 'joint:m17.lShR', 'joint:m18.lElbow'].every((r) => i.rows.includes(r)) ? i : false;
  });
  const ys = (d) => new Set(d.slice(1).split(' L').map((p) => Math.round(Number(p.split(',')[1]))));
  const armCurve = tli.curves.filter((c) => c.joint === arm).at(-1);
  check(ys(armCurve.d).size >= 2, `the ${arm} curve follows its keyframes (y values ${[...ys(armCurve.d)].join(', ')})`);
  await page.selectOption('#interpolation', 'smooth');
  const smooth = await onPage('the curves drawn smooth (sampled between keyframes)', (j) => {
    const c = window.tbt.timelineInfo().curves.filter((x) => x.joint === j).at(-1);
    return c && c.d.split(' L').length > 40 ? c.d.split(' L').length : false;
  }, arm);
  log(`ok: the smooth ${arm} curve has ${smooth} points`);
  // The curves are the editor's interpolation: the posture it holds at an instant is what the
  // timeline draws there, smooth and linear.
  const curveMatches = async (what) => {
    const values = [];
    for (const t of [0.16, 1.0, 1.86]) {
      await clickTimeline(t);
      const s = await onPage(`the playhead at ${t} s`, (tt) => (Math.abs(window.tbt.state().playhead - tt) < 0.015 ? window.tbt.state() : false), t);
      const drawn = await page.evaluate(([j, tt]) => window.tbt.curveAt(j, tt), [arm, s.playhead]);
      const held = s.posture[names.indexOf(arm)];
      check(Math.abs(drawn - held) < 1e-6, `${what}: at ${s.playhead.toFixed(2)} s the ${arm} curve (${drawn.toFixed(4)}) is the editor's posture (${held.toFixed(4)})`);
      values.push(drawn);
    }
    return values;
  };
  const smoothValues = await curveMatches('smooth');
  await screenshot('timeline_tracks');
  await page.selectOption('#interpolation', 'linear');
  await onPage('linear again', () => window.tbt.state().interpolation === 'linear');
  await onPage('the linear motion shown', () => window.tbt.motion().interpolation === 'linear');
  const linearValues = await curveMatches('linear');
  check(Math.abs(smoothValues[0] - linearValues[0]) > 0.05, `smooth and linear differ between keyframes (${smoothValues[0].toFixed(3)} vs ${linearValues[0].toFixed(3)} rad at 0.16 s)`);
  const span0 = (await tl()).span;
  await page.click('#zoom-in');
  const zin = await tl();
  check(Math.abs(zin.span - span0 / 2) < 1e-9, `zoom in halves the visible span (${span0.toFixed(2)} → ${zin.span.toFixed(2)} s; labels ${zin.labels.join(' ')})`);
  const ruler = await boxOf('#timeline');
  await page.mouse.move(ruler.x + ruler.w * 0.5, ruler.y + 48);
  await page.mouse.wheel(0, 600);
  const zout = await onPage('the wheel over the ruler zooms out', (sp) => {
    const i = window.tbt.timelineInfo();
    return i.span > sp * 1.5 ? i : false;
  }, zin.span);
  await page.click('#zoom-in');
  const zin2 = await tl();
  await page.mouse.move(ruler.x + ruler.w * 0.5, ruler.y + 48);
  await page.keyboard.down('Shift');
  await page.mouse.wheel(0, 300);
  await page.keyboard.up('Shift');
  const panned = await onPage('Shift+wheel pans the time', (t0) => {
    const i = window.tbt.timelineInfo();
    return i.t0 > t0 + 0.05 ? i : false;
  }, zin2.t0);
  check(panned.labels[0] !== zin2.labels[0], `panned from ${zin2.t0.toFixed(2)} s to ${panned.t0.toFixed(2)} s (first label ${zin2.labels[0]} → ${panned.labels[0]}); zoomed out to ${zout.span.toFixed(2)} s before`);
  await page.click('#zoom-fit');
  check((await tl()).t0 === 0, 'fit shows the motion from 0');

  const keyframes = async () => (await api('GET', '/api/motion')).keyframes;
  const before = await keyframes();
  const markAt = (t) => page.evaluate((tt) => ({ x: window.tbt.timelineX(tt), y: window.tbt.timelineMarkY() }), t);
  let mk = await markAt(before[1].time);
  await page.mouse.click(mk.x, mk.y);
  await onPage('a click on mark 1 selects it', () => JSON.stringify(window.tbt.timelineInfo().selected) === '[1]');
  await page.keyboard.press('Control+c');
  await clickTimeline(2.0);
  await onPage('the playhead at 2 s', () => Math.abs(window.tbt.state().playhead - 2.0) < 0.015);
  await page.keyboard.press('Control+v');
  await onPage('Ctrl+V pastes the copied keyframe at the playhead', (n) => {
    const k = window.tbt.motion().keyframes;
    return k.length === n + 1 && k.some((f) => Math.abs(f.time - 2.0) < 1e-6);
  }, before.length);
  const pastedKf = (await keyframes()).find((k) => Math.abs(k.time - 2.0) < 1e-6);
  check(JSON.stringify(pastedKf.position) === JSON.stringify(before[1].position), 'the pasted keyframe holds the copied posture');
  await onPage('the pasted keyframe selected', () => window.tbt.timelineInfo().selected.length === 1);
  await page.keyboard.press('Delete');
  await onPage('Delete removes the selected (pasted) keyframe', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(before));
  mk = await markAt(before[1].time);
  const mk2 = await markAt(before[2].time);
  await page.mouse.click(mk.x, mk.y);
  await page.keyboard.down('Shift');
  await page.mouse.click(mk2.x, mk2.y);
  await page.keyboard.up('Shift');
  await onPage('Shift+click adds mark 2 to the selection', () => JSON.stringify(window.tbt.timelineInfo().selected) === '[1,2]');
  await page.keyboard.press('Delete');
  await onPage('Delete removes both selected keyframes', (n) => window.tbt.motion().keyframes.length === n - 2, before.length);
  await page.keyboard.press('Control+z');
  await onPage('one undo brings both back, exactly', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(before));
  check(JSON.stringify(await keyframes()) === JSON.stringify(before), 'the deletion of a selection is one undo step');
  await page.keyboard.press('Escape');
  const [b0, b1] = [await page.evaluate(() => window.tbt.timelineX(0.3)), await page.evaluate(() => window.tbt.timelineX(1.5))];
  const rulerBox = await boxOf('#timeline');
  await page.keyboard.down('Shift');
  await page.mouse.move(b0, rulerBox.y + 48);
  await page.mouse.down();
  await page.mouse.move(b1, rulerBox.y + 48, { steps: 6 });
  await page.mouse.up();
  await page.keyboard.up('Shift');
  await onPage('Shift+drag from 0.3 to 1.5 s selects the keyframes at 0.6 and 1.2 s', () => JSON.stringify(window.tbt.timelineInfo().selected) === '[1,2]');
  // The selection moved together by Alt+→ (0.1 s): one edit, one undo step.
  await page.keyboard.press('Alt+ArrowRight');
  const shifted = await onPage('Alt+→ moves both selected keyframes by 0.1 s', ([a, b]) => {
    const t = window.tbt.motion().keyframes.map((k) => k.time);
    return t.some((x) => Math.abs(x - a - 0.1) < 1e-6) && t.some((x) => Math.abs(x - b - 0.1) < 1e-6) ? t : false;
  }, [before[1].time, before[2].time]);
  check(shifted.length === before.length, `the move keeps every keyframe (${shifted.map((t) => t.toFixed(2)).join(', ')})`);
  await onPage('both still selected after the move', () => JSON.stringify(window.tbt.timelineInfo().selected) === '[1,2]');
  await page.keyboard.press('Control+z');
  await onPage('one undo moves both back, exactly', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(before));
  await page.keyboard.press('Escape');
  log('ok: copy / paste / delete / multi-select / undo on the timeline');

  // --- 8c'. a paste of several keyframes is one request and one undo step; a paste into the
  // selected tracks (or a limb from 'paste into') changes only that limb's joints ---
  const same = (a, b) => JSON.stringify(a) === JSON.stringify(b);
  const dt = before[2].time - before[1].time;
  const pasteAt = 1.5;
  check(!before.some((k) => Math.abs(k.time - pasteAt) < 0.05 || Math.abs(k.time - (pasteAt + dt)) < 0.05) && pasteAt <= before.at(-1).time,
    `no keyframe where the test pastes (${pasteAt} and ${(pasteAt + dt).toFixed(2)} s), within the motion`);
  mk = await markAt(before[1].time);
  await page.mouse.click(mk.x, mk.y);
  await page.keyboard.down('Shift');
  await page.mouse.click((await markAt(before[2].time)).x, mk.y);
  await page.keyboard.up('Shift');
  await onPage('marks 1 and 2 selected', () => JSON.stringify(window.tbt.timelineInfo().selected) === '[1,2]');
  await page.keyboard.press('Control+c');
  await clickTimeline(pasteAt);
  await onPage(`the playhead at ${pasteAt} s`, (t) => Math.abs(window.tbt.state().playhead - t) < 0.015, pasteAt);
  keyframeRequests.length = 0;
  await page.keyboard.press('Control+v');
  const multi = await onPage('Ctrl+V pastes both copied keyframes, their spacing kept', ([n, times]) => {
    const k = window.tbt.motion().keyframes;
    return k.length === n + 2 && times.every((t) => k.some((f) => Math.abs(f.time - t) < 1e-6)) ? k : false;
  }, [before.length, [pasteAt, Math.round((pasteAt + dt) * 100) / 100]]);
  check(keyframeRequests.length === 1 && keyframeRequests[0].path === '/api/keyframes/paste' && keyframeRequests[0].body.keyframes.length === 2,
    `the paste is one request (${keyframeRequests.map((r) => `${r.path} ×${r.body && r.body.keyframes ? r.body.keyframes.length : 1}`).join(', ')})`);
  const pasted = multi.filter((k) => !before.some((b) => b.time === k.time));
  check(same(pasted.map((k) => k.position), [before[1].position, before[2].position]), 'the pasted keyframes hold the copied postures');
  await onPage('the pasted keyframes selected', () => window.tbt.timelineInfo().selected.length === 2);
  await screenshot('multi_keyframe_paste');
  await page.keyboard.press('Control+z');
  await onPage('one Ctrl+Z takes the whole paste back', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(before));
  await page.keyboard.press('Control+y');
  await onPage('one Ctrl+Y puts it all back', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(multi));
  await page.keyboard.press('Control+z');
  await onPage('undone again', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(before));
  await page.keyboard.press('Shift+Control+z');
  await onPage('one Shift+Ctrl+Z redoes it all', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(multi));
  await page.keyboard.press('Control+z');
  await onPage('and one Ctrl+Z undoes it', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(before));
  log('ok: a paste of two keyframes is one request, one undo and one redo step');

  // Only the left arm: copy the keyframe with the arm raised, select the left arm's track, paste
  // onto the keyframe at 1.2 s (zero posture); then, from the 'paste into' menu, at the playhead
  // where no keyframe is (a partial keyframe of the left arm's joints is made).
  await page.keyboard.press('Escape');
  mk = await markAt(before[1].time);
  await page.mouse.click(mk.x, mk.y);
  await page.keyboard.press('Control+c');
  await page.click('[data-testid="track-name-left-arm"]');
  const armTracks = await onPage('the left arm track selected', () => {
    const i = window.tbt.timelineInfo();
    return JSON.stringify(i.tracks) === '["limb:left arm"]' ? i : false;
  });
  const armCols = armTracks.trackJoints.map((j) => names.indexOf(j));
  check(armTracks.trackJoints.includes(arm) && armCols.length === 3 && armCols.every((c) => c >= 0),
    `the left arm track's joints: ${armTracks.trackJoints.join(', ')}`);
  mk = await markAt(before[2].time);
  await page.mouse.click(mk.x, mk.y);
  await onPage('the keyframe at 1.2 s selected, the track still', () => JSON.stringify(window.tbt.timelineInfo().selected) === '[2]' &&
    window.tbt.timelineInfo().tracks.length === 1);
  keyframeRequests.length = 0;
  await page.keyboard.press('Shift+Control+V');
  const onto = await onPage('Shift+Ctrl+V pastes the left arm onto the selected keyframe', ([i, c, v]) => {
    const k = window.tbt.motion().keyframes;
    return Math.abs(k[i].position[c] - v) < 1e-12 ? k : false;
  }, [2, names.indexOf(arm), before[1].position[names.indexOf(arm)]]);
  check(onto.length === before.length && onto.every((k, i) => i === 2 || same(k, before[i])), 'no other keyframe changed');
  check(onto[2].position.every((v, c) => (armCols.includes(c) ? v === before[1].position[c] : v === before[2].position[c])) &&
    same(onto[2].mask, before[2].mask),
    "only the left arm's joints changed in it (the copied values), every other joint as it was");
  check(keyframeRequests.length === 1 && keyframeRequests[0].path === '/api/keyframes/paste' &&
    same(keyframeRequests[0].body.keyframes[0].mask, names.map((_, c) => armCols.includes(c))), 'one request, the left arm as its mask');
  await screenshot('partial_paste_onto_a_keyframe');
  await clickTimeline(pasteAt);   // the ground: the keyframe selection goes, the playhead there
  const there = await onPage(`the playhead at ${pasteAt} s, no keyframe selected`, (t) => (Math.abs(window.tbt.state().playhead - t) < 0.015 &&
    window.tbt.timelineInfo().selected.length === 0 ? window.tbt.state().posture : false), pasteAt);
  await page.selectOption('#kf-paste-into', 'limb:left arm');
  const partial = await onPage("'paste into' the left arm makes a partial keyframe at the playhead", ([n, t]) => {
    const k = window.tbt.motion().keyframes;
    const f = k.find((x) => Math.abs(x.time - t) < 1e-6);
    return k.length === n + 1 && f ? f : false;
  }, [before.length, pasteAt]);
  check(same(partial.mask, names.map((_, c) => armCols.includes(c))), `it sets the left arm's joints only (${partial.mask.filter(Boolean).length} of ${names.length})`);
  const held = await onPage('the editor holds the copied left arm at the playhead', ([c, v]) => {
    const p = window.tbt.state().posture;
    return Math.abs(p[c] - v) < 1e-9 ? p : false;
  }, [names.indexOf(arm), before[1].position[names.indexOf(arm)]]);
  check(names.every((_, c) => Math.abs(held[c] - (armCols.includes(c) ? before[1].position[c] : there[c])) < 1e-9),
    'the posture there: the copied left arm, every other joint as it was');
  check(await page.inputValue('#kf-paste-into') === '', "the menu back at 'paste into…'");
  await onPage('the message says it', () => /pasted the left arm into 1 keyframe .*1 new, partial.*one undo step/.test(document.querySelector('#message').textContent));
  await screenshot('partial_paste_at_the_playhead');
  await page.keyboard.press('Control+z');
  await onPage('one Ctrl+Z takes the partial keyframe back', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(onto));
  await page.keyboard.press('Control+z');
  await onPage('and one the paste onto the keyframe', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(before));
  await page.keyboard.press('Escape');
  await onPage('Esc clears the track selection too', () => window.tbt.timelineInfo().tracks.length === 0);
  log('ok: a paste into the selected track, and into a limb from the menu, changes only its joints');

  const duration = (await pageState()).duration;
  const playheadAt = (what, t) => onPage(what, (tt) => Math.abs(window.tbt.state().playhead - tt) < 0.006, t);
  await page.keyboard.press('Home');
  await playheadAt('Home: the playhead at 0', 0);
  await page.keyboard.press('End');
  await playheadAt(`End: the playhead at the end (${duration} s)`, duration);
  await page.keyboard.press('ArrowLeft');
  await playheadAt('←: one step (0.1 s) back', duration - 0.1);
  await page.keyboard.press('ArrowUp');
  await playheadAt(`↑: the previous keyframe (${before[2].time} s)`, before[2].time);
  check(JSON.stringify((await tl()).selected) === '[2]', '↑ selects that keyframe');
  await page.keyboard.press('ArrowDown');
  await playheadAt(`↓: the next keyframe (${before[3].time} s)`, before[3].time);
  await page.keyboard.press('ArrowUp');                 // keyframe 2 selected again
  await playheadAt('↑ again', before[2].time);
  await page.keyboard.press('Alt+ArrowRight');
  await onPage('Alt+→ moves the selected keyframe 0.1 s later', (t) =>
    window.tbt.motion().keyframes.some((k) => Math.abs(k.time - t) < 1e-6), Math.round((before[2].time + 0.1) * 100) / 100);
  await page.keyboard.press('Control+z');
  await onPage('undone', (want) => JSON.stringify(window.tbt.motion().keyframes) === want, JSON.stringify(before));
  await page.keyboard.press('Home');
  await playheadAt('Home again', 0);
  await page.check('#loop');
  await page.keyboard.press('Space');                  // a tap, not a hold: play
  await onPage('a tap on Space plays', () => ['play', 'soft_start'].includes(window.tbt.state().mode));
  await page.keyboard.press('Space');
  await onPage('a second tap pauses', () => window.tbt.state().mode === 'pause');
  await page.uncheck('#loop');
  check(pedalBodies.filter((b) => b.pressed).length === 1, 'tapping Space never pressed the pedal');
  await page.keyboard.press('Home');
  await playheadAt('Home', 0);
  await settled();

  // --- 8d. the sliders: a typed value past a limit is clamped and said; Shift drags finely ---
  const nb = `[data-testid="value-${neck}"]`;
  await page.fill(nb, '80');
  await page.press(nb, 'Enter');
  const note = await onPage('the clamp said under the slider', (j) => {
    const n = document.querySelector(`[data-testid="note-${j}"]`);
    return !n.hidden && n.textContent ? n.textContent : false;
  }, neck);
  const upperDeg = neckInfo.upper * 180 / Math.PI;
  check(note.includes('80° is past its limit') && note.includes(`set to ${upperDeg.toFixed(1)}°`), `typing 80 into neck pitch: "${note}"`);
  check(Number(await page.inputValue(nb)) === Number(upperDeg.toFixed(1)), `the box shows the value set (${await page.inputValue(nb)})`);
  await onPage('the editor holds neck pitch at its limit', ([j, u]) => {
    const s = window.tbt.state(), m = window.tbt.motion();
    return Math.abs(s.posture[m.joints.indexOf(j)] - u) < 1e-6;
  }, [neck, neckInfo.upper]);
  await screenshot('slider_clamped');
  const yaw = 'm00.neckY';
  const yawBox = `[data-testid="value-${yaw}"]`;
  const sb = await boxOf(`[data-testid="slider-${yaw}"]`);
  const yawRange = await page.evaluate((j) => { const r = document.querySelector(`[data-testid="slider-${j}"]`); return [Number(r.min), Number(r.max)]; }, yaw);
  const thumbX = async () => sb.x + 8 + (Number(await page.inputValue(yawBox)) - yawRange[0]) / (yawRange[1] - yawRange[0]) * (sb.w - 16);
  const sy = sb.y + sb.h / 2;
  const v0 = Number(await page.inputValue(yawBox));
  let x = await thumbX();
  await page.mouse.move(x, sy);
  await page.mouse.down();
  await page.mouse.move(x + 40, sy, { steps: 5 });
  await page.mouse.up();
  const v1 = Number(await page.inputValue(yawBox));
  x = await thumbX();
  await page.keyboard.down('Shift');
  await page.mouse.move(x, sy);
  await page.mouse.down();
  await page.mouse.move(x + 40, sy, { steps: 5 });
  await page.mouse.up();
  await page.keyboard.up('Shift');
  const v2 = Number(await page.inputValue(yawBox));
  const coarse = v1 - v0, fine = v2 - v1;
  check(coarse > 15 && fine > 0 && Math.abs(fine - coarse / 10) < coarse / 20,
    `40 px of drag move neck yaw ${coarse.toFixed(1)}°, with Shift ${fine.toFixed(1)}° (a tenth)`);
  await onPage('the editor has the finely dragged value', ([j, v]) => {
    const s = window.tbt.state(), m = window.tbt.motion();
    return Math.abs(s.posture[m.joints.indexOf(j)] * 180 / Math.PI - v) < 0.06;
  }, [yaw, v2]);

  // --- 8e. a new motion with one keyframe is extended by clicking past its end ---
  await api('PUT', '/api/motion', { format: 'tbt-motion', version: 1, name: 'one_key', joints: names, keyframes: [{ time: 0, position: zero }] });
  await onPage('the one-keyframe motion shown (duration 0)', () => {
    const s = window.tbt.state(), m = window.tbt.motion();
    return s.motion === 'one_key' && s.duration === 0 && m && m.keyframes.length === 1;
  });
  await clickTimeline(1.5);
  await onPage('a click past the end marks where a keyframe would go', () =>
    window.tbt.timelineInfo().insertAt === 1.5 && document.querySelector('#kf-add').textContent.includes('1.50 s') &&
    document.querySelector('[data-testid="timeline-add-here"]'));
  check((await pageState()).playhead === 0, 'the seek itself stays within the motion (0 s), the page shows the insertion point');
  await screenshot('insertion_point_past_the_end');
  await page.click('#kf-add');
  await onPage('+ keyframe adds one at 1.5 s: the motion lasts 1.5 s, the playhead there', () => {
    const s = window.tbt.state();
    return s.keyframes === 2 && s.duration === 1.5 && Math.abs(s.playhead - 1.5) < 1e-6;
  });
  const dx = await page.evaluate(() => window.tbt.timelineX(2.0));
  const tb = await boxOf('#timeline');
  await page.mouse.dblclick(dx, tb.y + tb.h - 14);
  await onPage('a double-click past the end adds a keyframe there at once', () =>
    JSON.stringify(window.tbt.motion().keyframes.map((k) => k.time)) === '[0,1.5,2]');
  await screenshot('extended_past_the_end');
  // From the keyboard: at the end, → moves the insertion point on (the playhead stays at the
  // end); back inside the motion the arrows seek again.
  await page.evaluate(() => document.activeElement && document.activeElement.blur());
  await page.keyboard.press('End');
  await onPage('End: the playhead at the end (2 s)', () => Math.abs(window.tbt.state().playhead - 2) < 1e-6);
  await page.keyboard.press('Shift+ArrowRight');
  await onPage('Shift+→ at the end: the insertion point 1 s past it', () =>
    window.tbt.timelineInfo().insertAt === 3 && document.querySelector('#kf-add').textContent.includes('3.00 s'));
  await page.keyboard.press('ArrowLeft');
  await onPage('← moves the insertion point back 0.1 s', () => window.tbt.timelineInfo().insertAt === 2.9);
  check(Math.abs((await pageState()).playhead - 2) < 1e-6, 'the playhead stayed at the end');
  await page.keyboard.press('Shift+ArrowLeft');
  await onPage('Shift+← back inside the motion: no insertion point, the playhead at 1.9 s', () =>
    window.tbt.timelineInfo().insertAt === null && Math.abs(window.tbt.state().playhead - 1.9) < 1e-6);

  // --- 8f. the message log keeps the history ---
  await page.keyboard.press('Escape');
  await page.keyboard.press('Delete');                // nothing selected: said, and logged
  await onPage('the refusal in the log', () => window.tbt.log().some((e) => e.error && /select a keyframe to delete/.test(e.text)));
  const entries = await page.evaluate(() => window.tbt.log());
  check(entries.some((e) => /^saved .*web_test/.test(e.text)) && entries.some((e) => e.error && /past its limit/.test(e.text)),
    `the log keeps every message, the first step's too (${entries.length}: ${entries.slice(0, 3).map((e) => e.text).join(' | ')} …)`);
  check(await page.locator('#log .log-row').count() === entries.length, 'each is listed in the Messages panel');
  check(/errors\)/.test(await page.locator('#log-count').textContent()), `the panel counts them: ${await page.locator('#log-count').textContent()}`);
  await screenshot('message_log');

  // --- 8b. the robot is drawn where the editor's base pose puts it; Stand up resets it ---
  const drawnBase = await onPage('the root posed from the base pose of the joints event', () => {
    const i = window.tbt.sceneInfo();
    return i.basePose ? i : false;
  });
  check(drawnBase.root.tiltDeg < 5 && drawnBase.root.position[2] > 0.1,
    `standing, the root is drawn upright (${drawnBase.root.tiltDeg.toFixed(1)}°, z ${drawnBase.root.position[2].toFixed(3)} m)`);
  const standResponse = page.waitForResponse((r) => new URL(r.url()).pathname === '/api/stand_up');
  await page.click('#stand-up');
  const stood = await standResponse;
  check(stood.status() === 200, `Stand up sends POST /api/stand_up (${stood.status()})`);
  await onPage('the message that the robot is stood up', () => /standing the robot up/.test(document.querySelector('#message').textContent));
  await settled();
  const afterStand = await onPage('the root drawn upright after the reset', () => {
    const i = window.tbt.sceneInfo();
    return i.basePose && i.root.tiltDeg < 5 ? i : false;
  });
  check(Math.abs(afterStand.root.position[2] - drawnBase.root.position[2]) < 0.03,
    `after Stand up the root is at its standing height again (z ${afterStand.root.position[2].toFixed(3)} m)`);
  await screenshot('stood_up');

  // --- 8g. a push throws the robot over: the page says FALLING from the estimate, then balanced
  // lying once it rests ---
  const still = await onPage('the robot standing still, the estimate balanced', () => {
    const i = window.tbt.cogInfo();
    return i.shown === 'balanced' && Math.hypot(...i.last.velocity) < 0.02 && i.tilt !== null && i.tilt < 5 ? i : false;
  }, null, 15);
  // The fall is over within a second, sooner than a screenshot comes back on a loaded machine:
  // the page's frames are recorded as the browser composites them (CDP screencast, each stamped),
  // and the first one drawn while the page said FALLING is kept.
  const cdp = await context.newCDPSession(page);
  const frames = [];
  cdp.on('Page.screencastFrame', (f) => {
    frames.push({ data: f.data, t: f.metadata.timestamp * 1000 });
    cdp.send('Page.screencastFrameAck', { sessionId: f.sessionId }).catch(() => {});
  });
  await cdp.send('Page.startScreencast', { format: 'png' });
  const upBack = robot.sensors.find((x) => x.name === 's43.upBack').id;
  const pushed = Date.now();
  await api('POST', '/api/touch', { sensor: upBack, force: 15, duration: 0.4 });   // the simulator's finger
  const fall = await onPage('the page to say FALLING (the estimate)', () => {
    const i = window.tbt.cogInfo();
    return i.shown === 'falling' && i.readout.state === 'falling' ? i : false;
  }, null, 10);
  const fallEnd = await onPage('the fall flag to go once the estimate stops saying so', (t) => {
    const i = window.tbt.cogInfo();
    return i.fallEndedAt > t ? i.fallEndedAt : false;
  }, fall.fallShownAt, 15);
  await until('the frames drawn until then', () => frames.some((f) => f.t > fallEnd), 10, 50).catch((e) => log(e.message));
  await cdp.send('Page.stopScreencast');
  await cdp.detach();
  const during = frames.filter((f) => f.t > fall.fallShownAt + 30 && f.t < fallEnd - 30).sort((a, b) => a.t - b.t);
  ++shot;
  const fallFile = path.join(opt.out, `${String(shot).padStart(2, '0')}_cog_falling_${SIZES[0][0]}x${SIZES[0][1]}.png`);
  if (during.length) fs.writeFileSync(fallFile, Buffer.from(during[0].data, 'base64'));
  else await page.screenshot({ path: fallFile });
  log(`the page said FALLING ${((fall.fallShownAt - pushed) / 1000).toFixed(2)} s after the touch was sent, for ` +
    `${((fallEnd - fall.fallShownAt) / 1000).toFixed(2)} s; ${during.length} of ${frames.length} frames recorded drawn then; ` +
    (during.length ? `screenshot ${fallFile}: the frame at +${((during[0].t - fall.fallShownAt) / 1000).toFixed(2)} s`
      : `none: screenshot ${fallFile} after it`));
  check(fall.readout.text === 'FALLING' && fall.drawn.visible && fall.drawn.color === '#d0191f',
    `the page flags the fall: "${fall.readout.text}" (${fall.readout.numbers}), the drawing red`);
  check(fall.fallTilt !== null && fall.fallTilt < 45,
    `said while the drawn trunk was tilted ${fall.fallTilt.toFixed(1)}° (before the simulator's 45° "fallen": from the estimate, not the tilt)`);
  const lying = await onPage('the robot at rest after the fall: balanced, lying', () => {
    const i = window.tbt.cogInfo();
    return i.shown === 'balanced' && i.tilt > 60 && Math.hypot(...i.last.velocity) < 0.02 ? i : false;
  }, null, 15);
  check(lying.seen.falling > still.seen.falling && lying.readout.text === 'balanced, lying' && lying.last.support_margin > 0,
    `at rest: "${lying.readout.text}" (${lying.readout.numbers}); ${lying.seen.falling - still.seen.falling} events said falling`);
  check(lying.drawn.misfit < 0.02, `lying, the estimate's support is still under the drawn body (centroids ${(lying.drawn.misfit * 1000).toFixed(1)} mm apart)`);
  await screenshot('cog_lying');

  // --- 9. a lost interpreter shows the banner ---
  interpreter.expectedExit = true;
  interpreter.kill('SIGKILL');
  await onPage('the banner naming the lost interpreter', () => {
    const b = document.querySelector('#banner');
    return !b.hidden && b.dataset.lost.split(',').includes('interpreter');
  }, null, 15);
  // ... and its CoG estimate is gone: nothing drawn, the readout says so.
  const gone = await onPage('the CoG estimate gone with the interpreter', () => {
    const i = window.tbt.cogInfo();
    return i.shown === null && i.readout.state === 'none' && !(i.drawn && i.drawn.visible) ? i : false;
  }, null, 10);
  check(/^no estimate/.test(gone.readout.text), `the readout: "${gone.readout.text}" (${gone.readout.numbers})`);
  check((await api('GET', '/api/state')).cog === null, 'GET /api/state: cog null once no estimate came for a second');
  await screenshot('interpreter_lost');

  // --- 9a. the panel says what each example is to an answer and what the push prior guessed
  // (the panel's own code, fed an interpretation as the event stream carries it; no interpreter
  // sends one now) ---
  const roles = await page.evaluate(async ([sensor, name, motors]) => {
    const { showInterpretation } = await import('/panels.js');
    const change = motors.map((m, k) => (k === 0 ? 0.1 : 0));
    showInterpretation({
      episode: 99, final: true, touch: [{ sensor, name, intensity: 0.4 }], change,
      example_ids: [3, 8, 11], weights: [1, 0.5, 0.25], example_roles: ['taught', 'part', 'split'],
      guessed: [{ sensor, name }],
    }, motors, (id) => ({ touch: [id === 3 ? { sensor, name } : { sensor: sensor + 1, name: 'elsewhere' }] }));
    return {
      rows: [...document.querySelectorAll('#interp-examples .example')].map((r) => [r.dataset.role, r.textContent]),
      guessed: document.querySelector('#interp-examples .guessed')?.textContent || '',
      touch: document.querySelector('#interp-touch').textContent,
    };
  }, [head, headName, names]);
  check(roles.rows.length === 3 && roles.rows[0][0] === 'taught' && !/\(/.test(roles.rows[0][1]) &&
    / \(part of it\)$/.test(roles.rows[1][1]) && / \(split from it\)$/.test(roles.rows[2][1]),
    `each example row says its role: ${JSON.stringify(roles.rows)}`);
  check(roles.guessed.includes(`guessed, nothing taught: ${headName}`), `the push prior's guess is named: ${roles.guessed}`);
  check(roles.touch.startsWith(`touch read: ${headName}`) && !roles.touch.includes('read as'),
    `a part's or a split guess's other patches are not read as a borrowed patch: ${roles.touch}`);
  check(pageErrors.length === 0, `no uncaught errors in the page (${pageErrors.join('; ')})`);
}

let failed = null;
const deadline = setTimeout(() => {
  failed = failed || new Error(`the test ran past its own deadline of ${DEADLINE_S} s`);
  finish();
}, DEADLINE_S * 1000);

let finishing = false;
async function finish() {
  if (finishing) return;
  finishing = true;
  clearTimeout(deadline);
  if (failed && page) { try { await screenshot('failure'); } catch { /* the browser may be gone */ } }
  try { if (context) await context.close(); } catch { /* already closed */ }
  await stopAll();
  fs.rmSync(tmp, { recursive: true, force: true });
  const secs = ((Date.now() - started) / 1000).toFixed(1);
  if (failed) {
    console.error(`FAILED after ${secs} s: ${failed.message}\n(logs and screenshots in ${opt.out})`);
    process.exit(1);
  }
  console.log(`PASSED in ${secs} s (screenshots in ${opt.out})`);
  process.exit(0);
}
for (const sig of ['SIGINT', 'SIGTERM']) {
  process.on(sig, () => { failed = new Error(`stopped by ${sig}`); finish(); });
}
run().catch((e) => { failed = e; }).finally(finish);
