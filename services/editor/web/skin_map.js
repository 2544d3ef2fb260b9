// The skin as a 2-D map beside the 3D view: every patch at once, the body unfolded like a box
// net (the robot's right side, front, left side and back in a row, the top above the front, the
// underside with the soles below it), so patches that the 3D view hides (soles, back) are seen
// too. Each patch is drawn where the robot's zero pose puts it, coloured like the 3D view, with
// its name and pressure on hover. Plain SVG: it works before three.js has loaded.
import { zeroPose, readableName } from './urdf.js';

const NS = 'http://www.w3.org/2000/svg';
const SKIN = [0.35, 0.55, 0.8];
const RED = [1, 0.05, 0.05];
export const PRESSED = 0.25;   // drawn (and reported) as red from this fraction of full scale
export const FULL_RED = 0.4;   // fully red from here; below, blended from the skin colour

// The colour of a pressure (fraction of full scale), the same in the 3D view and the map.
export function pressureColor(p) {
  const s = Math.min(1, Math.max(0, p) / FULL_RED);
  return SKIN.map((c, i) => c + (RED[i] - c) * s);
}
const css = (rgb) => `rgb(${rgb.map((c) => Math.round(c * 255)).join(',')})`;

function el(tag, attrs, parent) {
  const e = document.createElementNS(NS, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  if (parent) parent.appendChild(e);
  return e;
}

// The views of the net: which way the patch's outward normal points (in the root frame at the
// zero pose, x forward, z up), and the view's screen axes (right, up) as seen from outside.
const VIEWS = [
  { name: 'front', normal: [1, 0, 0], right: [0, 1, 0], up: [0, 0, 1] },
  { name: 'back', normal: [-1, 0, 0], right: [0, -1, 0], up: [0, 0, 1] },
  { name: 'left side', normal: [0, 1, 0], right: [-1, 0, 0], up: [0, 0, 1] },
  { name: 'right side', normal: [0, -1, 0], right: [1, 0, 0], up: [0, 0, 1] },
  { name: 'top', normal: [0, 0, 1], right: [0, 1, 0], up: [-1, 0, 0] },
  { name: 'underside', normal: [0, 0, -1], right: [0, 1, 0], up: [1, 0, 0] },
];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const norm = (a) => { const n = Math.hypot(...a) || 1; return a.map((x) => x / n); };

export class SkinMap {
  // sensors: parseSkin's list; info: GET /api/robot's sensors (full_scale, names);
  // onHover(text or ''): what the pointer is over.
  constructor(svg, scale, robot, sensors, { onHover } = {}) {
    this.svg = svg;
    this.sensors = sensors;
    this.onHover = onHover;
    this.pressure = new Float32Array(sensors.length);
    this.cells = [];
    this.highlighted = null;
    this.build(robot);
    this.buildScale(scale);
  }

  build(robot) {
    const pose = zeroPose(robot);
    const placed = VIEWS.map(() => []);
    for (const s of this.sensors) {
      const f = pose.get(s.link);
      if (!f) continue;
      const n = norm(f.dir(s.normal)), u = norm(f.dir(s.u)), v = cross(n, u);
      const c = f.point(s.centre);
      let best = 0;
      VIEWS.forEach((w, i) => { if (dot(n, w.normal) > dot(n, VIEWS[best].normal)) best = i; });
      const w = VIEWS[best];
      const corners = [[-1, -1], [1, -1], [1, 1], [-1, 1]].map(([a, b]) => {
        const p = [0, 1, 2].map((k) => c[k] + a * u[k] * s.size[0] / 2 + b * v[k] * s.size[1] / 2);
        return [dot(p, w.right), -dot(p, w.up)];   // SVG y grows downwards
      });
      placed[best].push({ sensor: s, corners });
    }
    // Each view's extent, then the net: [right side][front][left side][back], top above the
    // front, underside below it.
    const box = placed.map((list) => {
      const xs = list.flatMap((p) => p.corners.map((q) => q[0])), ys = list.flatMap((p) => p.corners.map((q) => q[1]));
      return xs.length ? { x0: Math.min(...xs), x1: Math.max(...xs), y0: Math.min(...ys), y1: Math.max(...ys) }
        : { x0: 0, x1: 0, y0: 0, y1: 0 };
    });
    const GAP = 0.03, LABEL = 0.03;
    const width = (i) => box[i].x1 - box[i].x0, height = (i) => box[i].y1 - box[i].y0;
    const [F, B, L, R, T, U] = [0, 1, 2, 3, 4, 5];
    const rowTop = height(T) + LABEL + GAP + LABEL;
    const offset = new Map();   // view -> [dx, dy] added to its local coordinates
    let x = 0;
    for (const i of [R, F, L, B]) {
      offset.set(i, [x - box[i].x0, rowTop - box[i].y0]);
      x += width(i) + GAP;
    }
    const fx = offset.get(F)[0] + box[F].x0 + width(F) / 2;
    offset.set(T, [fx - width(T) / 2 - box[T].x0, LABEL - box[T].y0]);
    const rowBottom = rowTop + Math.max(...[R, F, L, B].map(height)) + GAP + LABEL;
    offset.set(U, [fx - width(U) / 2 - box[U].x0, rowBottom - box[U].y0]);
    const W = x - GAP, H = rowBottom + height(U) + 0.005;
    this.svg.setAttribute('viewBox', `-0.005 0 ${W + 0.01} ${H}`);
    this.svg.replaceChildren();
    VIEWS.forEach((w, i) => {
      if (!placed[i].length) return;
      const [dx, dy] = offset.get(i);
      const label = el('text', { x: box[i].x0 + dx + width(i) / 2, y: box[i].y0 + dy - 0.008, class: 'skin-label' }, this.svg);
      label.textContent = w.name;
      for (const p of placed[i]) {
        const poly = el('polygon', {
          points: p.corners.map(([a, b]) => `${(a + dx).toFixed(4)},${(b + dy).toFixed(4)}`).join(' '),
          class: 'skin-cell', fill: css(pressureColor(0)), 'data-sensor': p.sensor.id,
          'data-testid': `skin-cell-${p.sensor.id}`, 'data-view': w.name,
        }, this.svg);
        this.cells[p.sensor.id] = poly;
      }
    });
    this.svg.addEventListener('pointermove', (e) => {
      const id = e.target.dataset && e.target.dataset.sensor;
      this.onHover && this.onHover(id === undefined ? null : Number(id));
    });
    this.svg.addEventListener('pointerleave', () => this.onHover && this.onHover(null));
  }

  // The colour scale: the fraction of full scale, as drawn, with the value that turns red.
  buildScale(scale) {
    if (!scale) return;
    scale.replaceChildren();
    scale.setAttribute('viewBox', '0 0 200 26');
    const grad = el('linearGradient', { id: 'skin-gradient', x1: 0, x2: 1, y1: 0, y2: 0 }, el('defs', {}, scale));
    for (let k = 0; k <= 10; ++k) {
      const p = k / 10;
      el('stop', { offset: p, 'stop-color': css(pressureColor(p)) }, grad);
    }
    const X = (p) => 8 + p * 184;
    el('rect', { x: X(0), y: 2, width: X(1) - X(0), height: 10, fill: 'url(#skin-gradient)', stroke: '#778', 'stroke-width': 0.5 }, scale);
    for (const p of [0, PRESSED, 0.5, 0.75, 1]) {
      el('line', { x1: X(p), x2: X(p), y1: 12, y2: 15, stroke: '#556' }, scale);
      const t = el('text', { x: X(p), y: 24, class: 'scale-label' + (p === PRESSED ? ' scale-pressed' : '') }, scale);
      t.textContent = p === PRESSED ? `${p} pressed` : String(p);
    }
  }

  setPressure(pressure) {
    for (let id = 0; id < this.cells.length && id < pressure.length; ++id) {
      const p = Math.max(0, Math.min(1, pressure[id] || 0));
      const was = this.pressure[id];
      this.pressure[id] = p;
      // Redrawn when the colour moves by a step (the skin's noise alone does not repaint it).
      if (this.cells[id] && Math.round(p * 200) !== Math.round(was * 200)) this.cells[id].setAttribute('fill', css(pressureColor(p)));
    }
  }

  highlight(id) {
    if (this.highlighted !== null && this.cells[this.highlighted]) this.cells[this.highlighted].classList.remove('pressing');
    this.highlighted = id;
    if (id !== null && this.cells[id]) this.cells[id].classList.add('pressing');
  }

  // For the test: each cell's view and colour.
  info() {
    return this.cells.map((c, id) => c && { id, view: c.dataset.view, fill: c.getAttribute('fill'), pressure: this.pressure[id] });
  }
}

// "s80.headTopF (head top front, head): 0.52 of full scale, 5.2 N" for a sensor and pressure.
export function sensorText(s, p) {
  const name = readableName(s.name, 'sensor');
  return `${s.name} (${name}, ${s.link}): ${p.toFixed(2)} of full scale, ${(p * s.full_scale).toFixed(1)} N`;
}
