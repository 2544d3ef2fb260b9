// The editor's page: wires the robot view, timeline, sliders, pedal and panels to the editor's
// control API and event stream. The editor owns every piece of state; the page shows what the
// events say and sends requests, so two pages (or a script) on the same editor stay consistent.
import * as api from './api.js';
import { parseUrdf, parseSkin, limbs } from './urdf.js';
import { RobotView } from './robot_view.js';
import { Timeline } from './timeline.js';
import { Sliders } from './sliders.js';
import { showInterpretation, showExamples, plotCounters, HealthBanner } from './panels.js';

const $ = (id) => document.getElementById(id);
const TOUCH_FORCE = 0.5;            // fraction of the sensor's full scale a click presses with
const TOUCH_MIN = 0.2, TOUCH_MAX = 2.0;   // press time -> touch duration, s

let info = null;        // GET /api/robot
let robot = null;       // the parsed URDF
let view = null;        // RobotView (null without WebGL)
let timeline, sliders, banner;
let state = null;
let motion = null;
let motionRevision = -1;
let measured = {};      // joint name -> measured rad
let pedalHeld = false;
let pedalRefused = '';   // why the editor refused the pedal just pressed ('' when it did not)
let shownEpisode = null; // the episode the interpretation panel shows: { episode, final }
let lastError = '';
let messageTimer = null;
const shown = { loop: null, speed: null };   // the editor's loop and speed last shown

function message(text, error = false) {
  const m = $('message');
  m.textContent = text;
  m.className = error ? 'error' : '';
  clearTimeout(messageTimer);
  messageTimer = setTimeout(() => { m.textContent = ''; }, 8000);
}

// A request whose failure is shown (the editor's 4xx reason), not thrown.
async function act(path, body) {
  try {
    return await api.post(path, body);
  } catch (e) {
    message(e.reason || e.message, true);
    return null;
  }
}

let motionRequests = 0;
async function refreshMotion() {
  const mine = ++motionRequests;
  let m;
  try { m = await api.get('/api/motion'); } catch (e) { return message(e.message, true); }
  if (mine !== motionRequests) return;      // a later request is on its way: it wins
  motion = m;
  sliders.setJoints(motion.joints);
  timeline.update({ times: motion.keyframes.map((k) => k.time) });
  if (state) sliders.update(state.posture, measured, editable());
}

// The user's taught examples: loaded once, then kept by the `example` events (one per example
// published, the latest state of an id holds); drawn at most once per frame.
const examples = new Map();
let examplesDrawn = false;
function drawExamples() {
  if (examplesDrawn) return;
  examplesDrawn = true;
  requestAnimationFrame(() => {
    examplesDrawn = false;
    const user = state && state.user;
    const list = [...examples.values()]
      .filter((e) => e.state !== 'deleted' && (!user || e.user === user))
      .sort((a, b) => (b.time - a.time) || (b.id - a.id));
    showExamples($('examples'), $('examples-count'), list, editExample);
  });
}
function onExample(e) {
  examples.set(e.id, e);
  drawExamples();
}
async function refreshExamples() {
  try {
    const r = await api.get('/api/examples');
    for (const e of r.examples) examples.set(e.id, e);
    drawExamples();
  } catch (e) { message(e.message, true); }
}
async function editExample(id, action, button) {
  if (action === 'delete' && !window.confirm(`Delete example #${id} for good?`)) return;
  button.disabled = true;
  const r = await act(`/api/examples/${id}/${action}`);
  button.disabled = false;
  if (r) { onExample(r); message(`example #${id} ${action === 'delete' ? 'deleted' : action + 'd'}`); }
}

async function refreshCounters() {
  try { plotCounters($('counters-plot'), await api.get('/api/counters')); } catch { /* shown by the banner */ }
}

async function refreshMotions(select) {
  try {
    const r = await api.get('/api/motions');
    const list = $('motion-list');
    list.replaceChildren(...r.motions.map((n) => new Option(n, n, false, n === select)));
    list.title = r.directory;
  } catch (e) { message(e.message, true); }
}

const editable = () => state && (state.mode === 'pause' || state.mode === 'teach');

function onState(s) {
  state = s;
  $('motion-name').textContent = s.motion;
  $('motion-saved').textContent = s.saved ? '' : '(unsaved)';
  $('user').textContent = s.user || '(interpreter default)';
  $('mode').textContent = s.mode;
  document.body.dataset.mode = s.mode;
  const teaching = s.mode === 'teach';
  $('teaching').hidden = !teaching && !pedalHeld;
  $('teaching').textContent = teaching ? 'TEACHING — show the posture, release the pedal to teach'
    : 'pedal held, not teaching: ' + (pedalRefused || s.last_error || 'waiting for the editor');
  $('teaching').className = teaching ? 'on' : 'off';
  // Which touch the pedal teaches (the editor says; the page asked for the one it shows).
  $('teach-touch').hidden = !teaching;
  $('teach-touch').textContent = teaching ? teachTouchText(s.teach_episode) : '';
  $('pedal').classList.toggle('held', pedalHeld || teaching);
  $('playhead').textContent = s.playhead.toFixed(2);
  $('duration').textContent = s.duration.toFixed(2);
  $('undo').disabled = !s.can_undo || s.mode !== 'pause';
  $('redo').disabled = !s.can_redo || s.mode !== 'pause';
  $('play').disabled = s.keyframes === 0 || s.mode === 'teach';
  $('stand-up').disabled = s.mode === 'teach';
  $('stand-up').classList.toggle('urgent', Boolean(s.health && s.health.fallen));
  // Loop and speed follow the editor when it changes them, and keep the user's choice otherwise
  // (the API takes them with play only).
  if (s.loop !== shown.loop) { $('loop').checked = s.loop; shown.loop = s.loop; }
  if (s.speed !== shown.speed && document.activeElement !== $('speed')) { $('speed').value = s.speed; shown.speed = s.speed; }
  $('interpolation').value = s.interpolation;
  timeline.update({ duration: s.duration, playhead: s.playhead });
  if (s.revision !== motionRevision) { motionRevision = s.revision; refreshMotion(); }
  sliders.update(s.posture, measured, editable());
  banner.setHealth(s.health);
  if (s.last_error && s.last_error !== lastError) message(s.last_error, true);
  lastError = s.last_error;
}

// "Teaching touch #13: s05.forehead 0.42, …" from the state's teach_episode.
function teachTouchText(t) {
  if (!t) return 'Teaching: no touch';
  const read = (t.touch || []).slice(0, 4).map((x) => `${x.name} ${x.intensity.toFixed(2)}`);
  const more = t.touch && t.touch.length > 4 ? ', …' : '';
  return `Teaching touch #${t.episode}: ${read.length ? read.join(', ') + more : '(nothing read)'}`;
}

function onInterpretation(i) {
  shownEpisode = { episode: i.episode, final: i.final };
  showInterpretation(i, info.motors.map((m) => m.name));
}

function onJoints(j) {
  info.motors.forEach((m, k) => { measured[m.name] = j.position[k]; });
  if (view) view.setJoints(j.position, j.base);
}

// ---- touching the robot on the screen ------------------------------------------------------

function setupTouch() {
  const el = $('view');
  let press = null;
  // Capture phase: decide before the orbit controls whether this press is a touch or a turn.
  el.addEventListener('pointerdown', (e) => {
    if (!view || e.button !== 0) return;
    const hit = view.pick(e.clientX, e.clientY);
    if (!hit) return;                          // the background: turn the view
    view.controls.enabled = false;
    if (hit.sensor === null) {
      $('touch-info').textContent = `${hit.link}: no skin here`;
      press = { sensor: null };
      return;
    }
    press = { sensor: hit.sensor, start: performance.now() };
    view.highlight(hit.sensor);
    const s = info.sensors[hit.sensor];
    $('touch-info').textContent = `pressing ${s.name} (${s.link})…`;
  }, { capture: true });
  const release = async () => {
    if (!press) return;
    const p = press;
    press = null;
    view.controls.enabled = true;
    if (p.sensor === null) return;
    const held = (performance.now() - p.start) / 1000;
    const duration = Math.min(TOUCH_MAX, Math.max(TOUCH_MIN, held));
    const s = info.sensors[p.sensor];
    const force = TOUCH_FORCE * s.full_scale;
    const r = await act('/api/touch', { sensor: p.sensor, force, duration });
    $('touch-info').textContent = r ? `touched ${s.name} (${s.link}): ${force.toFixed(1)} N for ${duration.toFixed(2)} s`
      : `touch of ${s.name} refused`;
    $('touch-info').dataset.sensor = p.sensor;
    setTimeout(() => view.highlight(null), duration * 1000);
  };
  window.addEventListener('pointerup', release, { capture: true });
  window.addEventListener('pointercancel', release, { capture: true });
}

// ---- the pedal: space key or the on-screen button, press-and-hold --------------------------

async function setPedal(pressed) {
  if (pressed === pedalHeld) return;
  pedalHeld = pressed;
  pedalRefused = '';
  $('pedal').classList.toggle('held', pressed);
  if (state) onState(state);
  // Pressed: teach the episode the panel shows, not whatever touch the editor saw last; the
  // editor refuses (409, with the reason) when that is not the one it would teach.
  const body = pressed && shownEpisode ? { pressed, episode: shownEpisode.episode } : { pressed };
  try {
    await api.post('/api/pedal', body);
  } catch (e) {
    if (pressed && pedalHeld) pedalRefused = e.reason || e.message;
    message(e.reason || e.message, true);
    if (state) onState(state);
  }
}

const typing = (e) => e.target instanceof HTMLElement &&
  (e.target.tagName === 'TEXTAREA' || (e.target.tagName === 'INPUT' && ['text', 'search', ''].includes(e.target.type)));

function setupKeys() {
  window.addEventListener('keydown', (e) => {
    if (typing(e)) return;
    if (e.code === 'Space') {
      e.preventDefault();                      // no button "click", no page scroll
      if (document.activeElement instanceof HTMLButtonElement) document.activeElement.blur();
      if (!e.repeat) setPedal(true);
    } else if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === 'z') {
      e.preventDefault();
      act(e.shiftKey ? '/api/redo' : '/api/undo');
    } else if ((e.ctrlKey || e.metaKey) && e.key.toLowerCase() === 'y') {
      e.preventDefault();
      act('/api/redo');
    }
  });
  window.addEventListener('keyup', (e) => {
    if (e.code === 'Space' && !typing(e)) { e.preventDefault(); setPedal(false); }
  });
  // A pedal held when the page loses focus would never see its release.
  window.addEventListener('blur', () => setPedal(false));
  const b = $('pedal');
  b.addEventListener('pointerdown', (e) => { b.setPointerCapture(e.pointerId); setPedal(true); });
  b.addEventListener('pointerup', () => setPedal(false));
  b.addEventListener('pointercancel', () => setPedal(false));
  b.addEventListener('keydown', (e) => { if (e.code === 'Enter') e.preventDefault(); });
}

// ---- controls ---------------------------------------------------------------------------------

function setupControls() {
  const playBody = () => ({ loop: $('loop').checked, speed: Math.min(10, Math.max(0.1, Number($('speed').value) || 1)) });
  $('play').onclick = () => act('/api/play', playBody());
  $('pause').onclick = () => act('/api/pause');
  // Loop and speed travel with play (the API has no other way): re-sent while playing.
  $('loop').onchange = () => { if (state && state.mode === 'play') act('/api/play', playBody()); };
  $('speed').onchange = () => { if (state && state.mode === 'play') act('/api/play', playBody()); };
  $('undo').onclick = () => act('/api/undo');
  $('stand-up').onclick = async () => {
    if (await act('/api/stand_up')) message('standing the robot up: reset upright, then to the posture at the playhead');
  };
  $('redo').onclick = () => act('/api/redo');
  $('kf-add').onclick = async () => {
    const r = await act('/api/keyframes');
    if (r) timeline.select(r.index);
  };
  $('kf-delete').onclick = async () => {
    if (timeline.selected !== null && await act('/api/keyframes/delete', { index: timeline.selected })) timeline.select(null);
  };
  $('kf-mirror').onclick = () => { if (timeline.selected !== null) act('/api/keyframes/mirror', { index: timeline.selected }); };
  $('interpolation').onchange = () => act('/api/interpolation', { interpolation: $('interpolation').value });
  $('save').onclick = async () => {
    const name = $('save-name').value.trim() || (state && state.motion) || 'untitled';
    const r = await act('/api/save', { name });
    if (r) { message(`saved ${r.path}`); refreshMotions(name); }
  };
  $('export').onclick = async () => {
    const name = $('save-name').value.trim() || (state && state.motion) || 'untitled';
    const r = await act('/api/export', { name, rate: 50 });
    if (r) message(`exported ${r.path}`);
  };
  const load = async () => {
    const name = $('motion-list').value;
    if (!name) return message('choose a motion to load', true);
    if (await act('/api/load', { name })) { message(`loaded ${name}`); $('save-name').value = name; refreshMotion(); }
  };
  $('load').onclick = load;
  $('motion-list').ondblclick = load;
  $('refresh-list').onclick = () => refreshMotions();
  $('save-name').addEventListener('keydown', (e) => { if (e.key === 'Enter') $('save').click(); });
}

// Seeks while scrubbing: one request in flight, then the latest position.
function seeker() {
  let busy = false, next = null;
  const go = async (t) => {
    if (busy) { next = t; return; }
    busy = true;
    await act('/api/seek', { time: t });
    busy = false;
    if (next !== null) { const n = next; next = null; go(n); }
  };
  return go;
}

// ---- start ------------------------------------------------------------------------------------

async function main() {
  banner = new HealthBanner($('banner'), $('health'));
  info = await api.get('/api/robot');
  const [urdf, skin] = await Promise.all([api.getText(info.urdf || '/api/robot/urdf'),
    api.getText(info.skin || '/api/robot/skin')]);
  robot = parseUrdf(urdf);
  const sensors = parseSkin(skin);
  try {
    view = new RobotView($('view'), robot, sensors);
  } catch (e) {
    $('view').textContent = `The 3D view needs WebGL: ${e.message}`;
  }
  timeline = new Timeline($('timeline'), {
    onSeek: seeker(),
    onMove: async (index, time) => {
      const r = await act('/api/keyframes/move', { index, time });
      if (r) timeline.select(r.index);
    },
    onSelect: (i) => {
      $('kf-delete').disabled = i === null;
      $('kf-mirror').disabled = i === null;
    },
  });
  timeline.select(null);
  sliders = new Sliders($('sliders'), {
    groups: limbs(robot), motors: info.motors,
    onSet: (body) => act('/api/joints', body),
  });
  setupTouch();
  setupKeys();
  setupControls();
  onState(await api.get('/api/state'));
  await refreshMotion();
  refreshCounters();
  refreshMotions();
  refreshExamples();
  api.subscribe({
    state: (s) => { window.tbt.stateCount += 1; onState(s); },
    joints: onJoints,
    tactile: (t) => view && view.setPressure(t.pressure),
    interpretation: onInterpretation,
    motion: () => refreshMotion(),
    counters: () => refreshCounters(),
    example: onExample,
    taught: (t) => message(`taught: example #${t.example} (episode ${t.episode})`),
    teach_failed: (t) => message(`not taught (episode ${t.episode}): ${t.reason}`, true),
    health: (h) => banner.setHealth(h),
  }, (ok) => banner.setConnected(ok));
  window.tbt.ready = true;
}

// Hooks for the browser test (tests/web) and for poking at the page from the console.
window.tbt = {
  ready: false,
  sceneInfo: () => (view ? view.info() : { webgl: false }),
  sensorScreenPos: (id) => view.sensorScreenPos(id),
  pickAt: (x, y) => view.pick(x, y),
  timelineX: (t) => timeline.clientX(t),
  timelineMarkY: () => timeline.markY(),
  stateCount: 0,
  state: () => state,
  shownEpisode: () => shownEpisode,
  motion: () => motion,
  robot: () => info,
  examples: () => [...examples.values()],
};

main().catch((e) => {
  console.error(e);
  $('banner').hidden = false;
  $('banner').textContent = `The page could not start: ${e.message}`;
});
