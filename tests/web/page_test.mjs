// The editor's page in a real browser: Debian's chromium, driven headless by playwright-core,
// against tbt-editor served on loopback with tbt-sim (real time) and tbt-interpreter running —
// all three started here. Walks the teaching loop through the page only (except creating the
// first motion over the API): the robot is drawn, play moves it, pause stops it, a click on the
// head lights its sensor, pedal (space) + slider + release teaches the shown touch, the same
// click later moves the neck as taught, undo restores it, the taught example is listed and
// disabled with a click, the robot is drawn at the editor's base pose and Stand up resets it, and
// a lost interpreter shows the banner. A screenshot of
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
const DEADLINE_S = 200;   // below the ctest TIMEOUT, so the processes are always stopped here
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

async function screenshot(name) {
  const file = path.join(opt.out, `${String(++shot).padStart(2, '0')}_${name}.png`);
  await page.screenshot({ path: file });
  log('screenshot', file);
}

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
async function pressSensor(sensor, holdMs) {
  const pos = await page.evaluate((id) => window.tbt.sensorScreenPos(id), sensor);
  const picked = await page.evaluate(([x, y]) => window.tbt.pickAt(x, y), [pos.x, pos.y]);
  check(picked && picked.sensor === sensor, `the press at (${pos.x.toFixed(0)}, ${pos.y.toFixed(0)}) picks sensor ${sensor} (got ${JSON.stringify(picked)})`);
  await page.mouse.move(pos.x, pos.y);
  await page.mouse.down();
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
    viewport: { width: 1400, height: 900 },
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
  });
  await page.goto(base + '/');
  await onPage('the page to start (window.tbt.ready)', () => window.tbt && window.tbt.ready, null, 20);
  const scene = await onPage('the robot drawn and posed from the joints event', () => {
    const i = window.tbt.sceneInfo();
    return i.webgl && Object.keys(i.angles).length && window.tbt.stateCount > 0 ? i : false;
  });
  log('timing', JSON.stringify(await page.evaluate(() => window.tbt.timing)));
  check(scene.webgl, 'WebGL works in headless chromium');
  check(linksWithBoxes.every((l) => scene.links.includes(l)),
    `every URDF link with geometry is drawn (${linksWithBoxes.length}: ${scene.links.length} drawn)`);
  check(scene.sensorMeshes === robot.sensors.length, `every sensor has a patch (${scene.sensorMeshes} of ${robot.sensors.length})`);
  check(names.every((n) => n in scene.angles), 'every motor joint is posed');
  const [cx, cy, cz] = scene.com;
  check(Math.abs(cx) < 0.06 && Math.abs(cy) < 0.06 && cz > 0.1 && cz < 0.4,
    `the centre of mass is drawn over the feet (${scene.com.map((v) => v.toFixed(3)).join(', ')})`);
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
  await api('PUT', '/api/motion', { format: 'tbt-motion', version: 1, name: 'blank', joints: names, keyframes: [] });
  await onPage('the blank motion shown', () => document.querySelectorAll('[data-testid^="keyframe-"]').length === 0);
  await page.selectOption('#motion-list', 'web_test');
  await page.click('#load');
  await onPage('the loaded motion on the timeline (4 keyframe marks)', () =>
    window.tbt.state().motion === 'web_test' && document.querySelectorAll('[data-testid^="keyframe-"]').length === 4);
  log('ok: Load brought the saved motion back (4 keyframes on the timeline)');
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
  const touchesBefore = (await pageState()).touches;
  const released = await pressSensor(head, 1000);
  const lit = await onPage(`the head-top patch (sensor ${head}) drawn red`, ([id, t]) => {
    const i = window.tbt.sceneInfo();
    return i.lastRed[id] > t && i.red.includes(id) ? i : false;
  }, [head, released], 15);  // a bound for a loaded machine (software WebGL), like the others
  await screenshot('touch_head_red');
  const c = lit.colors[head];
  check(c[0] > 0.8 && c[1] < 0.35 && c[2] < 0.35, `the pressed patch is red (rgb ${c.map((x) => x.toFixed(2)).join(' ')})`);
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
  await onPage('taught + 1 after the release', () => window.tbt.state().taught === 1 && window.tbt.state().mode === 'pause', null, 15);
  await onPage('the counters panel shows the taught instruction', () =>
    document.querySelector('#taught').textContent === '1' && document.querySelector('[data-testid="plot-taught"]'), null, 5);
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

  // --- 9. a lost interpreter shows the banner ---
  interpreter.expectedExit = true;
  interpreter.kill('SIGKILL');
  await onPage('the banner naming the lost interpreter', () => {
    const b = document.querySelector('#banner');
    return !b.hidden && b.dataset.lost.split(',').includes('interpreter');
  }, null, 15);
  await screenshot('interpreter_lost');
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
