// The editor's page: wires the robot view, timeline, sliders, skin map, pedal and panels to the
// editor's control API and event stream. The editor owns every piece of state; the page shows what
// the events say and sends requests, so two pages (or a script) on the same editor stay consistent.
// The 3D view (three.js, the largest part to load) is imported after the first state is shown:
// the timeline, the sliders and the skin map work before it is there.
import * as api from './api.js';
import { parseUrdf, parseSkin, limbs, readableName } from './urdf.js';
import { Timeline, jointKeys, valueAt } from './timeline.js';
import { Sliders } from './sliders.js';
import { SkinMap, sensorText } from './skin_map.js';
import { showInterpretation, showExamples, plotCounters, HealthBanner, MessageLog } from './panels.js';

const $ = (id) => document.getElementById(id);
// How hard a click presses, as a fraction of the sensor's full scale: the page's "press" slider,
// 0.15 unless the user chose otherwise (kept in localStorage). Why not harder by default: 2 N held
// on the front of an upper arm topples the simulated 2.8 kg robot, which no hand holds (1.8 N held
// 5 s does not).
const TOUCH_FORCE_DEFAULT = 0.15;
const touchForce = () => {
  const v = Number($('press-force').value);
  return Number.isFinite(v) ? Math.min(1, Math.max(0.05, v)) : TOUCH_FORCE_DEFAULT;
};
// A press on the robot presses the simulator's finger while the pointer is down: sent at once,
// renewed every TOUCH_RENEW_MS for TOUCH_WINDOW s from then (a page that stops renewing lifts
// within it), lifted on release; at least TOUCH_MIN s, at most TOUCH_MAX s. The window rides out
// a page stalled by its own rendering (software WebGL on a loaded machine) for up to 0.8 s.
const TOUCH_MIN = 0.2, TOUCH_MAX = 10.0, TOUCH_WINDOW = 1.0, TOUCH_RENEW_MS = 200;
const HOLD_MS = 300;                // Space held this long is the pedal; a shorter tap plays/pauses
const STEP_S = 0.1;                 // the arrow keys' step (Shift: ten of them)

let info = null;        // GET /api/robot
let robot = null;       // the parsed URDF
let sensors = null;     // the parsed skin map
let view = null;        // RobotView (null until three.js has loaded, or without WebGL)
let timeline, sliders, banner, skinMap, log;
let state = null;
let motion = null;
let motionRevision = -1;
let measured = {};      // joint name -> measured rad
let lastJoints = null;  // the last joints event (for a view that loads after it)
let pressure = [];      // the last tactile event's pressure per sensor
let pedalHeld = false;
let pedalRefused = '';   // why the editor refused the pedal just pressed ('' when it did not)
let shownEpisode = null; // the episode the interpretation panel shows: { episode, final }
let lastError = '';
let messageTimer = null;
let clipboard = null;    // copied keyframes: { joints, keys: [{ dt, position }] from the first one }
let limbGroups = [];     // [{ name, joints }]: the limbs, for 'paste into'
const shown = { loop: null, speed: null };   // the editor's loop and speed last shown

// A message: the line in the transport bar (for a while) and the message log (kept).
function message(text, error = false) {
  const m = $('message');
  m.textContent = text;
  m.className = error ? 'error' : '';
  m.title = text;
  clearTimeout(messageTimer);
  messageTimer = setTimeout(() => { m.textContent = ''; }, 8000);
  if (log) log.add(text, error);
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

// The hold box shows what the simulator reports (its diagnostics, through the editor's health),
// except while a change the user asked for is on its way.
let holdAsked = null;
function showHeld(health) {
  if (!health) return;
  const box = $('hold');
  box.disabled = !health.simulator;
  if (holdAsked === null) box.checked = Boolean(health.held);
  else if (Boolean(health.held) === holdAsked) holdAsked = null;
}

let motionRequests = 0;
let pendingSelect = null;   // keyframe times to select once the motion shown has them
async function refreshMotion() {
  const mine = ++motionRequests;
  let m;
  try { m = await api.get('/api/motion'); } catch (e) { return message(e.message, true); }
  if (mine !== motionRequests) return;      // a later request is on its way: it wins
  motion = m;
  sliders.setJoints(motion.joints);
  timeline.update({ motion, duration: state ? state.duration : undefined });
  if (state) sliders.update(state.posture, measured, editable(), state.revision);
  // Keyframes just added or moved are selected once a motion that has them is shown (whichever
  // request brings it: an older one is dropped when a newer one is on its way).
  if (pendingSelect) {
    const idx = pendingSelect.map((t) => motion.keyframes.findIndex((k) => Math.abs(k.time - t) < 1e-6));
    if (idx.every((i) => i >= 0)) {
      pendingSelect = null;
      timeline.select(null);
      idx.forEach((i) => timeline.select(i, true));
    }
  }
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
  if (!window.tbt.timing.firstState) window.tbt.timing.firstState = performance.now();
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
  showHeld(s.health);
  // Loop and speed follow the editor when it changes them, and keep the user's choice otherwise
  // (the API takes them with play only).
  if (s.loop !== shown.loop) { $('loop').checked = s.loop; shown.loop = s.loop; }
  if (s.speed !== shown.speed && document.activeElement !== $('speed')) { $('speed').value = s.speed; shown.speed = s.speed; }
  $('interpolation').value = s.interpolation;
  timeline.update({ duration: s.duration, playhead: s.playhead });
  if (s.revision !== motionRevision) { motionRevision = s.revision; refreshMotion(); }
  sliders.update(s.posture, measured, editable(), s.revision);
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
  showInterpretation(i, info.motors.map((m) => m.name), (id) => examples.get(id));
}

function onJoints(j) {
  lastJoints = j;
  info.motors.forEach((m, k) => { measured[m.name] = j.position[k]; });
  if (view) view.setJoints(j.position, j.base);
}

// ---- the CoG estimate: the readout, and the drawing in the 3D view ---------------------------

// The interpreter's estimate (rt/tbt/cog_state), relayed by the editor as the `cog` event at
// ~20 Hz with the most severe state since the last one. Shown while the last one is at most
// COG_STALE_MS old; "falling" is held COG_FALL_HOLD_MS past its last sample, so a fall (half a
// second from the first sample to the floor) is seen, and the bounce at the impact is one flag. Only the estimate: never the simulator's truth, never the tilt.
const COG_STALE_MS = 1000;
const COG_FALL_HOLD_MS = 1000;
const COG_TEXT = { balanced: 'balanced', off_balance: 'off balance', falling: 'FALLING', unknown: 'unknown' };
const cog = { last: null, at: 0, fallingUntil: 0, fallTilt: null, fallShownAt: null, fallEndedAt: null, seen: { unknown: 0, balanced: 0, off_balance: 0, falling: 0 }, shown: null, events: 0 };

function onCog(c) {
  const now = performance.now();
  cog.last = c;
  cog.at = now;
  cog.events += 1;
  cog.seen[c.worst_state || c.state] = (cog.seen[c.worst_state || c.state] || 0) + 1;
  if (c.state === 'falling' || c.worst_state === 'falling') {
    // The drawn trunk's tilt when the estimate began to say so (for the test: it is no tilt rule).
    if (cog.shown !== 'falling') cog.fallTilt = baseTiltDeg();
    cog.fallingUntil = now + COG_FALL_HOLD_MS;
  }
  showCog();
}

// The drawn root's tilt (degrees) from the joints event's base pose, or null.
function baseTiltDeg() {
  const q = lastJoints && lastJoints.base && lastJoints.base.orientation;
  if (!q) return null;
  const [x, y] = q, up = 1 - 2 * (x * x + y * y);   // the root's z axis, its vertical component
  return Math.acos(Math.max(-1, Math.min(1, up))) * 180 / Math.PI;
}

function showCog() {
  const now = performance.now();
  const c = cog.last && now - cog.at <= COG_STALE_MS ? cog.last : null;
  const state = !c ? null : now < cog.fallingUntil ? 'falling' : c.state;
  const box = $('cog-readout');
  if (!c) {
    $('cog-state').textContent = 'no estimate';
    $('cog-none').textContent = cog.last ? 'none in the last second' : 'none yet (rt/tbt/cog_state)';
  } else {
    // Lying still: balanced on its side or back. Only a label: falling is the estimate's alone.
    const tilt = baseTiltDeg();
    $('cog-state').textContent = COG_TEXT[state] + (state === 'balanced' && tilt !== null && tilt > 60 ? ', lying' : '');
    const mm = (m) => `${m < 0 ? '−' : ''}${Math.abs(m * 1000).toFixed(0)} mm`;
    $('cog-margin').textContent = mm(c.support_margin);
    $('cog-height').textContent = mm(c.position[2]);
    $('cog-speed').textContent = `${Math.hypot(...c.velocity).toFixed(2)} m/s`;
  }
  box.dataset.state = state || 'none';
  // When "falling" came and went (wall clock, for the test to find the frames that show it).
  if (state === 'falling' && cog.shown !== 'falling') cog.fallShownAt = Date.now();
  if (state !== 'falling' && cog.shown === 'falling') cog.fallEndedAt = Date.now();
  cog.shown = state;
  if (view) view.setCog(c, state);
}

function setupPress() {
  const input = $('press-force');
  const stored = Number(localStorage.getItem('tbt.pressForce'));
  input.value = String(stored >= 0.05 && stored <= 1 ? stored : TOUCH_FORCE_DEFAULT);
  const show = () => { $('press-force-value').textContent = `${Math.round(touchForce() * 100)} %`; };
  input.oninput = () => {
    show();
    localStorage.setItem('tbt.pressForce', String(touchForce()));
  };
  show();
}

function setupCog() {
  const on = localStorage.getItem('tbt.showCog') !== '0';
  $('show-cog').checked = on;
  $('show-cog').onchange = () => {
    localStorage.setItem('tbt.showCog', $('show-cog').checked ? '1' : '0');
    if (view) view.setCogEnabled($('show-cog').checked);
  };
  showCog();
  // An estimate that stops coming goes away after COG_STALE_MS (and a held fall ends).
  setInterval(() => {
    const now = performance.now();
    const stale = cog.last && cog.shown !== null && now - cog.at > COG_STALE_MS;
    if (stale || (cog.shown === 'falling' && now >= cog.fallingUntil)) showCog();
  }, 200);
}

// ---- the skin: colours, hover, the touch's live pressure -------------------------------------

let hovered = { map: null, view: null };   // the sensor under the pointer in the map / the 3D view
let touchLive = null;                      // { sensor, until, peak, pressing }: the touch shown live

function showHover() {
  const text = (id) => (id === null ? '' : sensorText(info.sensors[id], pressure[id] || 0));
  $('skin-hover').textContent = hovered.map !== null ? text(hovered.map) : 'point at a patch for its name and pressure, press it to touch it';
  $('hover-info').textContent = typeof hovered.view === 'number' ? text(hovered.view) : (hovered.view || '');
}

function onTactile(t) {
  pressure = t.pressure;
  if (view) view.setPressure(t.pressure);
  skinMap.setPressure(t.pressure);
  if (hovered.map !== null || typeof hovered.view === 'number') showHover();
  if (touchLive) {
    const p = pressure[touchLive.sensor] || 0, s = info.sensors[touchLive.sensor];
    touchLive.peak = Math.max(touchLive.peak, p);
    const readout = $('touch-info');
    readout.dataset.live = p.toFixed(3);
    readout.dataset.peak = touchLive.peak.toFixed(3);
    if (!touchLive.pressing && performance.now() > touchLive.until) {
      // The readout is not left standing as if it were live: the touch is over.
      readout.textContent = `${s.name} (${readableName(s.name, 'sensor')}): peak ${touchLive.peak.toFixed(2)} — the finger lifted`;
      readout.dataset.pressing = '';
      touchLive = null;
      if (view) view.highlight(null);
      skinMap.highlight(null);
      return;
    }
    // The other fingers down with it (Shift, or a touch screen's), named after it.
    const others = touchLive.others ? touchLive.others() : '';
    readout.textContent = `${touchLive.pressing ? 'touching' : 'lifting from'} ${s.name} (${readableName(s.name, 'sensor')}): the skin reads ${p.toFixed(2)} ` +
      `(${(p * s.full_scale).toFixed(1)} N), peak ${touchLive.peak.toFixed(2)}` + (others ? `; with ${others}` : '');
  }
}

// ---- touching the robot on the screen ------------------------------------------------------

function setupTouch() {
  const el = $('view');
  // The fingers down: one per pointer (a touch screen's fingers, or the mouse), and those kept
  // down with Shift (so that a mouse presses several patches at once: a combination), which lift
  // when Shift is released. Keyed by pointer id; a kept finger is keyed by its own symbol.
  const presses = new Map();
  // The finger's requests in order: a lift must never overtake the renewal before it.
  let sent = Promise.resolve();
  const send = (body) => (sent = sent.then(() => api.post('/api/touch', body).then(() => null, (e) => e)));
  const anyDown = () => [...presses.values()].some((p) => !p.kept);
  const controlsBack = () => { if (view && !anyDown()) view.controls.enabled = true; };
  const lifted = (p) => {
    if (view) view.highlight(null);
    skinMap.highlight(null);
    if (touchLive && touchLive.sensor === p.sensor) touchLive = null;
    if (!presses.size) $('touch-info').dataset.pressing = '';
  };
  // The patches the fingers press, but `except`, joined by ' + '.
  const names = (except = null) => [...presses.values()]
    .filter((p) => p.sensor !== null && p.sensor !== except)
    .map((p) => info.sensors[p.sensor].name).join(' + ');
  // A press on a patch, in the 3D view or on the skin map: the finger down until the pointer
  // lifts (or, kept with Shift, until Shift is released).
  const startPress = (sensor, key) => {
    if ([...presses.values()].some((q) => q.sensor === sensor)) return false;  // pressed already
    const s = info.sensors[sensor];
    const force = touchForce() * s.full_scale;
    const p = { sensor, start: performance.now(), force, kept: false, key };
    presses.set(key, p);
    if (view) view.highlight(sensor);
    skinMap.highlight(sensor);
    $('touch-info').dataset.sensor = sensor;
    $('touch-info').dataset.pressing = '1';
    $('touch-info').textContent = presses.size > 1
      ? `touching ${names()}…`
      : `touching ${s.name} (${readableName(s.name, 'sensor')}, ${s.link})…`;
    // The skin's reading is shown live while the finger presses (and a little after it lifts).
    touchLive = { sensor, until: Infinity, peak: 0, pressing: true, others: () => names(sensor) };
    send({ sensor: p.sensor, force, duration: TOUCH_WINDOW }).then((err) => {
      if (!err) return;
      if (presses.get(p.key) === p) { clearTimeout(p.timer); presses.delete(p.key); controlsBack(); }
      message(err.reason || err.message, true);
      $('touch-info').textContent = `touch of ${s.name} refused`;
      lifted(p);
    });
    const renew = () => {
      if (presses.get(p.key) !== p) return;
      if (performance.now() - p.start >= TOUCH_MAX * 1000) return lift(p);
      send({ sensor: p.sensor, force, duration: TOUCH_WINDOW });
      p.timer = setTimeout(renew, TOUCH_RENEW_MS);
    };
    p.timer = setTimeout(renew, TOUCH_RENEW_MS);
    return true;
  };
  // Capture phase: decide before the orbit controls whether this press is a touch or a turn.
  el.addEventListener('pointerdown', (e) => {
    if (!view || e.button !== 0) return;
    const hit = view.pick(e.clientX, e.clientY);
    if (!hit) return;                          // the background: turn the view
    view.controls.enabled = false;
    if (hit.sensor === null) {
      $('touch-info').textContent = `${hit.link}: no skin here`;
      presses.set(e.pointerId, { sensor: null, key: e.pointerId, kept: false });
      return;
    }
    if (!startPress(hit.sensor, e.pointerId)) controlsBack();  // the view turns again
  }, { capture: true });
  // The skin map's patches press too: every patch at once, the back ones without turning the view.
  $('skin-map').addEventListener('pointerdown', (e) => {
    if (e.button !== 0 || presses.has(e.pointerId)) return;
    const cell = e.target.closest && e.target.closest('.skin-cell');
    if (!cell || !info.sensors[Number(cell.dataset.sensor)]) return;
    e.preventDefault();
    startPress(Number(cell.dataset.sensor), e.pointerId);
  });
  const lift = async (p) => {
    if (presses.get(p.key) !== p) return;
    presses.delete(p.key);
    clearTimeout(p.timer);
    controlsBack();
    if (p.sensor === null) return;
    const held = (performance.now() - p.start) / 1000;
    // A click presses TOUCH_MIN s at least: the rest of it, else the finger lifts now.
    const err = await (held < TOUCH_MIN
      ? send({ sensor: p.sensor, force: p.force, duration: TOUCH_MIN - held })
      : send({ sensor: p.sensor, force: 0 }));
    if (err) {
      message(err.reason || err.message, true);
      return lifted(p);
    }
    if (touchLive && touchLive.sensor === p.sensor) {
      touchLive.pressing = false;
      touchLive.until = performance.now() + Math.max(0, TOUCH_MIN - held) * 1000 + 600;
    }
    if (!presses.size) $('touch-info').dataset.pressing = '';
  };
  const release = (e) => {
    const p = presses.get(e.pointerId);
    if (!p) return;
    if (e.type === 'pointerup' && e.shiftKey && p.sensor !== null) {
      // Kept down: the next patch pressed is pressed together with it.
      presses.delete(p.key);
      p.kept = true;
      p.key = Symbol('kept');
      presses.set(p.key, p);
      controlsBack();
      $('touch-info').textContent = `touching ${names()} — press more with Shift, release Shift to lift`;
      return;
    }
    lift(p);
  };
  window.addEventListener('pointerup', release, { capture: true });
  window.addEventListener('pointercancel', release, { capture: true });
  const liftKept = () => { for (const p of [...presses.values()]) if (p.kept) lift(p); };
  window.addEventListener('keyup', (e) => { if (e.key === 'Shift') liftKept(); });
  window.addEventListener('blur', liftKept);
  // Hover: the patch under the pointer, named with its pressure (one pick per frame at most).
  let hoverAt = null;
  el.addEventListener('pointermove', (e) => {
    if (!view || presses.size || e.buttons) return;
    const first = hoverAt === null;
    hoverAt = [e.clientX, e.clientY];
    if (!first) return;
    requestAnimationFrame(() => {
      const hit = view && hoverAt && view.pick(...hoverAt);
      hoverAt = null;
      hovered.view = hit ? (hit.sensor !== null ? hit.sensor : `${hit.link}: no skin here`) : null;
      showHover();
    });
  });
  el.addEventListener('pointerleave', () => { hovered.view = null; showHover(); });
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

// ---- keyframe edits: add, delete, move, copy, paste -----------------------------------------

const round2 = (t) => Math.round(t * 100) / 100;
const playing = () => state && (state.mode === 'play' || state.mode === 'soft_start');

// Selects the keyframes at these times once the motion that has them is shown.
function selectTimes(times) {
  pendingSelect = times;
  return refreshMotion();
}

async function addKeyframeAt(t) {
  if (playing()) return message('pause before adding keyframes', true);
  const time = round2(t);
  const r = await act('/api/keyframes', { time });
  if (!r) return;
  timeline.setInsertAt(null);
  await act('/api/seek', { time });
  message(`keyframe added at ${time.toFixed(2)} s (the posture at the playhead)`);
  await selectTimes([time]);
}

async function deleteSelected() {
  const list = timeline.selectedList();
  if (!list.length) return message('select a keyframe to delete (click its mark)', true);
  // One request, one edit: one undo brings the whole selection back.
  if (!(await act('/api/keyframes/delete_selection', { indices: list }))) return;
  timeline.select(null);
  message(`deleted ${list.length} keyframe${list.length > 1 ? 's' : ''}`);
}

// Moves the keyframes together by dt (rounded so that the first lands on a 10 ms step; none
// before 0), as one request and one undo step; the editor refuses the whole move if one would
// land on a keyframe that stays.
async function moveKeyframes(indices, dt) {
  if (!motion || !indices.length) return;
  const first = Math.min(...indices.map((i) => motion.keyframes[i].time));
  const shift = round2(Math.max(0, first + dt)) - first;
  if (Math.abs(shift) < 1e-9) return;
  const r = await act('/api/keyframes/shift', { indices, shift });
  if (!r) return;
  await selectTimes(indices.map((i) => motion.keyframes[i].time + shift));
}

// A keyframe as a whole posture: a joint it does not set takes the motion's value there.
function wholePosture(k) {
  return motion.joints.map((j, c) => (!k.mask || !k.mask.length || k.mask[c] ? k.position[c]
    : valueAt(jointKeys(motion.keyframes, c), k.time, motion.interpolation)));
}

function copySelected() {
  const list = timeline.selectedList();
  if (!list.length || !motion) return message('select keyframes to copy (click a mark; Shift+click for more)', true);
  const kfs = list.map((i) => motion.keyframes[i]);
  clipboard = { joints: motion.joints.join(), keys: kfs.map((k) => ({ dt: k.time - kfs[0].time, position: wholePosture(k) })) };
  $('kf-paste').disabled = false;
  $('kf-paste-into').disabled = false;
  message(`copied ${kfs.length} keyframe${kfs.length > 1 ? 's' : ''}: Ctrl+V pastes at the playhead, Shift+Ctrl+V into the selected tracks only`);
}

const keyframeAt = (t) => motion.keyframes.find((k) => Math.abs(k.time - t) < 1e-6);
const sets = (k, c) => !k.mask || !k.mask.length || k.mask[c];
// A paste's time: an existing keyframe's when it lands on one (within the motion's 1 µs), else on
// the 10 ms grid of every other edit.
const pasteTime = (t) => { const k = keyframeAt(t); return k ? k.time : round2(t); };
// Whether writing keyframe w would change the motion (a paste of what is there already is no
// edit, and no undo step that undoes nothing).
function changes(w) {
  const k = keyframeAt(w.time);
  if (!k) return true;
  if (!w.mask) return motion.joints.some((_, c) => !sets(k, c) || k.position[c] !== w.position[c]);
  return w.mask.some((m, c) => m && (!sets(k, c) || k.position[c] !== w.position[c]));
}

const plural = (n, what) => `${n} ${what}${n === 1 ? '' : 's'}`;
const timesText = (ts) => (ts.length <= 5 ? ts.map((t) => t.toFixed(2)).join(', ')
  : `${ts[0].toFixed(2)} … ${ts[ts.length - 1].toFixed(2)}`) + ' s';

// Writes the keyframes as one request, one edit and one undo step (POST /api/keyframes/paste):
// whole or nothing. `what` names the joints of a partial paste (null: whole keyframes).
async function pasteKeyframes(keys, what) {
  const times = keys.map((k) => k.time);
  if (!keys.some(changes)) return message(`nothing to paste: the keyframes at ${timesText(times)} already hold what was copied`);
  const made = keys.filter((k) => !keyframeAt(k.time)).length;
  const r = await act('/api/keyframes/paste', { keyframes: keys });
  if (!r) return;
  timeline.setInsertAt(null);
  message(what === null
    ? `pasted ${plural(keys.length, 'keyframe')} at ${timesText(times)}${keys.length - made ? ` (${keys.length - made} replaced)` : ''}: one undo step`
    : `pasted ${what} into ${plural(keys.length, 'keyframe')} at ${timesText(times)}${made ? ` (${made} new, partial)` : ''}: one undo step`);
  await selectTimes(times);
}

function canPaste() {
  if (!clipboard) { message('nothing copied: select keyframes and press Ctrl+C', true); return false; }
  if (!motion || clipboard.joints !== motion.joints.join()) { message('the copied keyframes are of a motion with other joints', true); return false; }
  if (!state || state.mode !== 'pause') { message('pause (and release the pedal) before pasting keyframes', true); return false; }
  return true;
}

// Ctrl+V: the copied keyframes whole, at the playhead or the insertion point, keeping their
// spacing; one there already is replaced.
async function paste() {
  if (!canPaste()) return;
  const base = timeline.insertAt !== null ? timeline.insertAt : state.playhead;
  const keys = clipboard.keys.map((c) => ({ time: pasteTime(base + c.dt), position: c.position }));
  await pasteKeyframes(keys, null);
}

// Shift+Ctrl+V, 'paste into': only `joints` of the copied keyframes, onto the selected keyframes
// (one copied keyframe onto each; several keep their spacing from the first selected), else at
// the playhead or the insertion point; where no keyframe is, a partial one is made (it sets only
// those joints). `what` names the joints ("the left arm").
async function pasteInto(joints, what) {
  if (!canPaste()) return;
  const mask = motion.joints.map((j) => joints.has(j));
  if (!mask.some(Boolean)) return message(`${what} has no joint of this motion`, true);
  const sel = timeline.selectedList();
  let times;
  if (sel.length && clipboard.keys.length === 1) times = sel.map((i) => motion.keyframes[i].time);
  else {
    const base = sel.length ? motion.keyframes[sel[0]].time : (timeline.insertAt !== null ? timeline.insertAt : state.playhead);
    times = clipboard.keys.map((c) => pasteTime(base + c.dt));
  }
  const keys = times.map((time, i) => ({ time, position: clipboard.keys[Math.min(i, clipboard.keys.length - 1)].position, mask }));
  await pasteKeyframes(keys, what);
}

// The selected tracks' joints, named as the tracks are.
function pasteIntoTracks() {
  if (!canPaste()) return;
  const tracks = timeline.selectedTracks();
  if (!tracks.length) {
    return message("select the tracks to paste into first: click a track's name in the timeline (Ctrl+click for more), or choose a limb in 'paste into'", true);
  }
  const names = tracks.map((k) => { const [kind, name] = k.split(/:(.*)/); return kind === 'joint' ? readableName(name) : name; });
  return pasteInto(timeline.trackJoints(), `the ${names.join(', ')}`);
}

function seekStep(dt) {
  if (!state) return;
  // Past the end the arrows move the insertion point, as a click there does, so a motion is
  // extended from the keyboard too (a new one's single keyframe: → then + keyframe).
  const from = timeline.insertAt !== null ? timeline.insertAt : state.playhead;
  const t = Math.max(0, round2(from + dt));
  timeline.reveal(t);
  if (t > state.duration + 1e-9) {
    timeline.setInsertAt(t);
    if (state.playhead < state.duration - 1e-9) act('/api/seek', { time: state.duration });
    return;
  }
  if (timeline.insertAt !== null) timeline.setInsertAt(null);
  act('/api/seek', { time: t });
}

// The keyframe before (dir -1) or after (+1) the playhead: selected, and the playhead there.
function seekKeyframe(dir) {
  if (!motion || !state || !motion.keyframes.length) return;
  const ts = motion.keyframes.map((k) => k.time);
  const i = dir > 0 ? ts.findIndex((t) => t > state.playhead + 1e-6)
    : ts.map((t, k) => [t, k]).filter(([t]) => t < state.playhead - 1e-6).map(([, k]) => k).pop();
  if (i === undefined || i < 0) return;
  timeline.select(i);
  timeline.reveal(ts[i]);
  act('/api/seek', { time: ts[i] });
}

function togglePlay() {
  if (!state) return;
  if (playing()) act('/api/pause');
  else if (state.mode === 'pause') $('play').click();
}

// Keys go to the page unless a text, number or list control has the focus (a slider's arrows move
// the slider).
const typing = (e) => e.target instanceof HTMLElement &&
  (e.target.tagName === 'TEXTAREA' || e.target.tagName === 'SELECT' || e.target.isContentEditable ||
   (e.target.tagName === 'INPUT' && e.target.type !== 'checkbox' && e.target.type !== 'button'));
const spaceTyping = (e) => e.target instanceof HTMLElement &&
  (e.target.tagName === 'TEXTAREA' || (e.target.tagName === 'INPUT' && ['text', 'search', 'number', ''].includes(e.target.type)));

function setupKeys() {
  let spaceTimer = null, spaceHeld = false;
  window.addEventListener('keydown', (e) => {
    if (e.code === 'Space') {
      if (spaceTyping(e)) return;
      e.preventDefault();                      // no button "click", no page scroll
      if (document.activeElement instanceof HTMLButtonElement) document.activeElement.blur();
      if (e.repeat || spaceTimer || spaceHeld) return;
      // Held: the pedal; tapped: play / pause.
      spaceTimer = setTimeout(() => { spaceTimer = null; spaceHeld = true; setPedal(true); }, HOLD_MS);
      return;
    }
    const ctrl = e.ctrlKey || e.metaKey;
    if (ctrl && e.key.toLowerCase() === 'z') {
      e.preventDefault();
      act(e.shiftKey ? '/api/redo' : '/api/undo');
    } else if (ctrl && e.key.toLowerCase() === 'y') {
      e.preventDefault();
      act('/api/redo');
    }
    if (typing(e)) return;
    const k = e.key;
    if (ctrl && k.toLowerCase() === 'c') { e.preventDefault(); copySelected(); }
    else if (ctrl && e.shiftKey && k.toLowerCase() === 'v') { e.preventDefault(); pasteIntoTracks(); }
    else if (ctrl && k.toLowerCase() === 'v') { e.preventDefault(); paste(); }
    else if (ctrl && k.toLowerCase() === 'a') { e.preventDefault(); timeline.selectAll(); }
    else if (ctrl) return;
    else if (k === 'Delete' || k === 'Backspace') { e.preventDefault(); deleteSelected(); }
    else if (e.altKey && (k === 'ArrowLeft' || k === 'ArrowRight')) {
      // Alt: the selected keyframes move instead of the playhead (Shift: 10 ms).
      e.preventDefault();
      const list = timeline.selectedList();
      if (!list.length) return message('select keyframes to move (click a mark)', true);
      moveKeyframes(list, (k === 'ArrowLeft' ? -1 : 1) * (e.shiftKey ? 0.01 : STEP_S));
    } else if (k === 'ArrowLeft' || k === 'ArrowRight') {
      e.preventDefault();
      seekStep((k === 'ArrowLeft' ? -1 : 1) * STEP_S * (e.shiftKey ? 10 : 1));
    } else if (k === 'ArrowUp' || k === 'ArrowDown') { e.preventDefault(); seekKeyframe(k === 'ArrowUp' ? -1 : 1); }
    else if (k === 'Home') { e.preventDefault(); timeline.reveal(0); act('/api/seek', { time: 0 }); }
    else if (k === 'End') { e.preventDefault(); if (state) { timeline.reveal(state.duration); act('/api/seek', { time: state.duration }); } }
    else if (k === 'Escape') { timeline.select(null); timeline.setInsertAt(null); timeline.clearTracks(); }
    else if (k === '+' || k === '=') timeline.zoom(0.5);
    else if (k === '-') timeline.zoom(2);
  });
  window.addEventListener('keyup', (e) => {
    if (e.code !== 'Space' || spaceTyping(e)) return;
    e.preventDefault();
    if (spaceTimer) { clearTimeout(spaceTimer); spaceTimer = null; togglePlay(); }
    else if (spaceHeld) { spaceHeld = false; setPedal(false); }
  });
  // A pedal held when the page loses focus would never see its release.
  window.addEventListener('blur', () => {
    clearTimeout(spaceTimer);
    spaceTimer = null;
    spaceHeld = false;
    setPedal(false);
  });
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
  $('hold').onchange = async () => {
    const held = $('hold').checked;
    holdAsked = held;
    if (await act('/api/hold', { held })) {
      message(held ? 'holding the robot: a steady hand on its trunk, a press does not throw it over'
        : 'the robot let go: it stands on its own again');
    } else {
      holdAsked = null;
      $('hold').checked = !held;
    }
  };
  $('kf-add').onclick = async () => {
    if (timeline.insertAt !== null) return addKeyframeAt(timeline.insertAt);
    const r = await act('/api/keyframes');
    if (r) { await refreshMotion(); timeline.select(r.index); }
  };
  $('kf-delete').onclick = deleteSelected;
  $('kf-copy').onclick = copySelected;
  $('kf-paste').onclick = paste;
  $('kf-paste').disabled = true;
  // 'paste into': the selected tracks, or a limb; the menu goes back to its title.
  const into = $('kf-paste-into');
  into.replaceChildren(new Option('paste into…', ''), new Option('the selected tracks (Shift+Ctrl+V)', 'tracks'),
    ...limbGroups.map((g) => new Option(`the ${g.name}`, `limb:${g.name}`)));
  into.disabled = true;
  into.onchange = () => {
    const v = into.value;
    into.value = '';
    into.blur();   // focused, its arrow keys would choose (and paste) again
    if (v === 'tracks') pasteIntoTracks();
    else if (v) {
      const g = limbGroups.find((x) => `limb:${x.name}` === v);
      pasteInto(new Set(g.joints), `the ${g.name}`);
    }
  };
  $('kf-mirror').onclick = () => { if (timeline.selected !== null) act('/api/keyframes/mirror', { index: timeline.selected }); };
  $('interpolation').onchange = () => act('/api/interpolation', { interpolation: $('interpolation').value });
  $('zoom-in').onclick = () => timeline.zoom(0.5);
  $('zoom-out').onclick = () => timeline.zoom(2);
  $('zoom-fit').onclick = () => timeline.fit();
  $('reset-view').onclick = () => view && view.resetView();
  $('log-clear').onclick = () => log.clear();
  $('keys-help').onclick = () => message($('keys-help').title);
  $('save').onclick = async () => {
    const name = $('save-name').value.trim() || (state && state.motion) || 'untitled';
    // Saving under a saved name other than the motion's own file replaces another motion: asked
    // first (the list may be stale, so the editor's is read now).
    if (state && name !== state.file) {
      const saved = await api.get('/api/motions').then((r) => r.motions, () => []);
      if (saved.includes(name) && !window.confirm(`A motion '${name}' is saved already. Replace it with this one?`))
        return message(`not saved: the saved '${name}' is kept`);
    }
    const r = await act('/api/save', { name });
    if (r) { message(`saved ${r.path}`); refreshMotions(name); }
  };
  $('export').onclick = async () => {
    const name = $('save-name').value.trim() || (state && state.motion) || 'untitled';
    const r = await act('/api/export', { name, rate: 50 });
    if (r) message(`exported ${r.path}`);
  };
  // Load and New replace the motion, and its undo history with it: unsaved edits are asked about
  // first (the autosave then holds the new motion, so they would be gone).
  const mayDiscard = (what) => !state || state.saved ||
    window.confirm(`The motion '${state.motion}' has unsaved changes. ${what} and lose them?`);
  const load = async () => {
    const name = $('motion-list').value;
    if (!name) return message('choose a motion to load', true);
    if (!mayDiscard(`Load '${name}'`)) return message(`not loaded: '${state.motion}' is unsaved`);
    if (await act('/api/load', { name })) { message(`loaded ${name}`); $('save-name').value = name; refreshMotion(); }
  };
  $('load').onclick = load;
  $('new-motion').onclick = async () => {
    if (!mayDiscard('Start a new motion')) return message(`no new motion: '${state.motion}' is unsaved`);
    if (await act('/api/new', {})) { message('a new motion: one keyframe at 0 s, standing straight'); $('save-name').value = ''; refreshMotion(); }
  };
  $('motion-list').ondblclick = load;
  $('refresh-list').onclick = () => refreshMotions();
  $('save-name').addEventListener('keydown', (e) => { if (e.key === 'Enter') $('save').click(); });
}

// The side panel's width and the timeline's height follow their drag bars, kept across loads.
function setupResizers() {
  const root = document.documentElement.style;
  const saved = (k) => Number(localStorage.getItem(k)) || 0;
  const sideW = (w) => Math.round(Math.min(window.innerWidth * 0.75, Math.max(300, w)));
  const tracksH = (h) => Math.round(Math.min(window.innerHeight * 0.6, Math.max(40, h)));
  if (saved('tbt.sideWidth')) root.setProperty('--side-w', `${sideW(saved('tbt.sideWidth'))}px`);
  if (saved('tbt.tracksHeight')) root.setProperty('--tracks-h', `${tracksH(saved('tbt.tracksHeight'))}px`);
  const drag = (bar, onMove) => {
    bar.addEventListener('pointerdown', (e) => {
      e.preventDefault();
      bar.setPointerCapture(e.pointerId);
      bar.classList.add('dragging');
      const start = { x: e.clientX, y: e.clientY, side: $('side').offsetWidth, tracks: $('tl-tracks-box').offsetHeight };
      const move = (m) => onMove(m, start);
      const up = () => { bar.classList.remove('dragging'); bar.removeEventListener('pointermove', move); bar.removeEventListener('pointerup', up); };
      bar.addEventListener('pointermove', move);
      bar.addEventListener('pointerup', up);
    });
  };
  drag($('side-resizer'), (m, s) => {
    const w = sideW(s.side - (m.clientX - s.x));
    root.setProperty('--side-w', `${w}px`);
    localStorage.setItem('tbt.sideWidth', w);
  });
  drag($('tl-resizer'), (m, s) => {
    const h = tracksH(s.tracks - (m.clientY - s.y));
    root.setProperty('--tracks-h', `${h}px`);
    localStorage.setItem('tbt.tracksHeight', h);
  });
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

// three.js downloads and compiles while the rest starts; the view is built once the state shows.
let viewModule = null;
function importView() {
  window.tbt.timing.viewImport = performance.now();
  viewModule = import('./robot_view.js');
  viewModule.catch(() => {});   // reported by loadView
}

async function loadView() {
  const timing = window.tbt.timing;
  try {
    const { RobotView } = await viewModule;
    timing.viewModule = performance.now();
    view = new RobotView($('view'), robot, sensors);
    timing.viewBuilt = performance.now();
    if (lastJoints) view.setJoints(lastJoints.position, lastJoints.base);
    if (pressure.length) view.setPressure(pressure);
    view.setCogEnabled($('show-cog').checked);
    showCog();
  } catch (e) {
    $('view').textContent = `The 3D view needs WebGL: ${e.message}`;
  }
  $('view-loading').hidden = true;
}

async function main() {
  importView();
  banner = new HealthBanner($('banner'), $('health'));
  log = new MessageLog($('log'), $('log-count'));
  setupResizers();
  info = await api.get('/api/robot');
  const [urdf, skin] = await Promise.all([api.getText(info.urdf || '/api/robot/urdf'),
    api.getText(info.skin || '/api/robot/skin')]);
  robot = parseUrdf(urdf);
  sensors = parseSkin(skin);
  const groups = limbs(robot);
  limbGroups = groups;
  skinMap = new SkinMap($('skin-map'), $('skin-scale'), robot, sensors, {
    onHover: (id) => { hovered.map = id; showHover(); },
  });
  timeline = new Timeline($('timeline'), $('tl-tracks'), {
    groups, motors: info.motors, nameOf: (n) => readableName(n),
    onSeek: seeker(),
    onMove: moveKeyframes,
    onAddAt: addKeyframeAt,
    onInsertPoint: (t) => {
      $('kf-add').textContent = t === null ? '+ keyframe' : `+ keyframe at ${t.toFixed(2)} s`;
    },
    onTrackSelect: (tracks) => {
      const o = $('kf-paste-into').querySelector('option[value="tracks"]');
      if (!o) return;
      o.textContent = tracks.length ? `the selected tracks: ${tracks.map((k) => k.split(/:(.*)/)[1]).map((n) => (n.includes('.') ? readableName(n) : n)).join(', ')} (Shift+Ctrl+V)`
        : 'the selected tracks (Shift+Ctrl+V)';
    },
    onSelect: (list) => {
      $('kf-delete').disabled = list.length === 0;
      $('kf-copy').disabled = list.length === 0;
      $('kf-mirror').disabled = list.length !== 1;
    },
  });
  timeline.select(null);
  sliders = new Sliders($('sliders'), {
    groups, motors: info.motors,
    onSet: (body) => act('/api/joints', body),
    onNote: (text) => message(text, true),
  });
  setupTouch();
  setupKeys();
  setupControls();
  setupCog();
  setupPress();
  onState(await api.get('/api/state'));
  await refreshMotion();
  refreshCounters();
  refreshMotions();
  refreshExamples();
  api.subscribe({
    state: (s) => { window.tbt.stateCount += 1; onState(s); },
    joints: onJoints,
    tactile: onTactile,
    cog: onCog,
    interpretation: onInterpretation,
    motion: () => refreshMotion(),
    counters: () => refreshCounters(),
    example: onExample,
    taught: (t) => message(`taught: example #${t.example} (episode ${t.episode})`),
    teach_failed: (t) => message(`not taught (episode ${t.episode}): ${t.reason}`, true),
    health: (h) => { banner.setHealth(h); showHeld(h); },
  }, (ok) => banner.setConnected(ok));
  // The page is usable from here; three.js loads after this frame is drawn.
  await new Promise((r) => requestAnimationFrame(() => setTimeout(r, 0)));
  await loadView();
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
  timelineInfo: () => timeline.info(),
  // The value the timeline draws for a joint at time t (rad).
  curveAt: (joint, t) => valueAt(jointKeys(motion.keyframes, motion.joints.indexOf(joint)), t, motion.interpolation),
  skinMapInfo: () => skinMap.info(),
  log: () => log.entries.map((e) => ({ text: e.text, error: e.error })),
  stateCount: 0,
  timing: { firstState: 0, firstFrame: 0 },
  state: () => state,
  shownEpisode: () => shownEpisode,
  motion: () => motion,
  robot: () => info,
  examples: () => [...examples.values()],
  // The CoG estimate: the last `cog` event, the state shown (null: nothing), how many events of
  // each (worst) state came, the readout's text, and what the 3D view drew.
  cogInfo: () => ({
    last: cog.last, age: cog.last ? (performance.now() - cog.at) / 1000 : null, shown: cog.shown,
    seen: { ...cog.seen }, events: cog.events, tilt: baseTiltDeg(), fallTilt: cog.fallTilt, fallShownAt: cog.fallShownAt, fallEndedAt: cog.fallEndedAt,
    readout: { state: $('cog-readout').dataset.state, text: $('cog-state').textContent,
      numbers: $('cog-readout').dataset.state === 'none' ? $('cog-none').textContent
        : `margin ${$('cog-margin').textContent} · height ${$('cog-height').textContent} · speed ${$('cog-speed').textContent}` },
    drawn: view ? view.cogInfo() : null,
  }),
};

main().catch((e) => {
  console.error(e);
  $('banner').hidden = false;
  $('banner').textContent = `The page could not start: ${e.message}`;
});
