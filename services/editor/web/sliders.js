// One slider per joint of the motion, grouped by limb, named readably ("neck pitch", the
// description's code beside it) with the joint's limits at its ends, in degrees; each sets that
// joint of the posture at the playhead (POST /api/joints). Dragging moves by the pointer's
// travel; with Shift held it moves a tenth as far (fine mode). A number box takes exact values: a
// value past a limit is set to the limit and the row says so. While the user holds a slider, the
// editor's state does not move it back.
import { readableName } from './urdf.js';

const DEG = 180 / Math.PI;
const FINE = 0.1;   // Shift: a tenth of the pointer's travel

export class Sliders {
  // onSet(body) sends the values; onNote(text) reports a clamped value (the page's message log).
  constructor(container, { groups, motors, onSet, onNote }) {
    this.container = container;
    this.onSet = onSet;
    this.onNote = onNote || (() => {});
    this.motors = new Map(motors.map((m) => [m.name, m]));
    this.rows = new Map();   // joint name -> { range, number, measured, note }
    this.groups = groups;
    this.joints = [];
    this.held = null;
    this.pending = new Map();
    this.timer = null;
    this.sending = new Set();
  }

  // Rebuilt when the motion's joints change (a motion may drive a subset of the robot's joints).
  setJoints(joints) {
    if (joints.join() === this.joints.join()) return;
    this.joints = joints.slice();
    this.rows.clear();
    this.container.replaceChildren();
    const inMotion = new Set(joints);
    const grouped = new Set();
    const addGroup = (name, names) => {
      const list = names.filter((n) => inMotion.has(n));
      if (!list.length) return;
      const box = document.createElement('details');
      box.open = true;
      box.className = 'limb';
      box.dataset.testid = `limb-${name.replace(/\s+/g, '-')}`;
      const sum = document.createElement('summary');
      sum.textContent = name;
      box.appendChild(sum);
      for (const n of list) { box.appendChild(this.row(n)); grouped.add(n); }
      this.container.appendChild(box);
    };
    for (const g of this.groups) addGroup(g.name, g.joints);
    addGroup('other', joints.filter((n) => !grouped.has(n)));
  }

  row(name) {
    const m = this.motors.get(name);
    const lo = m.lower * DEG, hi = m.upper * DEG;
    const row = document.createElement('div');
    row.className = 'slider-row';
    row.dataset.joint = name;
    const label = document.createElement('label');
    label.className = 'joint-name';
    label.dataset.testid = `name-${name}`;
    label.textContent = readableName(name);
    const code = document.createElement('small');
    code.textContent = name;
    label.appendChild(code);
    label.title = `${name}: ${lo.toFixed(1)}° … ${hi.toFixed(1)}° (Shift+drag: fine)`;
    const min = document.createElement('span');
    min.className = 'limit lo';
    min.dataset.testid = `min-${name}`;
    min.textContent = `${lo.toFixed(0)}°`;
    const range = document.createElement('input');
    // The range's grid counts from its min: a min on the 0.1° grid keeps values like 17.0 exact;
    // what lies past the joint's limit is clamped when sent.
    Object.assign(range, { type: 'range', min: Math.floor(lo * 10) / 10, max: Math.ceil(hi * 10) / 10, step: 0.1, value: 0 });
    range.dataset.testid = `slider-${name}`;
    range.dataset.joint = name;
    const max = document.createElement('span');
    max.className = 'limit hi';
    max.dataset.testid = `max-${name}`;
    max.textContent = `${hi.toFixed(0)}°`;
    const number = document.createElement('input');
    Object.assign(number, { type: 'number', step: 0.5, value: 0 });
    number.dataset.testid = `value-${name}`;
    const measured = document.createElement('span');
    measured.className = 'measured';
    measured.dataset.testid = `measured-${name}`;
    measured.title = 'measured on the robot';
    const note = document.createElement('div');
    note.className = 'slider-note';
    note.dataset.testid = `note-${name}`;
    note.hidden = true;

    const set = (deg) => {
      const v = Math.max(lo, Math.min(hi, deg));
      range.value = v;
      number.value = v.toFixed(1);
      this.queue(name, v);
    };
    // The pointer drags the value by its travel (a click first jumps there, as a plain range
    // does); Shift makes the travel count a tenth.
    let drag = null;
    range.addEventListener('pointerdown', (e) => {
      if (e.button !== 0 || range.disabled) return;
      e.preventDefault();
      range.setPointerCapture(e.pointerId);   // not focused: Home/End stay the timeline's keys
      this.held = name;
      const r = range.getBoundingClientRect();
      const perPx = (Number(range.max) - Number(range.min)) / Math.max(1, r.width - 16);
      drag = { x: e.clientX, perPx };
      if (!e.shiftKey) set(Number(range.min) + (e.clientX - r.left - 8) * perPx);
    });
    range.addEventListener('pointermove', (e) => {
      if (!drag) return;
      const dx = e.clientX - drag.x;
      drag.x = e.clientX;
      row.classList.toggle('fine', e.shiftKey);
      set(Number(range.value) + dx * drag.perPx * (e.shiftKey ? FINE : 1));
    });
    const end = () => { drag = null; this.held = null; row.classList.remove('fine'); };
    range.addEventListener('pointerup', end);
    range.addEventListener('pointercancel', end);
    range.addEventListener('input', () => {   // the keyboard's arrows, or a script
      number.value = Number(range.value).toFixed(1);
      this.queue(name, Number(range.value));
    });
    range.addEventListener('change', () => { this.queue(name, Number(range.value)); });
    number.addEventListener('focus', () => { this.held = name; });
    number.addEventListener('blur', () => { this.held = null; });
    number.addEventListener('change', () => {
      const typed = Number(number.value);
      if (number.value.trim() === '' || !Number.isFinite(typed)) {
        this.note(name, `${readableName(name)}: "${number.value}" is not a number`);
        return;
      }
      const v = Math.max(lo, Math.min(hi, typed));
      if (v !== typed) {
        this.note(name, `${readableName(name)}: ${typed}° is past its limit; set to ${v.toFixed(1)}° (limits ${lo.toFixed(1)}° … ${hi.toFixed(1)}°)`);
      } else this.note(name, '');
      set(v);
    });
    // Two lines: the name and the values, then the slider over the whole width between its limits.
    const head = document.createElement('div');
    head.className = 'slider-head';
    head.append(label, number, measured);
    const line = document.createElement('div');
    line.className = 'slider-line';
    line.append(min, range, max);
    row.append(head, line, note);
    this.rows.set(name, { range, number, measured, note });
    return row;
  }

  // A message under the joint's row (empty: none), also given to the page's message log.
  note(name, text) {
    const r = this.rows.get(name);
    if (!r) return;
    r.note.textContent = text;
    r.note.hidden = !text;
    clearTimeout(r.noteTimer);
    if (text) {
      this.onNote(text);
      r.noteTimer = setTimeout(() => { r.note.hidden = true; }, 15000);
    }
  }

  // Sends at most every 60 ms while dragging, always the latest value.
  queue(name, deg) {
    const m = this.motors.get(name);
    this.pending.set(name, Math.max(m.lower, Math.min(m.upper, deg / DEG)));
    if (!this.timer) this.timer = setTimeout(() => this.flush(), 60);
  }

  async flush() {
    const body = Object.fromEntries(this.pending);
    this.pending.clear();
    this.sending = new Set(Object.keys(body));
    try {
      // The reply is the state after the edit: a state event older than it (computed before the
      // edit, delivered after the reply) must not put the old values back in the boxes.
      const reply = await this.onSet(body);
      if (reply && Number.isFinite(reply.revision)) {
        this.appliedRevision = Math.max(this.appliedRevision ?? -1, reply.revision);
        this.appliedAt = performance.now();
      }
    } finally {
      this.sending = new Set();
      this.timer = null;
      if (this.pending.size) this.timer = setTimeout(() => this.flush(), 60);
    }
  }

  // posture: rad per motion joint (state.posture); measured: rad by joint name; revision: the
  // state's (an older one than the last edit's reply is stale for the values; after 2 s it is
  // taken anyway: a restarted editor counts from 0 again).
  update(posture, measured, enabled, revision) {
    const stale = Number.isFinite(revision) && revision < (this.appliedRevision ?? -1) &&
      performance.now() - this.appliedAt < 2000;
    this.joints.forEach((n, k) => {
      const r = this.rows.get(n);
      if (!r) return;
      r.range.disabled = !enabled;
      r.number.disabled = !enabled;
      if (!stale && n !== this.held && !this.pending.has(n) && !this.sending.has(n) && Number.isFinite(posture[k])) {
        const d = posture[k] * DEG;
        r.range.value = d;
        r.number.value = d.toFixed(1);
      }
      if (measured && Number.isFinite(measured[n])) r.measured.textContent = (measured[n] * DEG).toFixed(1);
    });
  }
}
