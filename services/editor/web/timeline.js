// The timeline: a ruler with time labels, the keyframe marks and the playhead; below it a track
// per limb (click its ▸ to open a track per joint; click a track's name to select the track, for a
// paste into the selected tracks only) with the keyframes that set its joints and the interpolated
// curves, drawn as the editor interpolates them (common/motion: linear, or
// monotone cubic with clamped ends, per joint between the keyframes that set it). Zoom with the
// wheel over the ruler (Ctrl+wheel over the tracks), pan with Shift+wheel; click to seek (drag to
// scrub), click a mark to select it (Shift/Ctrl-click adds to the selection), drag a mark to move
// its keyframe, Shift+drag on the ground to select the keyframes in a span; a click past the motion's end places the insertion point there, and a
// double-click anywhere adds a keyframe at once. SVG, so marks are elements the test can find.
const NS = 'http://www.w3.org/2000/svg';
export const LABEL_W = 150;   // the track names' gutter, left of time 0
const MARGIN = 14;
const RULER_H = 56;
const LIMB_H = 26;
const JOINT_H = 34;
const COLORS = ['#2f6db5', '#d07a00', '#1f7a3a', '#a23ab5', '#c0161b', '#5a6b7d'];
const STEPS = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 30, 60, 120, 300, 600, 1800, 3600, 7200, 21600, 43200];
const MAX_T = 86400;   // the motion's longest keyframe time (common/motion)

function el(tag, attrs, parent) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

// The keyframes that set joint j: times and values, in time order.
export function jointKeys(keyframes, j) {
  const times = [], values = [];
  for (const k of keyframes) {
    if (k.mask && k.mask.length && !k.mask[j]) continue;
    times.push(k.time);
    values.push(k.position[j]);
  }
  return { times, values };
}

// Fritsch–Butland tangent at knot k, 0 at the ends and at local extrema (as common/motion).
function tangent(t, v, k) {
  if (k === 0 || k + 1 === t.length) return 0;
  const h0 = t[k] - t[k - 1], h1 = t[k + 1] - t[k];
  const d0 = (v[k] - v[k - 1]) / h0, d1 = (v[k + 1] - v[k]) / h1;
  if (d0 * d1 <= 0) return 0;
  return (3 * (h0 + h1)) / ((2 * h1 + h0) / d0 + (h1 + 2 * h0) / d1);
}

// The joint's value at t (held before the first and after the last keyframe; 0 when none sets it).
export function valueAt({ times, values }, t, interpolation) {
  if (!times.length) return 0;
  if (t <= times[0]) return values[0];
  if (t >= times[times.length - 1]) return values[values.length - 1];
  let k = 0;
  while (times[k + 1] <= t) ++k;
  const h = times[k + 1] - times[k], s = (t - times[k]) / h;
  if (interpolation !== 'smooth') return values[k] + s * (values[k + 1] - values[k]);
  const m0 = tangent(times, values, k), m1 = tangent(times, values, k + 1);
  const s2 = s * s, s3 = s2 * s;
  return (2 * s3 - 3 * s2 + 1) * values[k] + (s3 - 2 * s2 + s) * h * m0 +
    (-2 * s3 + 3 * s2) * values[k + 1] + (s3 - s2) * h * m1;
}

// A time label at the tick step: "1.5s", "0.25s", "2m", "1h".
function label(t, step) {
  if (step >= 3600) return `${+(t / 3600).toFixed(2)}h`;
  if (step >= 60) return `${+(t / 60).toFixed(2)}m`;
  const digits = step >= 1 ? 0 : step >= 0.1 ? 1 : 2;
  return `${t.toFixed(digits)}s`;
}

export class Timeline {
  // ruler, tracks: the two SVGs; groups: [{name, joints}] (limbs); motors: GET /api/robot's
  // motors; nameOf(joint) the readable name.
  constructor(ruler, tracks, { groups, motors, nameOf, onSeek, onMove, onSelect, onAddAt, onInsertPoint, onTrackSelect }) {
    this.svg = ruler;
    this.tracks = tracks;
    this.groups = groups;
    this.motors = new Map(motors.map((m) => [m.name, m]));
    this.nameOf = nameOf || ((n) => n);
    Object.assign(this, { onSeek, onMove, onSelect, onAddAt, onInsertPoint, onTrackSelect });
    this.duration = 0;
    this.playhead = 0;
    this.keyframes = [];
    this.joints = [];
    this.interpolation = 'linear';
    this.sel = new Set();
    this.primary = null;
    this.expanded = new Set();
    this.trackSel = new Set();   // selected tracks, by row: 'limb:left arm', 'joint:m16.lShP'
    this.insertAt = null;        // the insertion point past the end, if one was clicked
    this.view = { t0: 0, span: 2, user: false };
    this.drag = null;
    for (const svg of [ruler, tracks]) {
      svg.addEventListener('pointerdown', (e) => this.down(e, svg));
      svg.addEventListener('pointermove', (e) => this.move(e));
      svg.addEventListener('pointerup', (e) => this.up(e));
      svg.addEventListener('pointercancel', () => { this.drag = null; this.draw(); });
      svg.addEventListener('wheel', (e) => this.wheel(e, svg === ruler), { passive: false });
    }
    new ResizeObserver(() => this.draw()).observe(ruler);
  }

  // ---- the view: which span of time is drawn ----

  fitSpan() { return Math.max(2, this.duration * 1.15 + 0.5); }
  width() { return this.svg.clientWidth || 800; }
  laneW() { return Math.max(50, this.width() - LABEL_W - MARGIN); }
  x(t) { return LABEL_W + ((t - this.view.t0) / this.view.span) * this.laneW(); }
  timeAtX(x) { return this.view.t0 + ((x - LABEL_W) / this.laneW()) * this.view.span; }
  // The time under a client x, on a grid a tenth of the tick step (10 ms at the finest).
  t(clientX, snap = true) {
    const r = this.svg.getBoundingClientRect();
    const t = Math.min(MAX_T, Math.max(0, this.timeAtX(clientX - r.left)));
    if (!snap) return t;
    const g = Math.max(0.01, this.tickStep() / 10);
    return Math.round(Math.round(t / g) * g * 100) / 100;
  }
  tickStep() {
    const minPx = 64, perS = this.laneW() / this.view.span;
    return STEPS.find((s) => s * perS >= minPx) || STEPS[STEPS.length - 1];
  }
  clampView() {
    this.view.span = Math.min(MAX_T, Math.max(0.2, this.view.span));
    this.view.t0 = Math.min(MAX_T - this.view.span, Math.max(0, this.view.t0));
  }
  zoom(factor, aroundT) {
    const at = aroundT === undefined ? this.view.t0 + this.view.span / 2 : aroundT;
    const frac = (at - this.view.t0) / this.view.span;
    this.view.span *= factor;
    this.view.t0 = at - frac * this.view.span;
    this.view.user = true;
    this.clampView();
    this.draw();
  }
  pan(dt) {
    this.view.t0 += dt;
    this.view.user = true;
    this.clampView();
    this.draw();
  }
  fit() {
    this.view = { t0: 0, span: this.fitSpan(), user: false };
    this.draw();
  }
  // Keeps time t in view (stepping the playhead with the keys).
  reveal(t) {
    const { t0, span } = this.view;
    if (t >= t0 && t <= t0 + span) return;
    this.view.t0 = t - span * (t < t0 ? 0.1 : 0.9);
    this.view.user = true;
    this.clampView();
    this.draw();
  }

  // Screen position of an instant, and the height of the marks' centres, for the test.
  clientX(t) { return this.svg.getBoundingClientRect().left + this.x(t); }
  markY() { return this.svg.getBoundingClientRect().top + 28; }
  // What is drawn, for the test.
  info() {
    const labels = [...this.svg.querySelectorAll('.tl-label')].map((l) => l.textContent).filter(Boolean);
    const rows = [...this.tracks.querySelectorAll('[data-row]')].map((r) => r.dataset.row);
    const curves = [...this.tracks.querySelectorAll('path.tl-curve')].map((p) => ({ joint: p.dataset.joint, d: p.getAttribute('d') }));
    return { t0: this.view.t0, span: this.view.span, labels, rows, curves, selected: this.selectedList(),
      insertAt: this.insertAt, expanded: [...this.expanded], tracks: this.selectedTracks(),
      trackJoints: [...this.trackJoints()] };
  }

  // ---- data ----

  update({ duration, playhead, motion }) {
    let full = false;
    if (duration !== undefined && duration !== this.duration) { this.duration = duration; full = true; }
    if (motion) {
      this.keyframes = motion.keyframes;
      this.joints = motion.joints;
      this.interpolation = motion.interpolation || 'linear';
      for (const i of [...this.sel]) if (i >= this.keyframes.length) this.sel.delete(i);
      if (this.primary !== null && this.primary >= this.keyframes.length) this.primary = null;
      if (this.insertAt !== null && this.insertAt <= this.duration + 1e-9) this.setInsertAt(null);
      this.onSelect && this.onSelect(this.selectedList());
      full = true;
    }
    if (full && !this.view.user) this.view.span = this.fitSpan();
    if (playhead !== undefined) this.playhead = playhead;
    if (this.drag && this.drag.kind === 'mark') return;
    if (full) this.draw(); else this.drawPlayhead();
  }

  get selected() { return this.primary; }
  selectedList() { return [...this.sel].sort((a, b) => a - b); }
  select(i, additive = false) {
    if (!additive) this.sel.clear();
    if (i !== null && i !== undefined) {
      if (additive && this.sel.has(i)) { this.sel.delete(i); if (this.primary === i) this.primary = null; } else { this.sel.add(i); this.primary = i; }
    } else if (!additive) this.primary = null;
    this.onSelect && this.onSelect(this.selectedList());
    this.draw();
  }
  selectAll() {
    this.keyframes.forEach((_, i) => this.sel.add(i));
    this.primary = this.keyframes.length ? this.keyframes.length - 1 : null;
    this.onSelect && this.onSelect(this.selectedList());
    this.draw();
  }
  setInsertAt(t) {
    this.insertAt = t;
    this.onInsertPoint && this.onInsertPoint(t);
    this.draw();
  }
  // ---- the selected tracks: the joints a paste into the selected tracks writes ----

  selectedTracks() { return this.rows().map((r) => `${r.kind}:${r.name}`).filter((k) => this.trackSel.has(k)); }
  // The motion's joints of the selected tracks (a limb's: all of its joints).
  trackJoints() {
    const joints = new Set();
    for (const r of this.rows()) if (this.trackSel.has(`${r.kind}:${r.name}`)) r.joints.forEach((j) => joints.add(j));
    return joints;
  }
  // A click on a track's name selects it alone (again: none); with Ctrl/Shift it is added or
  // taken out.
  selectTrack(key, additive) {
    if (additive) {
      if (this.trackSel.has(key)) this.trackSel.delete(key); else this.trackSel.add(key);
    } else if (this.trackSel.size === 1 && this.trackSel.has(key)) {
      this.trackSel.clear();
    } else {
      this.trackSel = new Set([key]);
    }
    this.onTrackSelect && this.onTrackSelect(this.selectedTracks());
    this.draw();
  }
  clearTracks() {
    if (!this.trackSel.size) return;
    this.trackSel.clear();
    this.onTrackSelect && this.onTrackSelect([]);
    this.draw();
  }

  toggle(limb) {
    if (this.expanded.has(limb)) this.expanded.delete(limb); else this.expanded.add(limb);
    this.draw();
  }

  // ---- pointer ----

  down(e, svg) {
    if (e.button !== 0) return;
    const expand = e.target.closest('[data-expand]');
    if (expand) { this.toggle(expand.dataset.expand); return; }
    const track = e.target.closest('[data-track]');
    if (track) { this.selectTrack(track.dataset.track, e.shiftKey || e.ctrlKey || e.metaKey); return; }
    const add = e.target.closest('[data-action="add"]');
    if (add) { this.onAddAt(this.insertAt); return; }
    const r = svg.getBoundingClientRect();
    if (e.clientX - r.left < LABEL_W) return;   // the gutter of names
    const mark = e.target.closest('[data-index]');
    svg.setPointerCapture(e.pointerId);
    if (mark) {
      const i = Number(mark.dataset.index);
      const additive = e.shiftKey || e.ctrlKey || e.metaKey;
      if (additive) this.select(i, true);
      else if (!this.sel.has(i)) this.select(i);
      else { this.primary = i; this.draw(); }
      this.drag = { kind: 'mark', index: i, x0: e.clientX, t: this.keyframes[i].time, svg };
    } else {
      // A second press at the same place soon after: a double-click, which adds a keyframe. Told
      // here, not by dblclick: each press redraws, and the element under the first is gone.
      const now = performance.now(), last = this.lastDown;
      this.lastDown = { at: now, x: e.clientX };
      if (last && now - last.at < 450 && Math.abs(e.clientX - last.x) < 6) {
        this.lastDown = null;
        this.onAddAt(this.t(e.clientX));
        return;
      }
      if (e.shiftKey) {   // Shift+drag on the ground: select the keyframes in a span of time
        const t = this.t(e.clientX, false);
        this.drag = { kind: 'band', svg, x0: e.clientX, from: t, to: t };
        return;
      }
      if (!(e.ctrlKey || e.metaKey) && this.sel.size) this.select(null);
      this.drag = { kind: 'seek', svg };
      this.seekTo(this.t(e.clientX));
    }
  }

  seekTo(t) {
    // Past the end there is nothing to seek to: the click marks where a keyframe would go.
    if (t > this.duration + 1e-9) this.setInsertAt(t);
    else if (this.insertAt !== null) this.setInsertAt(null);
    this.onSeek(Math.min(t, this.duration));
  }

  move(e) {
    if (!this.drag) {
      // What is under the pointer, as the tooltip of the SVG's box (SVG elements have none).
      const mark = e.target.closest && e.target.closest('[data-index]');
      const row = e.target.closest && e.target.closest('[data-row]');
      const k = mark && this.keyframes[mark.dataset.index];
      e.currentTarget.parentElement.title = k ? `keyframe ${mark.dataset.index} at ${k.time.toFixed(2)} s` : (row && row.dataset.title) || '';
      return;
    }
    if (this.drag.kind === 'band') {
      this.drag.to = this.t(e.clientX, false);
      this.drag.moved = this.drag.moved || Math.abs(e.clientX - this.drag.x0) >= 4;
      this.draw();
      return;
    }
    if (this.drag.kind === 'mark') {
      if (!this.drag.moved && Math.abs(e.clientX - this.drag.x0) < 4) return;  // a click, not a drag
      this.drag.moved = true;
      this.drag.t = this.t(e.clientX);
      this.draw();
    } else {
      this.seekTo(this.t(e.clientX));
    }
  }

  up() {
    const d = this.drag;
    this.drag = null;
    if (d && d.kind === 'band') {
      if (!d.moved) { this.seekTo(this.t(d.x0)); return; }   // a Shift+click: a seek
      const [a, b] = [Math.min(d.from, d.to), Math.max(d.from, d.to)];
      this.keyframes.forEach((k, i) => { if (k.time >= a && k.time <= b) { this.sel.add(i); this.primary = i; } });
      this.onSelect && this.onSelect(this.selectedList());
    }
    if (d && d.kind === 'mark') {
      if (d.moved) this.onMove(this.sel.has(d.index) ? this.selectedList() : [d.index], d.t - this.keyframes[d.index].time);
      else this.onSeek(this.keyframes[d.index].time);
    }
    this.draw();
  }

  wheel(e, onRuler) {
    const r = this.svg.getBoundingClientRect();
    if (e.shiftKey || Math.abs(e.deltaX) > Math.abs(e.deltaY)) {
      e.preventDefault();
      this.pan(((e.shiftKey ? e.deltaY : 0) + e.deltaX) / this.laneW() * this.view.span);
    } else if (onRuler || e.ctrlKey) {
      e.preventDefault();
      this.zoom(Math.exp(e.deltaY * 0.0015), this.timeAtX(e.clientX - r.left));
    }
  }

  // ---- drawing ----

  // Where keyframe i is drawn (while dragged: where the pointer has it).
  drawnTime(i) {
    const d = this.drag;
    if (d && d.kind === 'mark' && d.moved && (i === d.index || (this.sel.has(d.index) && this.sel.has(i)))) {
      return this.keyframes[i].time + (d.t - this.keyframes[d.index].time);
    }
    return this.keyframes[i].time;
  }

  draw() {
    this.drawRuler();
    this.drawTracks();
    this.drawPlayhead();
  }

  drawRuler() {
    const svg = this.svg, w = this.width(), h = RULER_H;
    svg.replaceChildren();
    svg.setAttribute('height', h);
    el('rect', { x: 0, y: 0, width: w, height: h, class: 'tl-bg' }, svg);
    const clip = el('clipPath', { id: 'tl-ruler-clip' }, el('defs', {}, svg));
    el('rect', { x: LABEL_W - 14, y: 0, width: w - LABEL_W + 14, height: h }, clip);
    const g = el('g', { 'clip-path': 'url(#tl-ruler-clip)' }, svg);
    const x0 = this.x(0);
    el('rect', { x: x0, y: 18, width: Math.max(0, this.x(this.duration) - x0), height: 20, class: 'tl-motion' }, g);
    el('rect', { x: this.x(this.duration), y: 18, width: Math.max(0, w - this.x(this.duration)), height: 20, class: 'tl-past-end' }, g);
    const step = this.tickStep();
    const first = Math.ceil(this.view.t0 / step) * step;
    for (let t = first; t <= this.view.t0 + this.view.span + 1e-9; t += step) {
      const tt = Math.round(t / step) * step;
      el('line', { x1: this.x(tt), x2: this.x(tt), y1: 38, y2: 44, class: 'tl-tick' }, g);
      const l = el('text', { x: this.x(tt), y: 54, class: 'tl-label' }, g);
      l.textContent = label(tt, step);
    }
    const name = el('text', { x: 8, y: 32, class: 'tl-gutter' }, svg);
    name.textContent = 'keyframes';
    const hint = el('text', { x: 8, y: 50, class: 'tl-hint' }, svg);
    hint.textContent = `${this.keyframes.length} · ${this.interpolation}`;
    this.keyframes.forEach((k, i) => {
      const t = this.drawnTime(i), x = this.x(t);
      if (this.sel.has(i)) el('rect', { x: x - 9, y: 15, width: 18, height: 26, class: 'tl-sel-band' }, g);
      el('polygon', {
        points: `${x},18 ${x + 7},28 ${x},38 ${x - 7},28`,
        class: 'tl-key' + (this.sel.has(i) ? ' selected' : ''),
        'data-index': i, 'data-testid': `keyframe-${i}`, 'data-time': k.time,
      }, g);
    });
    this.drawBand(g, 0, h);
    if (this.insertAt !== null) {
      const x = this.x(this.insertAt);
      el('line', { x1: x, x2: x, y1: 14, y2: 46, class: 'tl-insert' }, g);
      const b = el('g', { 'data-action': 'add', 'data-testid': 'timeline-add-here', class: 'tl-add' }, g);
      el('rect', { x: x - 48, y: 1, width: 96, height: 14, rx: 3 }, b);
      const t = el('text', { x, y: 11 }, b);
      t.textContent = `+ key at ${this.insertAt.toFixed(2)} s`;
    }
    this.playheadEls = [el('line', { y1: 4, y2: 46, class: 'tl-playhead', 'data-testid': 'playhead-mark' }, g),
      el('polygon', { class: 'tl-playhead-cap' }, g)];
  }

  // The rows: a track per limb, and per joint for an opened limb.
  rows() {
    const inMotion = new Set(this.joints);
    const rows = [];
    const grouped = new Set();
    const groups = this.groups.map((g) => ({ name: g.name, joints: g.joints.filter((j) => inMotion.has(j)) }));
    groups.push({ name: 'other', joints: this.joints.filter((j) => !this.groups.some((g) => g.joints.includes(j))) });
    for (const g of groups) {
      if (!g.joints.length) continue;
      rows.push({ kind: 'limb', name: g.name, joints: g.joints, h: LIMB_H });
      g.joints.forEach((j) => grouped.add(j));
      if (this.expanded.has(g.name)) for (const j of g.joints) rows.push({ kind: 'joint', name: j, joints: [j], h: JOINT_H });
    }
    return rows;
  }

  drawTracks() {
    const svg = this.tracks, w = this.width();
    const rows = this.rows();
    const H = rows.reduce((a, r) => a + r.h, 0);
    svg.replaceChildren();
    svg.setAttribute('height', Math.max(H, 1));
    svg.setAttribute('width', w);
    const clip = el('clipPath', { id: 'tl-lanes-clip' }, el('defs', {}, svg));
    el('rect', { x: LABEL_W - 8, y: 0, width: w - LABEL_W + 8, height: H }, clip);
    const back = el('g', {}, svg);
    const lanes = el('g', { 'clip-path': 'url(#tl-lanes-clip)' }, svg);
    const x0 = this.x(0), xEnd = this.x(this.duration);
    const tMin = this.view.t0, tMax = this.view.t0 + this.view.span;
    const index = new Map(this.joints.map((j, k) => [j, k]));
    let y = 0;
    let limbSelected = false;   // the joint rows of a selected limb are in the selection too
    rows.forEach((row, r) => {
      const key = `${row.kind}:${row.name}`, id = row.name.replace(/\s+/g, '-');
      if (row.kind === 'limb') limbSelected = this.trackSel.has(key);
      const sel = this.trackSel.has(key) ? ' selected' : (row.kind === 'joint' && limbSelected ? ' in-selected' : '');
      const g = el('g', { 'data-row': key, 'data-testid': `track-${row.kind}-${id}` }, back);
      el('rect', { x: 0, y, width: w, height: row.h, class: `tl-row ${row.kind} ${r % 2 ? 'odd' : ''}${sel}` }, g);
      if (sel) el('rect', { x: 0, y, width: 3, height: row.h, class: 'tl-row-mark' }, g);
      const pick = 'click: select this track (Ctrl/Shift+click: add or remove) — Shift+Ctrl+V pastes into the selected tracks only';
      if (row.kind === 'limb') {
        // The ▸ opens the limb into a track per joint; the name selects the track.
        const toggle = el('g', { class: 'tl-toggle', 'data-expand': row.name, 'data-testid': `track-toggle-${id}` }, g);
        el('rect', { x: 0, y, width: 18, height: row.h, class: 'tl-hit' }, toggle);
        el('text', { x: 6, y: y + row.h / 2 + 4, class: 'tl-limb' }, toggle).textContent = this.expanded.has(row.name) ? '▾' : '▸';
        const t = el('text', { x: 18, y: y + row.h / 2 + 4, class: `tl-limb tl-name${sel}`, 'data-track': key,
          'data-testid': `track-name-${id}` }, g);
        t.textContent = row.name;
        g.dataset.title = `${row.name}: ${row.joints.length} joint${row.joints.length > 1 ? 's' : ''} · ▸ opens a track per joint · ${pick}`;
      } else {
        const t = el('text', { x: 24, y: y + row.h / 2 + 4, class: `tl-joint tl-name${sel}`, 'data-track': key,
          'data-testid': `track-name-${id}` }, g);
        t.textContent = this.nameOf(row.name);
        const m = this.motors.get(row.name);
        g.dataset.title = `${row.name}: ${(m.lower * 180 / Math.PI).toFixed(0)}° … ${(m.upper * 180 / Math.PI).toFixed(0)}° · ${pick}`;
      }
      el('rect', { x: x0, y: y + 1, width: Math.max(0, xEnd - x0), height: row.h - 2, class: 'tl-lane' }, lanes);
      // Each joint's curve, scaled to its limits within the row.
      row.joints.forEach((j, n) => {
        const k = index.get(j), m = this.motors.get(j);
        if (k === undefined || !m) return;
        const keys = jointKeys(this.keyframes.map((f, i) => ({ ...f, time: this.drawnTime(i) }))
          .sort((a, b) => a.time - b.time), k);
        const Y = (v) => y + row.h - 3 - ((v - m.lower) / ((m.upper - m.lower) || 1)) * (row.h - 6);
        const pts = [];
        const push = (t) => pts.push(`${this.x(t).toFixed(1)},${Y(valueAt(keys, t, this.interpolation)).toFixed(1)}`);
        push(tMin);
        if (this.interpolation === 'smooth') {
          const dt = this.view.span / (this.laneW() / 3);
          for (let t = tMin; t <= tMax; t += dt) push(t);
        }
        for (const t of keys.times) if (t > tMin && t < tMax) push(t);
        push(tMax);
        if (this.interpolation === 'smooth') pts.sort((a, b) => parseFloat(a) - parseFloat(b));
        const color = COLORS[n % COLORS.length];
        el('path', { d: `M${pts.join(' L')}`, class: 'tl-curve', stroke: color, 'data-joint': j }, lanes);
        if (row.kind === 'joint' && m.lower < 0 && m.upper > 0) {
          el('line', { x1: LABEL_W, x2: w, y1: Y(0), y2: Y(0), class: 'tl-zero' }, lanes);
        }
      });
      // The keyframes that set this row's joints.
      const cols = row.joints.map((j) => index.get(j)).filter((k) => k !== undefined);
      this.keyframes.forEach((f, i) => {
        if (f.mask && f.mask.length && !cols.some((k) => f.mask[k])) return;
        const x = this.x(this.drawnTime(i));
        const value = row.kind === 'joint' ? f.position[cols[0]] : null;
        const m = row.kind === 'joint' ? this.motors.get(row.name) : null;
        const cy = m ? y + row.h - 3 - ((value - m.lower) / ((m.upper - m.lower) || 1)) * (row.h - 6) : y + row.h / 2;
        el('circle', { cx: x, cy, r: 4, class: 'tl-dot' + (this.sel.has(i) ? ' selected' : ''), 'data-index': i }, lanes);
      });
      y += row.h;
    });
    if (this.insertAt !== null) {
      const x = this.x(this.insertAt);
      el('line', { x1: x, x2: x, y1: 0, y2: H, class: 'tl-insert' }, lanes);
    }
    this.drawBand(lanes, 0, H);
    this.trackPlayhead = el('line', { y1: 0, y2: H, class: 'tl-playhead' }, lanes);
  }

  // The span being selected with Shift+drag.
  drawBand(parent, y, h) {
    const d = this.drag;
    if (!d || d.kind !== 'band' || !d.moved) return;
    const x0 = this.x(Math.min(d.from, d.to)), x1 = this.x(Math.max(d.from, d.to));
    el('rect', { x: x0, y, width: x1 - x0, height: h, class: 'tl-band' }, parent);
  }

  drawPlayhead() {
    if (!this.playheadEls) return;
    const px = this.x(this.playhead);
    const [line, cap] = this.playheadEls;
    line.setAttribute('x1', px);
    line.setAttribute('x2', px);
    cap.setAttribute('points', `${px - 5},2 ${px + 5},2 ${px},9`);
    if (this.trackPlayhead) { this.trackPlayhead.setAttribute('x1', px); this.trackPlayhead.setAttribute('x2', px); }
  }
}
