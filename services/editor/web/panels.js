// The feedback panels: the last interpretation, the taught examples, the learning curve (touches,
// taught, ratio over time) and the banner saying which process is lost.
const DEG = 180 / Math.PI;
const NS = 'http://www.w3.org/2000/svg';
// How an example answers (the interpretation's example_roles): the taught touch itself, the part
// of it that no smaller taught pattern covers, or one patch's share split from it.
const ROLE_TEXT = { taught: '', part: ' (part of it)', split: ' (split from it)' };

// interp: the `interpretation` event; motorNames: robot motor order (the change's order).
// `exampleOf(id)`: the taught example with that id as the editor lists it (its touch), if known.
export function showInterpretation(interp, motorNames, exampleOf = () => undefined) {
  document.getElementById('interp-episode').textContent =
    `episode ${interp.episode}${interp.final ? '' : ' (live)'}`;
  // Where the finger landed as the skin read it (a neighbouring patch means its own instruction).
  const read = (interp.touch || []).slice(0, 4).map((t) => `${t.name} ${t.intensity.toFixed(2)}`);
  // An example answers only a touch that presses all its patches, so an answering patch that was
  // not pressed means the interpreter read a press beside a taught patch as that patch.
  const pressed = new Set((interp.touch || []).map((t) => t.sensor));
  const roles = interp.example_roles || [];
  const borrowed = new Map();
  for (const [k, id] of (interp.example_ids || []).entries()) {
    // A part or a split guess comes from a taught touch of more patches than were pressed.
    if ((roles[k] || 'taught') !== 'taught') continue;
    for (const t of (exampleOf(id) || {}).touch || []) {
      if (!pressed.has(t.sensor)) borrowed.set(t.sensor, t.name);
    }
  }
  const readAs = borrowed.size
    ? ` — read as ${[...borrowed.values()].join(', ')}, the nearest taught patch` : '';
  document.getElementById('interp-touch').textContent = read.length
    ? `touch read: ${read.join(', ')}${interp.touch.length > 4 ? ', …' : ''}${readAs}` : '';
  document.getElementById('interp-touch').dataset.readAs = [...borrowed.keys()].join(' ');
  const table = document.getElementById('interp-change');
  table.replaceChildren();
  const changed = interp.change.map((c, k) => [motorNames[k], c]).filter(([, c]) => Math.abs(c) > 1e-4);
  const guessed = interp.guessed || [];
  if (!changed.length) {
    const tr = table.insertRow();
    tr.insertCell().textContent = interp.example_ids.length || guessed.length ? 'no change' : 'no change (nothing taught matches this touch)';
  }
  for (const [name, c] of changed) {
    const tr = table.insertRow();
    tr.dataset.joint = name;
    tr.insertCell().textContent = name;
    const v = tr.insertCell();
    v.textContent = `${c > 0 ? '+' : ''}${(c * DEG).toFixed(1)}°`;
    v.className = 'num';
  }
  const ex = document.getElementById('interp-examples');
  ex.replaceChildren();
  if (interp.example_ids.length) {
    const title = document.createElement('div');
    title.textContent = 'from examples (weight):';
    ex.appendChild(title);
    const wmax = Math.max(...interp.weights, 1e-9);
    interp.example_ids.forEach((id, i) => {
      const row = document.createElement('div');
      row.className = 'example';
      row.dataset.example = id;
      const bar = document.createElement('span');
      bar.className = 'bar';
      bar.style.width = `${Math.round((interp.weights[i] / wmax) * 80)}px`;
      const text = document.createElement('span');
      const role = roles[i] || 'taught';
      row.dataset.role = role;
      text.textContent = `#${id}  ${interp.weights[i].toFixed(3)}${ROLE_TEXT[role] ?? ` (${role})`}`;
      row.append(text, bar);
      ex.appendChild(row);
    });
  }
  if (guessed.length) {
    // The push prior (tbt-interpreter --push-prior): no example, the patch's geometry.
    const row = document.createElement('div');
    row.className = 'guessed';
    row.dataset.sensors = guessed.map((g) => g.sensor).join(' ');
    row.textContent = `guessed, nothing taught: ${guessed.map((g) => g.name).join(', ')} — moved the way a push there turns the joint`;
    ex.appendChild(row);
  }
}


const two = (n) => String(n).padStart(2, '0');
function when(t) {
  const d = new Date(t * 1000);
  return `${d.getFullYear()}-${two(d.getMonth() + 1)}-${two(d.getDate())} ${two(d.getHours())}:${two(d.getMinutes())}:${two(d.getSeconds())}`;
}
const signed = (deg) => `${deg > 0 ? '+' : ''}${deg.toFixed(1)}°`;

// examples: the examples as GET /api/examples lists them (newest first); onEdit(id, action)
// with action 'enable' | 'disable' | 'delete'.
export function showExamples(container, count, examples, onEdit) {
  const shown = examples.slice(0, 300);
  count.textContent = `(${examples.length}${examples.length ? `, ${examples.filter((e) => e.state === 'disabled').length} disabled` : ''})`;
  container.replaceChildren();
  if (!shown.length) {
    const none = document.createElement('div');
    none.className = 'empty';
    none.textContent = 'nothing taught yet: hold the pedal after a touch to teach it';
    container.appendChild(none);
    return;
  }
  for (const e of shown) {
    const row = document.createElement('div');
    row.className = `ex-row ${e.state}`;
    row.dataset.testid = `example-${e.id}`;
    row.dataset.state = e.state;
    const line = (cls, text) => {
      const d = document.createElement('div');
      d.className = cls;
      d.textContent = text;
      row.appendChild(d);
      return d;
    };
    const head = line('ex-head', `#${e.id} · ${when(e.time)}${e.accepted ? ' · accepted' : ''}`);
    if (e.accepted) {
      // Not shown with the pedal: an inferred response the teacher let stand, kept as answered.
      head.title = 'The robot inferred this response and you let it stand: kept as it answered';
    }
    const touch = e.touch.slice(0, 3).map((t) => `${t.name} ${t.intensity.toFixed(2)}`).join(', ');
    line('ex-line ex-touch', `touch: ${touch || '(nothing read)'}${e.touch.length > 3 ? ', …' : ''}`);
    const posture = e.posture.slice(0, 3).map((p) => `${p.joint} ${p.deg.toFixed(0)}°`).join(', ');
    const where = e.keyframe >= 0 ? `keyframe ${e.keyframe}${e.motion ? ` of ${e.motion}` : ''}` : (e.motion || 'no keyframe');
    const tilt = e.tilt_deg !== null && e.tilt_deg !== undefined ? `, tilt ${e.tilt_deg.toFixed(0)}°` : '';
    line('ex-line ex-posture', `at: ${where}; ${posture || 'standing straight'}${tilt}`);
    const change = e.change.map((c) => `${c.joint} ${signed(c.deg)}`).join(', ');
    line('ex-line ex-change', `change: ${change || 'none'}`);
    const buttons = document.createElement('div');
    buttons.className = 'ex-buttons';
    const toggle = document.createElement('button');
    toggle.textContent = e.state === 'disabled' ? 'enable' : 'disable';
    toggle.dataset.testid = `example-toggle-${e.id}`;
    toggle.title = e.state === 'disabled' ? 'Use this example again' : 'Stop using this example (it is kept)';
    toggle.onclick = () => onEdit(e.id, e.state === 'disabled' ? 'enable' : 'disable', toggle);
    const del = document.createElement('button');
    del.textContent = 'delete';
    del.dataset.testid = `example-delete-${e.id}`;
    del.title = 'Forget this example for good';
    del.onclick = () => onEdit(e.id, 'delete', del);
    buttons.append(toggle, del);
    row.appendChild(buttons);
    container.appendChild(row);
  }
}

// counters: GET /api/counters. Touches and taught as steps over time; the ratio on its own 0..1
// scale (right), as in the papers' learning curves.
export function plotCounters(svg, counters) {
  document.getElementById('touches').textContent = counters.touches;
  document.getElementById('taught').textContent = counters.taught;
  document.getElementById('ratio').textContent = counters.ratio.toFixed(2);
  svg.replaceChildren();
  const W = 300, H = 110, L = 24, R = 24, T = 8, B = 16;
  const add = (tag, attrs, text) => {
    const e = document.createElementNS(NS, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    if (text !== undefined) e.textContent = text;
    svg.appendChild(e);
    return e;
  };
  add('rect', { x: L, y: T, width: W - L - R, height: H - T - B, class: 'plot-bg' });
  const s = counters.series;
  if (!s.length) {
    // The totals are the user's across restarts, the curve this run's.
    const none = counters.touches ? `none since the editor started (${counters.touches} before)` : 'no touches yet';
    add('text', { x: W / 2, y: H / 2, class: 'plot-label', 'text-anchor': 'middle', 'data-testid': 'plot-empty' }, none);
    return;
  }
  // A little room after the last sample, so its values show as more than an edge.
  const t0 = s[0].t, tn = s[s.length - 1].t, t1 = tn + Math.max(1, 0.08 * (tn - t0));
  const nmax = Math.max(1, ...s.map((p) => p.touches));
  const x = (t) => L + ((t - t0) / (t1 - t0)) * (W - L - R);
  const y = (n) => H - B - (n / nmax) * (H - T - B);
  const yr = (r) => H - B - r * (H - T - B);
  const steps = (key) => s.map((p, i) => (i ? `H${x(p.t)} V${y(p[key])}` : `M${x(p.t)},${y(p[key])}`)).join(' ') +
    ` H${x(t1)}`;
  add('path', { d: steps('touches'), class: 'plot-touches', 'data-testid': 'plot-touches' });
  add('path', { d: steps('taught'), class: 'plot-taught', 'data-testid': 'plot-taught' });
  const r = (p) => yr(p.touches ? p.taught / p.touches : 0);
  const ratio = s.map((p, i) => (i ? `H${x(p.t)} V${r(p)}` : `M${x(p.t)},${r(p)}`)).join(' ') + ` H${x(t1)}`;
  add('path', { d: ratio, class: 'plot-ratio', 'data-testid': 'plot-ratio' });
  add('text', { x: L - 3, y: T + 8, class: 'plot-label', 'text-anchor': 'end' }, nmax);
  add('text', { x: L - 3, y: H - B, class: 'plot-label', 'text-anchor': 'end' }, 0);
  add('text', { x: W - R + 3, y: T + 8, class: 'plot-label plot-ratio-label' }, '1');
  add('text', { x: W - R + 3, y: H - B, class: 'plot-label plot-ratio-label' }, '0');
  add('text', { x: L, y: H - 3, class: 'plot-label' }, 'touches');
  add('text', { x: L + 52, y: H - 3, class: 'plot-label plot-taught-label' }, 'taught');
  add('text', { x: L + 96, y: H - 3, class: 'plot-label plot-ratio-label' }, 'ratio');
  add('text', { x: W - R, y: H - 3, class: 'plot-label', 'text-anchor': 'end' }, `${(t1 - t0).toFixed(0)} s`);
}

// The banner names what is lost. The simulator only counts once it has been seen (a real robot
// runs without one); the editor itself is lost when the event stream is down.
export class HealthBanner {
  constructor(banner, summary) {
    this.banner = banner;
    this.summary = summary;
    this.simSeen = false;
    this.connected = true;
    this.health = null;
  }
  setConnected(ok) { this.connected = ok; this.draw(); }
  setHealth(h) {
    this.health = h;
    if (h.simulator) this.simSeen = true;
    this.draw();
  }
  draw() {
    const lost = [];
    if (!this.connected) lost.push('the editor (no event stream: is tbt-editor running?)');
    const h = this.health;
    if (h && this.connected) {
      if (!h.robot) lost.push('the robot (no joint states for 1 s)');
      if (!h.interpreter) lost.push('the interpreter (tbt-interpreter silent for 3 s)');
      if (!h.simulator && (this.simSeen || h.robot_source === 'tbt-sim')) lost.push('the simulator (tbt-sim silent for 3 s)');
    }
    const fallen = h && this.connected && h.fallen;
    const error = h && this.connected && h.robot_error;
    const behind = h && this.connected && h.simulator_behind;
    this.banner.hidden = lost.length === 0 && !fallen && !error && !behind;
    this.banner.textContent = [lost.length ? 'LOST: ' + lost.join(' · ') : '',
      error ? `The robot reports an error: ${h.robot_error}` : '',
      behind ? `The simulator runs at ${Number(h.simulator_real_time_factor).toFixed(2)}× real time (a busy machine, or physics too fine for it): touches' holds, playback and stamps stretch` : '',
      fallen ? 'The robot has fallen (the simulator reports its trunk tilted past 45°): Stand up puts it back' : '']
      .filter(Boolean).join(' · ');
    this.banner.dataset.lost = lost.map((s) => s.split(' ')[1]).join(',');
    if (h) {
      this.summary.replaceChildren();
      for (const [ok, name] of [[h.robot, 'robot'], [h.interpreter, 'interpreter'], [h.simulator, 'simulator']]) {
        const dot = document.createElement('span');
        dot.className = ok ? 'ok' : 'bad';
        dot.textContent = name;
        this.summary.appendChild(dot);
      }
      if (h.robot_source) {
        const src = document.createElement('small');
        src.textContent = ` (${h.robot_source})`;
        this.summary.appendChild(src);
      }
    }
  }
}

// The message log: every message the page showed (the editor's refusals, its last_error, what
// the page did), newest first, kept for the session (the last 200), with their time; the line
// in the transport bar shows the latest one only.
export class MessageLog {
  constructor(list, count, { limit = 200 } = {}) {
    this.list = list;
    this.count = count;
    this.limit = limit;
    this.entries = [];
    this.errors = 0;
  }
  add(text, error = false) {
    const d = new Date();
    const entry = { time: d, text, error };
    this.entries.unshift(entry);
    if (error) this.errors += 1;
    if (this.entries.length > this.limit) this.entries.pop();
    const row = document.createElement('div');
    row.className = 'log-row' + (error ? ' error' : '');
    row.dataset.testid = 'log-row';
    const t = document.createElement('time');
    t.textContent = `${two(d.getHours())}:${two(d.getMinutes())}:${two(d.getSeconds())}`;
    const s = document.createElement('span');
    s.textContent = text;
    row.append(t, s);
    this.list.prepend(row);
    while (this.list.children.length > this.limit) this.list.lastChild.remove();
    this.showCount();
  }
  clear() {
    this.entries = [];
    this.errors = 0;
    this.list.replaceChildren();
    this.showCount();
  }
  showCount() {
    this.count.textContent = this.entries.length ? `(${this.entries.length}, ${this.errors} errors)` : '(none)';
    this.count.classList.toggle('has-errors', this.errors > 0);
  }
}
