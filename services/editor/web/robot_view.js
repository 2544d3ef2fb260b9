// The robot in 3D: one three.js object per URDF link, posed from the measured joint angles, the
// skin patches on their links coloured by pressure, and the centre of mass projected on the floor.
// Frames are the URDF's (z up, metres); the camera's up is z so no axis swapping is needed.
// three.js as bundled by `npm ci` from three_parts.js (only the parts used here).
import * as THREE from './vendor/three.js';
import { pressureColor, PRESSED } from './skin_map.js';

const BODY = new THREE.Color(0.8, 0.8, 0.8);
const HOME = { position: [0.9, 0.5, 0.7], target: [0, 0, 0.24] };   // above the head: its top is touchable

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
    this.com.copy(c);
    this.comBall.position.copy(c);
    this.comDisc.position.set(c.x, c.y, 0.0015);
    const pos = this.comLine.geometry.attributes.position;
    pos.setXYZ(0, c.x, c.y, c.z);
    pos.setXYZ(1, c.x, c.y, 0);
    pos.needsUpdate = true;
    this.comLine.computeLineDistances();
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

  // Where a sensor patch's centre is on the screen (client pixels), for the test to click it.
  sensorScreenPos(id) {
    const p = this.patches[id].getWorldPosition(new THREE.Vector3()).project(this.camera);
    const rect = this.renderer.domElement.getBoundingClientRect();
    return { x: rect.left + (p.x + 1) / 2 * rect.width, y: rect.top + (1 - p.y) / 2 * rect.height };
  }
}
