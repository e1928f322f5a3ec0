// The 3D view's world, built and drawn the same way in the page and in the render worker: lights, the
// ground grid with compass letters, the ENU root the board lives in (units: millimetres), and the
// world axes (E, N, Up; or those of the display frame chosen, setWorldFrame) in a corner of the view.
// No DOM here.

import * as THREE from './three.js';
import { makeEnuRoot, enuToThree } from './frames.js';
import { makeArrow, makeTextSprite } from './primitives.js';
import { axisColourHex } from './axis-colours.js';
import { DEFAULT_DISPLAY_FRAME, DISPLAY_FRAMES, displayFrameName } from './display-frame.js';

const GROUND_UP_MM = -45; // the grid sits below the board, which rotates about the sensor
const GRID_SIZE_MM = 400;
const CLEAR_COLOUR = 0x0d1117;

// The world axes (E, N, Up) in a corner of the view (bottom left, AXES_INSET_PX square), turned with
// the camera: always whole inside the view, never behind the board or on its labels.
const AXES_INSET_PX = 120;
const AXES_INSET_HALF_MM = 56; // half the orthographic view of the inset

/** Render pixels per CSS pixel when WebGL runs in software (SwiftShader, llvmpipe: pixels are dear). */
export const SOFTWARE_RENDER_SCALE = 0.5;

/** The most render pixels per CSS pixel: a phone's 3 with a GPU; with software WebGL 2 (then halved by
 * SOFTWARE_RENDER_SCALE: a device scale 3 screen gets one render pixel per CSS pixel, as sharp as a
 * plain screen, at a fourth of the full resolution's cost). */
export const MAX_PIXEL_RATIO = 3;
export const MAX_SOFTWARE_PIXEL_RATIO = 2;

/** Render pixels per CSS pixel for a screen of `devicePixelRatio` (renderScale: 'auto' or 0.25..1). */
export function viewPixelRatio(devicePixelRatio, software, renderScale) {
  const dpr = Number.isFinite(devicePixelRatio) && devicePixelRatio > 0 ? devicePixelRatio : 1;
  const scale = renderScale === 'auto' ? (software ? SOFTWARE_RENDER_SCALE : 1) : renderScale;
  return Math.min(dpr, software ? MAX_SOFTWARE_PIXEL_RATIO : MAX_PIXEL_RATIO) * scale;
}

/** True when WebGL is software-rendered (SwiftShader, llvmpipe, ...), where pixels are expensive. */
export function isSoftwareRenderer(renderer) {
  const gl = renderer.getContext();
  const ext = gl.getExtension('WEBGL_debug_renderer_info');
  const name = String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER));
  return /swiftshader|llvmpipe|softpipe|software|basic render/i.test(name);
}

/** A WebGLRenderer on `canvas` (an HTMLCanvasElement or an OffscreenCanvas), set up for the view. */
export function createViewRenderer(canvas) {
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, powerPreference: 'high-performance' });
  renderer.setClearColor(CLEAR_COLOUR, 1);
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  return renderer;
}

/** The world axes of display frame `frame` (display-frame.js: their labels and ENU directions, coloured
 * x y z) into `enu` (an ENU root), in place of what it held. */
function fillAxes(enu, frame) {
  disposeChildren(enu);
  const len = 34;
  const names = ['x', 'y', 'z'];
  // the axes' middle, not their origin, in the middle of the corner (whichever way they point)
  const sum = DISPLAY_FRAMES[displayFrameName(frame)].axes.reduce((a, [, d]) => a.map((v, i) => v + d[i]), [0, 0, 0]);
  enu.position.set(-20 * sum[0], -20 * sum[1], -20 * sum[2]);
  DISPLAY_FRAMES[displayFrameName(frame)].axes.forEach(([label, dir], i) => {
    const d = new THREE.Vector3(...dir);
    enu.add(makeArrow(d, len, axisColourHex(names[i]), 2.6));
    const s = makeTextSprite(label, { color: axisColourHex(names[i]), size: label.length > 1 ? 30 : 26, onTop: false });
    s.position.copy(d).multiplyScalar(len + 12);
    enu.add(s);
  });
}

function disposeChildren(group) {
  for (const child of [...group.children]) {
    group.remove(child);
    child.traverse((o) => {
      if (o.geometry) o.geometry.dispose();
      if (o.material) {
        if (o.material.map) o.material.map.dispose();
        o.material.dispose();
      }
    });
  }
}

function makeAxesInset() {
  const scene = new THREE.Scene();
  addLights(scene); // (its materials are unlit; lights like the world's let them share the world's shader programs)
  const enu = makeEnuRoot(new THREE.Object3D());
  scene.add(enu);
  const axes = new THREE.Group(); // (placed by fillAxes)
  enu.add(axes);
  fillAxes(axes, DEFAULT_DISPLAY_FRAME);
  const h = AXES_INSET_HALF_MM;
  const camera = new THREE.OrthographicCamera(-h, h, h, -h, 1, 1000);
  return { scene, camera, size: new THREE.Vector2(), axes };
}

/** The compass letters at the grid's edges; the two the display frame's x and y point to in their colours. */
function fillCompass(group, frame) {
  disposeChildren(group);
  const colourOf = {};
  DISPLAY_FRAMES[displayFrameName(frame)].axes.slice(0, 2).forEach(([label], i) => { colourOf[label] = axisColourHex(i ? 'y' : 'x'); });
  const edge = GRID_SIZE_MM / 2 + 16;
  for (const [txt, e, n] of [['N', 0, edge], ['E', edge, 0], ['S', 0, -edge], ['W', -edge, 0]]) {
    const s = makeTextSprite(txt, { color: colourOf[txt] ?? 0x8b96a8, size: 20, background: false, onTop: false });
    s.position.set(e, n, 1);
    group.add(s);
  }
}

/** The world's axes and compass letters in display frame `frame` (ENU, NED, NWU); the ground and the
 * board stay as they are (the frame is how they are read, not where they are). */
export function setWorldFrame(world, frame) {
  const name = displayFrameName(frame);
  if (world.frame === name) return;
  world.frame = name;
  fillAxes(world.inset.axes, name);
  fillCompass(world.compass, name);
}

function makeGround(enu) {
  const world = new THREE.Group();
  world.name = 'world';
  world.position.z = GROUND_UP_MM;
  enu.add(world);
  // Ground grid: GridHelper lies in its XZ plane; rotate it into the ENU root's x-y (ground) plane.
  const grid = new THREE.GridHelper(GRID_SIZE_MM, 20, 0x3a4659, 0x222b38);
  grid.rotation.x = Math.PI / 2;
  world.add(grid);
  // compass letters at the grid edges (the world axes have their own corner)
  const compass = new THREE.Group();
  world.add(compass);
  fillCompass(compass, DEFAULT_DISPLAY_FRAME);
  return compass;
}

/** The world's lights into `scene`. three.js keys a shader program by the number of lights of each
 * kind in the scene, lit material or not: a scene with other lights compiles its own programs (each
 * costs tens of ms to compile under software WebGL, in the first picture). */
function addLights(scene) {
  scene.add(new THREE.HemisphereLight(0xdde6ff, 0x202020, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 2.0);
  enuToThree(-120, -160, 300, sun.position);
  scene.add(sun);
}

/** The world: {scene, enu (the ENU root: put the board in it), inset (the corner axes' own scene)}. */
export function createWorld() {
  const scene = new THREE.Scene();
  addLights(scene);
  const enu = makeEnuRoot(new THREE.Object3D());
  scene.add(enu);
  const compass = makeGround(enu);
  return { scene, enu, inset: makeAxesInset(), compass, frame: DEFAULT_DISPLAY_FRAME };
}

/** Draws the world seen by `camera` (looking at `target`), then the world axes in the bottom-left corner. */
export function drawWorld(renderer, world, camera, target) {
  renderer.render(world.scene, camera);
  const { scene, camera: insetCamera, size } = world.inset;
  insetCamera.position.copy(camera.position).sub(target).setLength(300);
  insetCamera.up.copy(camera.up);
  insetCamera.lookAt(0, 0, 0);
  const full = renderer.getSize(size);
  const side = Math.min(AXES_INSET_PX, full.x, full.y);
  renderer.setViewport(0, 0, side, side);
  renderer.setScissor(0, 0, side, side);
  renderer.setScissorTest(true);
  renderer.autoClear = false;
  renderer.clearDepth();
  renderer.render(scene, insetCamera);
  renderer.autoClear = true;
  renderer.setScissorTest(false);
  renderer.setViewport(0, 0, full.x, full.y);
}

// The default camera: south-east of the board, above it, looking at the sensor (ENU, mm).
export const DEFAULT_CAMERA_ENU = [95, -150, 105];
export const DEFAULT_TARGET_ENU = [0, 0, -10];

/** Puts `camera` at the default place looking at the default target (written into `target`), as the
 * orbit controls would: the render worker's first picture, before the page has sent a pose. */
export function placeDefaultCamera(camera, target) {
  enuToThree(...DEFAULT_TARGET_ENU, target);
  enuToThree(...DEFAULT_CAMERA_ENU, camera.position);
  camera.up.set(0, 1, 0);
  camera.lookAt(target);
}

/** The view's camera (its position, turn and aspect are set by the orbit controls and the view's size). */
export function createViewCamera() {
  return new THREE.PerspectiveCamera(40, 1, 5, 5000);
}
