// Reads the robot description the editor serves (/api/robot/urdf and /api/robot/skin): the same
// files every TbT process reads, so the page draws exactly the robot they simulate and interpret.
// Plain data out (no three.js here), in SI units and radians.

const vec = (s, d = [0, 0, 0]) => {
  if (!s) return d.slice();
  const v = s.trim().split(/\s+/).map(Number);
  return v.length === 3 && v.every(Number.isFinite) ? v : d.slice();
};

function origin(el) {
  const o = el && el.querySelector(':scope > origin');
  return { xyz: vec(o && o.getAttribute('xyz')), rpy: vec(o && o.getAttribute('rpy')) };
}

// Boxes only are drawn (the TbT URDF rule for collision geometry); other shapes are skipped.
function boxes(linkEl, tag, materials) {
  const out = [];
  for (const el of linkEl.querySelectorAll(`:scope > ${tag}`)) {
    const box = el.querySelector('geometry > box');
    if (!box) continue;
    let color = null;
    const m = el.querySelector(':scope > material');
    if (m) {
      const c = m.querySelector('color');
      color = c ? vec(c.getAttribute('rgba'), [0.7, 0.7, 0.7]).slice(0, 3)
                : materials.get(m.getAttribute('name')) || null;
    }
    out.push({ origin: origin(el), size: vec(box.getAttribute('size')), color });
  }
  return out;
}

export function parseUrdf(text) {
  const doc = new DOMParser().parseFromString(text, 'application/xml');
  const err = doc.querySelector('parsererror');
  if (err) throw new Error('robot.urdf: ' + err.textContent.trim().split('\n')[0]);
  const robot = doc.documentElement;
  const materials = new Map();
  for (const m of robot.querySelectorAll(':scope > material')) {
    const c = m.querySelector('color');
    if (c) materials.set(m.getAttribute('name'), vec(c.getAttribute('rgba'), [0.7, 0.7, 0.7]));
  }
  const links = [];
  for (const l of robot.querySelectorAll(':scope > link')) {
    const inertial = l.querySelector(':scope > inertial');
    const mass = inertial ? Number(inertial.querySelector('mass')?.getAttribute('value')) || 0 : 0;
    links.push({
      name: l.getAttribute('name'),
      mass,
      com: inertial ? origin(inertial).xyz : [0, 0, 0],
      visuals: boxes(l, 'visual', materials),
      collisions: boxes(l, 'collision', materials),
    });
  }
  const joints = [];
  for (const j of robot.querySelectorAll(':scope > joint')) {
    const lim = j.querySelector(':scope > limit');
    const num = (a, d) => (lim && lim.hasAttribute(a) ? Number(lim.getAttribute(a)) : d);
    joints.push({
      name: j.getAttribute('name'),
      type: j.getAttribute('type'),
      parent: j.querySelector(':scope > parent').getAttribute('link'),
      child: j.querySelector(':scope > child').getAttribute('link'),
      origin: origin(j),
      axis: vec(j.querySelector(':scope > axis')?.getAttribute('xyz'), [1, 0, 0]),
      lower: num('lower', -Math.PI),
      upper: num('upper', Math.PI),
    });
  }
  const children = new Set(joints.map((j) => j.child));
  const root = links.find((l) => !children.has(l.name));
  // Motor order is URDF file order of the actuated joints (common/robot/README.md).
  const motors = joints.filter((j) => ['revolute', 'continuous', 'prismatic'].includes(j.type));
  return { name: robot.getAttribute('name'), links, joints, motors, root: root && root.name };
}

// skin.csv, format version 1 (common/robot/README.md).
export function parseSkin(text) {
  const rows = text.split('\n').map((l) => l.trim()).filter((l) => l && !l.startsWith('#'));
  if (rows[0] !== 'format,tbt-skin,1') throw new Error('skin.csv: not format version 1');
  const header = rows[1].split(',');
  const col = (n) => header.indexOf(n);
  return rows.slice(2).map((r) => {
    const f = r.split(',');
    const n = (k) => Number(f[col(k)]);
    return {
      id: n('id'), name: f[col('name')], link: f[col('link')],
      centre: [n('cx'), n('cy'), n('cz')], normal: [n('nx'), n('ny'), n('nz')],
      u: [n('ux'), n('uy'), n('uz')], size: [n('su'), n('sv')], fullScale: n('full_scale'),
    };
  });
}

// The limb a joint belongs to, for grouping the sliders: a limb starts where the tree forks
// (or at the root), and is named from its links. Nothing here knows joint names.
export function limbs(robot) {
  const byChild = new Map(robot.joints.map((j) => [j.child, j]));
  const forks = new Map();
  for (const j of robot.joints) forks.set(j.parent, (forks.get(j.parent) || 0) + 1);
  const isStart = (j) => j.parent === robot.root || (forks.get(j.parent) || 0) > 1;
  const start = (j) => { while (!isStart(j)) j = byChild.get(j.parent); return j; };
  const branchLinks = new Map();
  for (const m of robot.motors) {
    const s = start(m).name;
    if (!branchLinks.has(s)) branchLinks.set(s, []);
    branchLinks.get(s).push(m.child);
  }
  const label = (linkNames, joint) => {
    const all = linkNames.join(' ').toLowerCase();
    const side = /(^|\s)(l_|left)/.test(all) ? 'left ' : /(^|\s)(r_|right)/.test(all) ? 'right ' : '';
    if (/head|neck/.test(all)) return 'head';
    if (/waist|torso|chest/.test(all)) return 'waist';
    if (/hip|thigh|knee|shin|ankle|foot|leg/.test(all)) return side + 'leg';
    if (/shoulder|arm|elbow|hand|wrist/.test(all)) return side + 'arm';
    return joint;
  };
  const order = ['head', 'waist', 'left leg', 'right leg', 'left arm', 'right arm'];
  const groups = new Map();
  for (const m of robot.motors) {
    const s = start(m).name;
    const name = label(branchLinks.get(s), s);
    if (!groups.has(name)) groups.set(name, []);
    groups.get(name).push(m.name);
  }
  const rank = (n) => (order.includes(n) ? order.indexOf(n) : order.length);
  return [...groups.entries()].sort((a, b) => rank(a[0]) - rank(b[0]))
    .map(([name, joints]) => ({ name, joints }));
}

// A readable name from a joint's or sensor's code in the description ("m01.neckP" -> "neck
// pitch", "s80.headTopF" -> "head top front"): the code's prefix dropped, camel case split, the
// description's abbreviations spelled out. Unknown words are kept as they are.
const WORDS = {
  l: 'left', r: 'right', y: 'yaw', p: 'pitch', f: 'front', b: 'back', sh: 'shoulder',
  ank: 'ankle', up: 'upper', low: 'lower', in: 'inner', out: 'outer', forearm: 'forearm',
  butt: 'buttock',
};
const JOINT_LAST = { r: 'roll' };   // a trailing R of a joint is its roll axis, not "right"
export function readableName(code, kind = 'joint') {
  const body = String(code).replace(/^[a-z]\d+\./, '');
  const words = body.replace(/([a-z])([A-Z])/g, '$1 $2').replace(/([A-Z])([A-Z][a-z])/g, '$1 $2')
    .split(/[\s_]+/).filter(Boolean);
  return words.map((w, i) => {
    const k = w.toLowerCase();
    if (kind === 'joint' && i === words.length - 1 && i > 0 && JOINT_LAST[k]) return JOINT_LAST[k];
    return WORDS[k] || k;
  }).join(' ');
}

// 4x4 row-major helpers for the zero pose (no three.js here: the page works before it loads).
const mul = (a, b) => {
  const o = new Array(16).fill(0);
  for (let r = 0; r < 4; ++r) for (let c = 0; c < 4; ++c) for (let k = 0; k < 4; ++k) o[r * 4 + c] += a[r * 4 + k] * b[k * 4 + c];
  return o;
};
function frame({ xyz, rpy }) {
  // URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
  const [r, p, y] = rpy, cr = Math.cos(r), sr = Math.sin(r), cp = Math.cos(p), sp = Math.sin(p);
  const cy = Math.cos(y), sy = Math.sin(y);
  return [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, xyz[0],
    sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, xyz[1],
    -sp, cp * sr, cp * cr, xyz[2], 0, 0, 0, 1];
}
// Each link's frame in the root's with every joint at 0: link name -> { point(p), dir(d) }.
export function zeroPose(robot) {
  const T = new Map([[robot.root, [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]]]);
  let grew = true;
  while (grew) {
    grew = false;
    for (const j of robot.joints) {
      if (T.has(j.child) || !T.has(j.parent)) continue;
      T.set(j.child, mul(T.get(j.parent), frame(j.origin)));
      grew = true;
    }
  }
  const out = new Map();
  for (const [name, m] of T) {
    out.set(name, {
      point: (v) => [0, 1, 2].map((r) => m[r * 4] * v[0] + m[r * 4 + 1] * v[1] + m[r * 4 + 2] * v[2] + m[r * 4 + 3]),
      dir: (v) => [0, 1, 2].map((r) => m[r * 4] * v[0] + m[r * 4 + 1] * v[1] + m[r * 4 + 2] * v[2]),
    });
  }
  return out;
}
