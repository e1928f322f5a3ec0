// The 3D view's renderer in a worker (scene.js WorkerOutput). For each frame whose picture changed the
// page posts the pose (view-content.js writePose) and the labels' texts; this worker keeps its own copy
// of the world and the content, built by the same functions, draws the newest pose into an
// OffscreenCanvas of its own and posts the picture back as an ImageBitmap, which the page shows in its
// canvas (a 'bitmaprenderer' context: no copy) in its next frame. So WebGL's work, and with a software
// compositor the read-back of every drawn frame, leave the page's main thread, where the charts,
// readouts and message handling run; and a picture shows in the page's next frame, in step with it.
//
// The worker draws its first picture by itself as soon as it is ready (the default camera, the board
// flat, no labels), so the view shows something before the page has loaded or any data has come.
//
// Messages in: {type: 'init', width, height, devicePixelRatio, renderScale}, {type: 'size', width,
// height}, {type: 'draw', id, pose, labels?}, {type: 'object', parts, orientation} (custom-object.js; parts null: the board), {type: 'frame', frame} (the
// display frame's world axes: ENU, NED, NWU). Out: {type: 'ready', software, renderScale, pixelRatio, loaded_at_ms, ready_at_ms (wall clock)}, {type:
// 'picture', id (of the pose; 0: the first picture, of the default view, drawn before any pose came), bitmap, shows (view-content.js shownContent), frames, draw_ms, first_draw_ms, world_frame}, {type:
// 'failed', why}.

import { createViewCamera, createViewRenderer, createWorld, drawWorld, isSoftwareRenderer, placeDefaultCamera, setWorldFrame,
  SOFTWARE_RENDER_SCALE, viewPixelRatio } from './view-world.js';
import { applyPose, buildViewContent, setLabelTexts, shownContent } from './view-content.js';
import { Vector3 } from './three.js';
import { buildCustomObject, setCustomObject } from './custom-object.js';

// when this module and its imports (three.js, the board) had loaded, on the wall clock (ms): the page
// turns it into its own time (performance.timeOrigin differs per thread) for the first-picture figures
const LOADED_AT_MS = performance.timeOrigin + performance.now();
let view = null;
let pending = null; // the newest pose not drawn yet
let scheduled = false;

function init({ width, height, devicePixelRatio, renderScale }) {
  const canvas = new OffscreenCanvas(1, 1);
  const renderer = createViewRenderer(canvas);
  const software = isSoftwareRenderer(renderer);
  const scale = renderScale === 'auto' ? (software ? SOFTWARE_RENDER_SCALE : 1) : renderScale;
  const pixelRatio = viewPixelRatio(devicePixelRatio, software, renderScale);
  renderer.setPixelRatio(pixelRatio);
  renderer.setSize(width, height, false);
  const world = createWorld();
  const content = buildViewContent(world.enu, { anisotropy: software ? 1 : 4 });
  view = { canvas, renderer, world, content, camera: createViewCamera(), target: new Vector3(), frames: 0, drawMs: 0, software, scale };
  self.postMessage({ type: 'ready', software, renderScale: scale, pixelRatio, loaded_at_ms: LOADED_AT_MS,
    ready_at_ms: performance.timeOrigin + performance.now() });
  if (!pending) { // the first picture: the default view (a pose from the page replaces it)
    view.camera.aspect = width / height;
    view.camera.updateProjectionMatrix();
    placeDefaultCamera(view.camera, view.target);
    pending = { id: 0, pose: null, labels: null };
    schedule();
  }
}

function schedule() {
  if (!scheduled) {
    scheduled = true;
    setTimeout(draw, 0);
  }
}

/** Draws the newest pose and posts the picture (an ImageBitmap, moved, not copied) with the pose's id. */
function draw() {
  scheduled = false;
  if (!view || !pending) return;
  const t0 = performance.now();
  const { id } = pending;
  if (pending.pose) applyPose(view.content, view.camera, view.target, pending.pose);
  if (pending.labels) setLabelTexts(view.content, pending.labels);
  pending = null;
  drawWorld(view.renderer, view.world, view.camera, view.target);
  const bitmap = view.canvas.transferToImageBitmap();
  view.frames++;
  view.drawMs += performance.now() - t0;
  if (view.frames === 1) view.firstDrawMs = performance.now() - t0; // (the shaders compile here)
  self.postMessage({ type: 'picture', id, bitmap, shows: shownContent(view.content), frames: view.frames, draw_ms: view.drawMs,
    first_draw_ms: view.firstDrawMs, world_frame: view.world.frame }, [bitmap]);
}

self.onmessage = ({ data: m }) => {
  try {
    if (m.type === 'init') init(m);
    else if (m.type === 'size') view?.renderer.setSize(m.width, m.height, false);
    else if (m.type === 'object') { // your own object in place of the board (null: the board)
      setCustomObject(view.content, m.parts ? buildCustomObject(m.parts, m.orientation) : null);
      view.content.customName = m.parts ? m.parts.name : null;
    }
    else if (m.type === 'frame') setWorldFrame(view.world, m.frame); // the display frame's axes (drawn with the next pose)
    else if (m.type === 'draw') {
      // Poses that arrive while a picture is being drawn queue up behind it: only the newest is drawn
      // (the labels are sent only when they change: kept across the poses skipped).
      pending = { id: m.id, pose: m.pose, labels: m.labels ?? pending?.labels ?? null };
      schedule();
    }
  } catch (err) {
    self.postMessage({ type: 'failed', why: `${err && err.message ? err.message : err}` });
  }
};
