// The parts of three.js the 3D view uses, and nothing else: `npm ci` bundles this file into
// vendor/three.js (package.json's postinstall, esbuild, minified), a third of three's two
// modules, so the page parses far less before its first frame.
export {
  AxesHelper, Box3, BoxGeometry, BufferGeometry, Color, DirectionalLight, DoubleSide, EdgesGeometry,
  Euler, GridHelper, HemisphereLight, Line, LineBasicMaterial, LineDashedMaterial, LineSegments,
  Matrix4, Mesh, MeshBasicMaterial, MeshLambertMaterial, Object3D, PerspectiveCamera, PlaneGeometry,
  Quaternion, Raycaster, RingGeometry, Scene, SphereGeometry, Vector2, Vector3, WebGLRenderer,
} from 'three';
export { OrbitControls } from 'three/addons/controls/OrbitControls.js';
