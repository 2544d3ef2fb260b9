// The robot in 3D: one three.js object per URDF link, posed from the measured joint angles, the
// skin patches on their links coloured by pressure, the centre of mass projected on the floor, and
// the interpreter's CoG estimate on the floor under it (support polygon, CoG, velocity, capture
// point).
// Frames are the URDF's (z up, metres); the camera's up is z so no axis swapping is needed.
// three.js as bundled by `npm ci` from three_parts.js (only the parts used here).
import * as THREE from './vendor/three.js';
import { pressureColor, PRESSED } from './skin_map.js';

const BODY = new THREE.Color(0.8, 0.8, 0.8);
const HOME = { position: [0.9, 0.5, 0.7], target: [0, 0, 0.24] };   // above the head: its top is touchable

// The CoG estimate's drawing (rt/tbt/cog_state through the editor's `cog` event).
export const COG_COLORS = { balanced: 0x1f9d45, off_balance: 0xe69a00, falling: 0xd0191f, unknown: 0x7a8594 };
const COG_ARROW_SCALE = 0.3;   // m of arrow per m/s of horizontal velocity
const COG_ARROW_MAX = 0.3;     // m: the longest arrow (1 m/s); the readout says the speed
const COG_ARROW_MIN = 0.004;   // m: shorter (13 mm/s) is standing still: no arrow
const SUPPORT_MAX = 64;        // CogState_.support holds at most this many points
const SUPPORT_BAND = 0.005;    // m: the estimator's band (corners this close to the lowest carry)

const v3 = (a) => new THREE.Vector3(a[0], a[1], a[2]);
const rpyQuat = (rpy) => new THREE.Quaternion().setFromEuler(new THREE.Euler(rpy[0], rpy[1], rpy[2], 'ZYX'));

// Whether WebGL is drawn by the CPU (SwiftShader, llvmpipe: no GPU, or a headless browser):
// multisampling there costs more than the whole scene, so it is left off.
function softwareGl() {
  const gl = document.createElement('canvas').getContext('webgl2');
  const ext = gl && gl.getExtension('WEBGL_debug_renderer_info');
  const name = ext ? String(gl.getParameter(ext.UNMASKED_RENDERER_WEBGL)) : '';
  gl && gl.getExtension('WEBGL_lose_context')?.loseContext();
  return /swiftshader|llvmpipe|softpipe|software/i.test(name);
}

export class RobotView {
  constructor(container, robot, sensors) {
    this.container = container;
    this.robot = robot;
    this.sensors = sensors;
    this.links = new Map();          // name -> Object3D in the link frame
    this.jointObjs = new Map();      // motor name -> { joint, obj } (obj = child link frame)
    this.angles = new Map();         // motor name -> drawn angle (rad)
    this.patches = [];               // sensor id -> Mesh
    this.pressure = new Float32Array(sensors.length);
    this.lastRed = new Map();        // sensor id -> performance.now() when last drawn red
    this.pickable = [];
    this.stance = null;
    this.basePose = null;            // the editor's base pose ({position, orientation}), if any
    this.dirty = true;

    this.renderer = new THREE.WebGLRenderer({ antialias: !softwareGl(), preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(Math.min(window.devicePixelRatio || 1, 2));
    container.appendChild(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(0.95, 0.96, 0.98);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.01, 20);
    this.camera.up.set(0, 0, 1);
    this.camera.position.set(...HOME.position);
    this.controls = new THREE.OrbitControls(this.camera, this.renderer.domElement);
    this.controls.target.set(...HOME.target);
    this.controls.addEventListener('change', () => { this.dirty = true; });
    this.controls.update();

    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x667788, 1.6));
    const sun = new THREE.DirectionalLight(0xffffff, 1.4);
    sun.position.set(1, 0.6, 2);
    const fill = new THREE.DirectionalLight(0xffffff, 0.7);   // so no face turns black when orbiting
    fill.position.set(-1, -0.8, 0.8);
    this.scene.add(sun, fill);
    const grid = new THREE.GridHelper(1.2, 24, 0x8899aa, 0xc8d0d8);
    grid.rotation.x = Math.PI / 2;   // GridHelper lies in XZ; the floor is XY (z = 0)
    this.scene.add(grid);
    // The world frame at the floor (x red forward, y green left, z blue up).
    const axes = new THREE.AxesHelper(0.12);
    axes.position.z = 0.001;
    this.scene.add(axes);

    this.base = new THREE.Object3D();
    this.base.matrixAutoUpdate = false;
    this.scene.add(this.base);
    this.build();
    this.buildCom();
    this.buildCog();
    this.feet = this.findFeet();
    this.placeBase();

    new ResizeObserver(() => this.resize()).observe(container);
    this.resize();
    const loop = () => {
      if (this.dirty) {
        this.dirty = false;
        this.renderer.render(this.scene, this.camera);
        if (!window.tbt.timing.firstFrame) {
          // The first frame counts once its pixels exist (reading one waits for the GPU; render()
          // returns before software GL has drawn), so the time measured is the time seen.
          const gl = this.renderer.getContext();
          gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, new Uint8Array(4));
          window.tbt.timing.firstFrame = performance.now();
        }
      }
      requestAnimationFrame(loop);
    };
    requestAnimationFrame(loop);
  }

  build() {
    for (const l of this.robot.links) {
      const obj = new THREE.Object3D();
      obj.name = l.name;
      const shapes = l.visuals.length ? l.visuals : l.collisions;
      for (const b of shapes) {
        const color = b.color ? new THREE.Color(...b.color) : BODY;
        const mesh = new THREE.Mesh(new THREE.BoxGeometry(...b.size),
          new THREE.MeshLambertMaterial({ color }));
        mesh.position.copy(v3(b.origin.xyz));
        mesh.quaternion.copy(rpyQuat(b.origin.rpy));
        mesh.userData = { link: l.name };
        obj.add(mesh);
        this.pickable.push(mesh);
      }
      this.links.set(l.name, obj);
    }
    // A joint's origin is a fixed frame on the parent; the child link frame moves in it.
    for (const j of this.robot.joints) {
      const frame = new THREE.Object3D();
      frame.position.copy(v3(j.origin.xyz));
      frame.quaternion.copy(rpyQuat(j.origin.rpy));
      this.links.get(j.parent).add(frame);
      const child = this.links.get(j.child);
      frame.add(child);
      if (j.type !== 'fixed') {
        this.jointObjs.set(j.name, { joint: j, obj: child, axis: v3(j.axis).normalize() });
        this.angles.set(j.name, 0);
      }
    }
    this.base.add(this.links.get(this.robot.root));

    for (const s of this.sensors) {
      const n = v3(s.normal).normalize(), u = v3(s.u).normalize();
      const v = new THREE.Vector3().crossVectors(n, u);
      const mesh = new THREE.Mesh(new THREE.PlaneGeometry(s.size[0], s.size[1]),
        new THREE.MeshBasicMaterial({ color: new THREE.Color(...pressureColor(0)), side: THREE.DoubleSide }));
      // Patch plane: x along u, y along v = n x u, z along the outward normal, just off the face.
      mesh.quaternion.setFromRotationMatrix(new THREE.Matrix4().makeBasis(u, v, n));
      mesh.position.copy(v3(s.centre)).addScaledVector(n, 0.0012);
      mesh.userData = { link: s.link, sensor: s.id };
      const edges = new THREE.LineSegments(new THREE.EdgesGeometry(mesh.geometry),
        new THREE.LineBasicMaterial({ color: 0x111111 }));
      edges.visible = false;
      mesh.add(edges);
      mesh.userData.edges = edges;
      this.links.get(s.link).add(mesh);
      this.patches[s.id] = mesh;
      this.pickable.push(mesh);
    }
  }

  buildCom() {
    this.comBall = new THREE.Mesh(new THREE.SphereGeometry(0.008, 16, 12),
      new THREE.MeshBasicMaterial({ color: 0x0a7d2c }));
    this.comDisc = new THREE.Mesh(new THREE.RingGeometry(0.006, 0.014, 24),
      new THREE.MeshBasicMaterial({ color: 0x0a7d2c, side: THREE.DoubleSide }));
    const g = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(), new THREE.Vector3()]);
    this.comLine = new THREE.Line(g, new THREE.LineDashedMaterial({ color: 0x0a7d2c, dashSize: 0.01, gapSize: 0.006 }));
    this.scene.add(this.comBall, this.comDisc, this.comLine);
    this.com = new THREE.Vector3();
  }

  // The CoG estimate's pieces, on the floor: the support polygon (a translucent fill and its
  // outline), the CoG's ground projection (a ring with a dot), its horizontal velocity (a flat
  // arrow), the capture point (a diamond). All but the fill are drawn over the robot (no depth
  // test): the feet and, when it lies, the body would hide them; the fill stays under the body, a
  // tint of the floor between the feet. Buffers sized once, updated in place.
  buildCog() {
    const mat = (opacity, depthTest = false) => new THREE.MeshBasicMaterial({ color: COG_COLORS.unknown, side: THREE.DoubleSide,
      transparent: true, opacity, depthTest, depthWrite: false });
    const sized = (n) => new THREE.BufferGeometry().setFromPoints(Array.from({ length: n }, () => new THREE.Vector3()));
    const overlay = (o, order) => { o.frustumCulled = false; o.renderOrder = order; return o; };
    this.cogGroup = new THREE.Object3D();
    this.cogGroup.visible = false;
    this.cogFill = overlay(new THREE.Mesh(sized(3 * SUPPORT_MAX), mat(0.25, true)), 10);
    this.cogOutline = overlay(new THREE.Line(sized(SUPPORT_MAX + 1), new THREE.LineBasicMaterial({
      color: COG_COLORS.unknown, depthTest: false, depthWrite: false, transparent: true })), 11);
    this.cogArrow = overlay(new THREE.Mesh(sized(9), mat(0.9)), 12);
    this.cogMarker = overlay(new THREE.Mesh(new THREE.RingGeometry(0.013, 0.019, 32), mat(0.95)), 13);
    this.cogDot = overlay(new THREE.Mesh(new THREE.RingGeometry(0, 0.005, 16), mat(0.95)), 13);
    this.cogCapture = overlay(new THREE.Mesh(new THREE.RingGeometry(0.007, 0.012, 4), mat(0.95)), 13);
    this.cogGroup.add(this.cogFill, this.cogOutline, this.cogArrow, this.cogMarker, this.cogDot, this.cogCapture);
    this.scene.add(this.cogGroup);
    this.cogData = null;       // the last estimate given (the editor's `cog` event), or null
    this.cogState = 'unknown'; // the state its colours show
    this.cogEnabled = true;    // the page's toggle
    this.cogDrawn = null;      // what was drawn, in the scene's frame (for info())
  }

  // The estimate to draw (null: none, or older than the page shows) and the state to colour it
  // by (the page may hold "falling" a moment past the last falling sample).
  setCog(cog, state) {
    this.cogData = cog;
    this.cogState = state || (cog && cog.state) || 'unknown';
    this.placeCog();
  }

  setCogEnabled(on) {
    this.cogEnabled = on;
    this.placeCog();
  }

  // Where the estimate goes in the scene. Its frame (odom) has the scene's axes: both are the
  // IMU's orientation with the floor at z = 0 (the editor poses the root with the same IMU
  // orientation, and the estimator turns its kinematics by it). Only x-y differ: odom's origin is
  // where leg odometry started, the scene's root is at x = y = 0. The estimator builds its support
  // polygon from the same collision boxes at the same joint angles, moved with its CoM (the hull's
  // offset from the CoM is kinematic), so translating odom x-y to put the estimate's CoM on the CoM
  // this view computes (same URDF masses, same pose) puts its support polygon under the drawn soles
  // exactly, up to the few milliseconds between the two samples. Matching the polygons' centroids
  // instead would jump by centimetres whenever a corner crosses the 5 mm support band on one side
  // and not the other (a heel lifting); the CoM moves smoothly. A robot without masses: the
  // centroids after all. info().cog.misfit says how far the estimate's support sits from the drawn.
  placeCog() {
    const c = this.cogData;
    this.cogGroup.visible = Boolean(c) && this.cogEnabled;
    this.dirty = true;
    if (!c) { this.cogDrawn = null; return; }
    let dx = this.com.x - c.position[0], dy = this.com.y - c.position[1];
    if (!this.hasMass) {
      const drawn = polygonCentroid(this.drawnSupport()), est = polygonCentroid(c.support);
      if (drawn && est) { dx = drawn[0] - est[0]; dy = drawn[1] - est[1]; }
    }
    const color = COG_COLORS[this.cogState] ?? COG_COLORS.unknown;
    for (const o of [this.cogFill, this.cogOutline, this.cogArrow, this.cogMarker, this.cogDot, this.cogCapture]) o.material.color.setHex(color);
    const Z = 0.002;   // just above the floor grid
    const pts = c.support.slice(0, SUPPORT_MAX).map(([x, y]) => [x + dx, y + dy]);
    // The fill: a fan of triangles from the polygon's mean (it is convex); 1-2 points: none.
    const fill = this.cogFill.geometry.attributes.position;
    const mx = pts.reduce((a, p) => a + p[0], 0) / (pts.length || 1), my = pts.reduce((a, p) => a + p[1], 0) / (pts.length || 1);
    let v = 0;
    if (pts.length >= 3) {
      pts.forEach((p, i) => {
        const q = pts[(i + 1) % pts.length];
        fill.setXYZ(v++, mx, my, Z); fill.setXYZ(v++, p[0], p[1], Z); fill.setXYZ(v++, q[0], q[1], Z);
      });
    }
    fill.needsUpdate = true;
    this.cogFill.geometry.setDrawRange(0, v);
    const line = this.cogOutline.geometry.attributes.position;
    pts.forEach((p, i) => line.setXYZ(i, p[0], p[1], Z));
    if (pts.length) line.setXYZ(pts.length, pts[0][0], pts[0][1], Z);   // closed
    line.needsUpdate = true;
    this.cogOutline.geometry.setDrawRange(0, pts.length > 1 ? pts.length + 1 : 0);
    const gx = c.position[0] + dx, gy = c.position[1] + dy;
    this.cogMarker.position.set(gx, gy, Z);
    this.cogDot.position.set(gx, gy, Z);
    this.cogCapture.position.set(c.capture_point[0] + dx, c.capture_point[1] + dy, Z);
    // The velocity arrow: a flat shaft and head in the floor, from the CoG's projection.
    const [vx, vy] = c.velocity, speed = Math.hypot(vx, vy);
    const len = Math.min(COG_ARROW_MAX, speed * COG_ARROW_SCALE);
    const arrow = this.cogArrow.geometry.attributes.position;
    if (len >= COG_ARROW_MIN) {
      const ux = vx / speed, uy = vy / speed, nx = -uy, ny = ux;   // along, across
      const head = Math.min(0.03, len * 0.5), w = 0.004, hw = 0.012;
      const at = (a, b) => [gx + ux * a + nx * b, gy + uy * a + ny * b, Z];
      const s0 = 0;   // from the CoG's projection (the marker is drawn over it)
      const body = Math.max(s0, len - head);
      const tri = [at(s0, -w), at(body, -w), at(body, w), at(s0, -w), at(body, w), at(s0, w),
        at(body, -hw), at(Math.max(body + 0.004, len), 0), at(body, hw)];
      tri.forEach((p, i) => arrow.setXYZ(i, ...p));
      this.cogArrow.geometry.setDrawRange(0, 9);
    } else {
      this.cogArrow.geometry.setDrawRange(0, 0);
    }
    arrow.needsUpdate = true;
    this.cogDrawn = { offset: [dx, dy], cog: [gx, gy], capture: [c.capture_point[0] + dx, c.capture_point[1] + dy],
      support: pts, arrow: len >= COG_ARROW_MIN ? len : 0, color: '#' + color.toString(16).padStart(6, '0'), state: this.cogState };
  }

  // The drawn robot's support: the x-y hull of its collision-box corners within the estimator's
  // band of the lowest one (the rule of common/state's support polygon), in the scene's frame.
  drawnSupport() {
    const corners = [];
    const m = new THREE.Matrix4(), p = new THREE.Vector3();
    for (const l of this.robot.links) {
      const obj = this.links.get(l.name);
      for (const b of l.collisions) {
        m.compose(v3(b.origin.xyz), rpyQuat(b.origin.rpy), new THREE.Vector3(1, 1, 1)).premultiply(obj.matrixWorld);
        for (let k = 0; k < 8; ++k) {
          p.set((k & 1 ? 0.5 : -0.5) * b.size[0], (k & 2 ? 0.5 : -0.5) * b.size[1], (k & 4 ? 0.5 : -0.5) * b.size[2]).applyMatrix4(m);
          corners.push([p.x, p.y, p.z]);
        }
      }
    }
    if (!corners.length) return [];
    const low = Math.min(...corners.map((c) => c[2]));
    return convexHull(corners.filter((c) => c[2] <= low + SUPPORT_BAND).map((c) => [c[0], c[1]]));
  }

  // Feet are the links with sole patches (normal pointing down); the sole is at their lowest centre.
  findFeet() {
    const feet = new Map();
    for (const s of this.sensors) {
      if (s.normal[2] > -0.9) continue;
      const f = feet.get(s.link) || { link: s.link, soleZ: 0, ids: [] };
      f.soleZ = Math.min(f.soleZ, s.centre[2]);
      f.ids.push(s.id);
      feet.set(s.link, f);
    }
    return [...feet.values()];
  }

  // The base pose the editor computes (IMU orientation, lowest collision-box corner on the floor)
  // poses the root, so a fallen robot is drawn lying. Without one (no IMU yet), the robot is
  // drawn standing flat on its stance foot (the sole carrying more pressure).
  placeBase() {
    if (this.basePose) {
      const [x, y, z] = this.basePose.position, [qx, qy, qz, qw] = this.basePose.orientation;
      this.base.matrix.compose(new THREE.Vector3(x, y, z), new THREE.Quaternion(qx, qy, qz, qw).normalize(),
        new THREE.Vector3(1, 1, 1));
      this.base.updateMatrixWorld(true);
      this.updateCom();
      return;
    }
    const load = (f) => f.ids.reduce((a, id) => a + this.pressure[id], 0);
    if (this.feet.length) {
      if (!this.stance) this.stance = this.feet[0];
      for (const f of this.feet) {
        if (f !== this.stance && load(f) > 1.3 * load(this.stance) + 0.05) this.stance = f;
      }
    }
    this.base.matrix.identity();
    this.base.updateMatrixWorld(true);
    if (this.stance) {
      const F = this.links.get(this.stance.link).matrixWorld.clone();
      const x = new THREE.Vector3().setFromMatrixColumn(F, 0);
      const p = new THREE.Vector3().setFromMatrixPosition(F);
      const W = new THREE.Matrix4().makeRotationZ(Math.atan2(x.y, x.x))
        .setPosition(p.x, p.y, -this.stance.soleZ);
      this.base.matrix.copy(W.multiply(F.invert()));
    } else {
      this.base.matrix.makeTranslation(0, 0, this.lowestPoint());
    }
    this.base.updateMatrixWorld(true);
    this.updateCom();
  }

  lowestPoint() {
    const box = new THREE.Box3().setFromObject(this.base);
    return -box.min.z;
  }

  updateCom() {
    let m = 0;
    const c = new THREE.Vector3();
    for (const l of this.robot.links) {
      if (!l.mass) continue;
      c.addScaledVector(this.links.get(l.name).localToWorld(v3(l.com)), l.mass);
      m += l.mass;
    }
    if (m > 0) c.multiplyScalar(1 / m);
    this.hasMass = m > 0;
    this.com.copy(c);
    this.comBall.position.copy(c);
    this.comDisc.position.set(c.x, c.y, 0.0015);
    const pos = this.comLine.geometry.attributes.position;
    pos.setXYZ(0, c.x, c.y, c.z);
    pos.setXYZ(1, c.x, c.y, 0);
    pos.needsUpdate = true;
    this.comLine.computeLineDistances();
    if (this.cogData) this.placeCog();   // the estimate moves with the drawn CoM (placeCog)
  }

  // positions: radians in robot motor order; base: {position, orientation} or undefined (the
  // `joints` event).
  setJoints(positions, base) {
    const ok = (a, n) => Array.isArray(a) && a.length === n && a.every(Number.isFinite);
    this.basePose = base && ok(base.position, 3) && ok(base.orientation, 4) ? base : null;
    this.robot.motors.forEach((m, k) => {
      const q = positions[k];
      if (!Number.isFinite(q)) return;
      const j = this.jointObjs.get(m.name);
      if (m.type === 'prismatic') j.obj.position.copy(j.axis).multiplyScalar(q);
      else j.obj.quaternion.setFromAxisAngle(j.axis, q);
      this.angles.set(m.name, q);
    });
    this.placeBase();
    this.dirty = true;
  }

  // pressure: fraction of full scale per sensor id (the `tactile` event).
  setPressure(pressure) {
    const now = performance.now();
    for (let id = 0; id < this.patches.length && id < pressure.length; ++id) {
      const p = Math.max(0, Math.min(1, pressure[id] || 0));
      this.pressure[id] = p;
      const mat = this.patches[id].material;
      mat.color.setRGB(...pressureColor(p));
      if (p >= PRESSED) this.lastRed.set(id, now);
    }
    this.dirty = true;
  }

  // Back to the first view (the robot from the front-left, above its head).
  resetView() {
    this.camera.position.set(...HOME.position);
    this.controls.target.set(...HOME.target);
    this.controls.update();
    this.dirty = true;
  }

  highlight(id) {
    for (const p of this.patches) p.userData.edges.visible = p.userData.sensor === id;
    this.dirty = true;
  }

  // The sensor under a screen point: the hit link's patch nearest to the hit point, facing the
  // same way as the face that was hit when one does. Links without skin (servo housings) take the
  // nearest patch of any link within 4 cm.
  pick(clientX, clientY) {
    const rect = this.renderer.domElement.getBoundingClientRect();
    const ndc = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1,
      -((clientY - rect.top) / rect.height) * 2 + 1);
    const ray = new THREE.Raycaster();
    ray.setFromCamera(ndc, this.camera);
    const hit = ray.intersectObjects(this.pickable, false)[0];
    if (!hit) return null;
    const link = hit.object.userData.link;
    if (hit.object.userData.sensor !== undefined) return { sensor: hit.object.userData.sensor, link };
    const linkObj = this.links.get(link);
    const local = linkObj.worldToLocal(hit.point.clone());
    const faceN = hit.face.normal.clone().applyQuaternion(hit.object.quaternion);
    const own = this.sensors.filter((s) => s.link === link);
    let best = null, bestD = Infinity;
    if (own.length) {
      const facing = own.filter((s) => v3(s.normal).dot(faceN) > 0.5);
      for (const s of (facing.length ? facing : own)) {
        const d = v3(s.centre).distanceTo(local);
        if (d < bestD) { bestD = d; best = s; }
      }
    } else {
      for (const s of this.sensors) {
        const d = this.patches[s.id].getWorldPosition(new THREE.Vector3()).distanceTo(hit.point);
        if (d < bestD && d < 0.04) { bestD = d; best = s; }
      }
    }
    return best ? { sensor: best.id, link } : { sensor: null, link };
  }

  resize() {
    const w = this.container.clientWidth || 1, h = this.container.clientHeight || 1;
    this.renderer.setSize(w, h, false);
    this.renderer.domElement.style.width = '100%';
    this.renderer.domElement.style.height = '100%';
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.dirty = true;
  }

  // For the browser test and for debugging: what is drawn.
  info() {
    const red = [];
    this.patches.forEach((p, id) => { if (this.pressure[id] >= PRESSED) red.push(id); });
    const colors = {};
    this.patches.forEach((p, id) => { colors[id] = p.material.color.toArray(); });
    return {
      webgl: true,
      links: [...this.links.values()].filter((o) => o.children.some((c) => c.isMesh && c.userData.sensor === undefined)).map((o) => o.name),
      linkObjects: this.links.size,
      sensorMeshes: this.patches.filter((p) => p && p.parent).length,
      angles: Object.fromEntries(this.angles),
      red,
      lastRed: Object.fromEntries(this.lastRed),
      colors,
      com: this.com.toArray(),
      cog: this.cogInfo(),
      stance: this.stance && this.stance.link,
      basePose: this.basePose,
      // The drawn root: its position and how far its z axis is from the vertical (degrees).
      root: (() => {
        const p = new THREE.Vector3(), q = new THREE.Quaternion(), s = new THREE.Vector3();
        this.base.matrix.decompose(p, q, s);
        const up = new THREE.Vector3(0, 0, 1).applyQuaternion(q);
        return { position: p.toArray(), tiltDeg: Math.acos(Math.max(-1, Math.min(1, up.z))) * 180 / Math.PI };
      })(),
    };
  }

  // The CoG estimate as drawn (null: nothing given), whether it is shown, the drawn robot's
  // support, and how far the estimate's support polygon's centroid is from the drawn one's (m).
  cogInfo() {
    if (!this.cogDrawn) return null;
    const drawnSupport = this.drawnSupport();
    const est = polygonCentroid(this.cogDrawn.support), drawn = polygonCentroid(drawnSupport);
    return { ...this.cogDrawn, visible: this.cogGroup.visible, drawnSupport,
      misfit: est && drawn ? Math.hypot(est[0] - drawn[0], est[1] - drawn[1]) : null };
  }

  // Where a sensor patch's centre is on the screen (client pixels), for the test to click it.
  sensorScreenPos(id) {
    const p = this.patches[id].getWorldPosition(new THREE.Vector3()).project(this.camera);
    const rect = this.renderer.domElement.getBoundingClientRect();
    return { x: rect.left + (p.x + 1) / 2 * rect.width, y: rect.top + (1 - p.y) / 2 * rect.height };
  }
}

// The convex hull of x-y points, counter-clockwise (Andrew's monotone chain); collinear points
// dropped.
function convexHull(points) {
  const p = points.slice().sort((a, b) => a[0] - b[0] || a[1] - b[1]);
  if (p.length < 3) return p;
  const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const half = (list) => {
    const h = [];
    for (const q of list) {
      while (h.length >= 2 && cross(h[h.length - 2], h[h.length - 1], q) <= 1e-12) h.pop();
      h.push(q);
    }
    h.pop();
    return h;
  };
  return [...half(p), ...half(p.slice().reverse())];
}

// A polygon's area centroid ([x, y]); a point or an edge (or a degenerate polygon): the mean of
// its points; none: null.
function polygonCentroid(pts) {
  if (!pts || !pts.length) return null;
  let a = 0, cx = 0, cy = 0;
  for (let i = 0; i < pts.length; ++i) {
    const [x0, y0] = pts[i], [x1, y1] = pts[(i + 1) % pts.length];
    const w = x0 * y1 - x1 * y0;
    a += w; cx += (x0 + x1) * w; cy += (y0 + y1) * w;
  }
  if (Math.abs(a) < 1e-9) return [pts.reduce((s, p) => s + p[0], 0) / pts.length, pts.reduce((s, p) => s + p[1], 0) / pts.length];
  return [cx / (3 * a), cy / (3 * a)];
}
