// The 3D view in the page: its canvas, camera and orbit controls, the world and content as a model
// (view-world.js, view-content.js: what the frame loop, the ghost logic and the tests write and read),
// and the output that draws them: by default a render worker (render-worker.js) that draws into an
// OffscreenCanvas of its own and sends each picture back as an ImageBitmap, so WebGL's work and the
// software compositor's read-back of each frame stay off the page's main thread; the page itself
// (PageOutput) where a browser has no WebGL in workers, where the worker fails, or with ?render=page.
// The worker is usually started before this module loads (render-worker-start.js) and has drawn the
// default view by then. While the user drags or zooms the view draws every frame, data or not; the time
// from each input event to the picture that shows it is kept (dragStats(), the benchmark's figure).
// Units: millimetres.

import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { Spherical, TOUCH, Vector3 } from './three.js';
import { enuToThree } from './frames.js';
import { createViewCamera, createViewRenderer, createWorld, DEFAULT_CAMERA_ENU, DEFAULT_TARGET_ENU, drawWorld, isSoftwareRenderer,
  setWorldFrame, SOFTWARE_RENDER_SCALE, viewPixelRatio } from './view-world.js';
import { buildCustomObject, setCustomObject } from './custom-object.js';
import { canRenderInWorker, startRenderWorker, takeEarlyRenderWorker } from './render-worker-start.js';
import { buildViewContent, labelTexts, POSE_LENGTH, shownContent, writePose } from './view-content.js';

const PAIR_DOLLY = 1.35; // camera distance factor while the ghost board is shown

const NO_LABELS = Object.freeze({ main: null, ghost: null });
const MAX_LATENCIES = 8192; // input-to-picture times kept (dragStats)

/** Draws in the page's own WebGL context (the model content is what it draws). */
class PageOutput {
  constructor(view, renderScale) {
    this.view = view;
    this.renderer = createViewRenderer(view.canvas);
    this.software = isSoftwareRenderer(this.renderer);
    this.renderScale = renderScale === 'auto' ? (this.software ? SOFTWARE_RENDER_SCALE : 1) : renderScale;
    this.pixelRatio = viewPixelRatio(window.devicePixelRatio, this.software, renderScale);
    this.renderer.setPixelRatio(this.pixelRatio);
    this.frames = 0;
    this.drawMs = 0;
  }

  get anisotropy() {
    return this.software ? 1 : 4;
  }

  resize(w, h) {
    this.renderer.setSize(w, h, false);
  }

  setObject() {} // (the page draws the view's own content)

  setFrame() {} // (and its own world)

  draw(inputMs) {
    const t0 = performance.now();
    drawWorld(this.renderer, this.view.world, this.view.camera, this.view.controls.target);
    this.frames++;
    this.drawMs += performance.now() - t0;
    if (this.frames === 1) this.firstDrawMs = performance.now() - t0; // (the shaders compile here)
    // shown once the next frame has begun (this one, holding the picture, is done)
    requestAnimationFrame((t) => this.view._pictureShown(t, inputMs === null ? [] : [inputMs]));
  }

  report() {
    return { mode: 'page', ready: true, software: this.software, render_scale: this.renderScale, pixel_ratio: this.pixelRatio, frames: this.frames,
      draw_ms: this.drawMs, sent_id: this.frames, shown_id: this.frames, picture_size: [this.view.canvas.width, this.view.canvas.height],
      world_frame: this.view.world.frame, first_draw_ms: this.firstDrawMs ?? null,
      ...shownContent(this.view.content) };
  }
}

/** Posts render-worker.js a pose for each frame to draw; shows the pictures it sends back. */
class WorkerOutput {
  constructor(view, renderScale, early, onFailure) {
    this.view = view;
    this.inputs = new Map(); // pose id -> the earliest input event's time it answers (ms)
    this.anisotropy = 1; // the page's copy is never drawn: the cheapest textures
    this.pose = new Float64Array(POSE_LENGTH);
    this.sentLabels = { main: undefined, ghost: undefined };
    this.nextId = 1; // of the poses sent (a picture names the pose it shows)
    this.ready = null; // {software, renderScale} once the worker has its WebGL context
    this.startup = null; // when the worker had loaded and was ready, its first picture's draw time (ms)
    this.latest = null; // the worker's counts with its newest picture
    this.shown = null; // the picture in the canvas, its frame done: {id, size, board_q, ghost_q, labels}
    this.failed = false;
    this.bitmaps = view.canvas.getContext('bitmaprenderer');
    this.worker = early ? early.worker : startRenderWorker(view.container, renderScale);
    this.startedMs = early ? early.startedMs : performance.now();
    const fail = (why) => {
      if (this.failed) return;
      this.failed = true;
      this.worker.terminate();
      onFailure(why);
    };
    this.worker.onerror = (e) => { e.preventDefault(); fail(e.message || 'the render worker did not load'); };
    this.worker.onmessage = ({ data: m }) => {
      if (m.type === 'picture') this._show(m);
      else if (m.type === 'ready') {
        this.ready = { software: m.software, renderScale: m.renderScale, pixelRatio: m.pixelRatio };
        // the worker's wall-clock times in the page's (ms since it began to load)
        const page = (at) => (Number.isFinite(at) ? at - performance.timeOrigin : null);
        this.startup = { worker_loaded_ms: page(m.loaded_at_ms), worker_ready_ms: page(m.ready_at_ms) };
      }
      else if (m.type === 'failed') fail(m.why);
    };
    if (early) { // what it said before the page took it over, once the view is built (a failure replaces this output)
      queueMicrotask(() => {
        for (const e of early.errors) this.worker.onerror(e);
        for (const e of early.messages) if (!this.failed) this.worker.onmessage(e);
      });
    }
  }

  _show({ id, bitmap, shows, frames, draw_ms: drawMs, first_draw_ms: firstDrawMs, world_frame: worldFrame, shownEarly }) {
    // (shownEarly: the first picture, already put on the canvas by render-worker-start.js)
    const picture = { id, size: shownEarly ? shownEarly.size : [bitmap.width, bitmap.height], ...shows, world_frame: worldFrame };
    if (this.startup && this.startup.first_draw_ms === undefined) this.startup.first_draw_ms = firstDrawMs ?? null;
    this.latest = { frames, drawMs };
    if (!shownEarly) this.bitmaps.transferFromImageBitmap(bitmap); // committed with the page's next frame
    const answered = [];
    for (const [poseId, ms] of this.inputs) {
      if (poseId > id) break; // (ids grow: the map is in their order)
      answered.push(ms);
      this.inputs.delete(poseId);
    }
    const done = (t) => {
      if (!this.shown || this.shown.id < id) this.shown = picture;
      this.view._pictureShown(t, answered);
    };
    // shown once the frame after that one has begun (the picture's frame is done)
    if (shownEarly) shownEarly.shown.then(done);
    else requestAnimationFrame(() => requestAnimationFrame(done));
  }

  resize(w, h) {
    this.worker.postMessage({ type: 'size', width: w, height: h });
  }

  setObject(parts, orientation) {
    this.worker.postMessage({ type: 'object', parts, orientation });
  }

  setFrame(frame) {
    this.worker.postMessage({ type: 'frame', frame });
  }

  draw(inputMs) {
    const v = this.view;
    writePose(v.content, v.camera, v.controls.target, this.pose);
    const texts = labelTexts(v.content);
    const id = this.nextId++;
    if (inputMs !== null) this.inputs.set(id, inputMs);
    const changed = texts.main !== this.sentLabels.main || texts.ghost !== this.sentLabels.ghost;
    this.worker.postMessage(changed ? { type: 'draw', id, pose: this.pose, labels: texts } : { type: 'draw', id, pose: this.pose });
    if (changed) this.sentLabels = texts;
  }

  report() {
    const p = this.shown;
    return { mode: 'worker', ready: this.ready !== null && !this.failed, software: this.ready?.software ?? null,
      render_scale: this.ready?.renderScale ?? null, pixel_ratio: this.ready?.pixelRatio ?? null, frames: this.latest?.frames ?? 0, draw_ms: this.latest?.drawMs ?? 0,
      sent_id: this.nextId - 1, shown_id: p ? p.id : 0, worker_started_ms: this.startedMs, picture_size: p ? p.size : null,
      ...this.startup,
      board_q: p ? p.board_q : null, ghost_q: p ? p.ghost_q : null, labels: p ? p.labels : NO_LABELS, object: p ? p.object : null,
      world_frame: p ? p.world_frame : null };
  }
}

export class Scene3D {
  /**
   * @param {HTMLElement} container  element the canvas fills
   * @param {{renderScale?: number | 'auto', render?: 'worker' | 'page', label?: string}} opts  renderScale
   *   1 = one render pixel per CSS pixel ('auto': 1, or SOFTWARE_RENDER_SCALE with software WebGL);
   *   render: where it draws (default: a worker where the browser can); label: the canvas's accessible name;
   *   onFirstPicture: called once the first picture is on screen
   */
  constructor(container, { renderScale = 'auto', render = 'worker', label = '3D view', onFirstPicture = () => {} } = {}) {
    this.container = container;
    this.renderScale = renderScale;
    this.onFirstPicture = onFirstPicture;
    this.firstPictureMs = null; // page time (ms since the page began to load) the first picture was on screen
    this._inputMs = null; // the earliest drag or wheel event not yet in a drawn frame (its timeStamp)
    this.dragging = false; // a pointer is down on the view (or a wheel turn is being handled)
    this._dragSinceMs = 0;
    this.resetDragStats();
    const inWorker = render === 'worker' && canRenderInWorker();
    // the worker and the canvas index.html started before this module loaded (it may show a picture already)
    const early = takeEarlyRenderWorker(inWorker ? renderScale : null);
    this.canvas = this._makeCanvas(label, early?.canvas);
    if (!early) container.appendChild(this.canvas);

    this.world = createWorld();
    this.scene = this.world.scene;
    this.enu = this.world.enu;
    this.camera = createViewCamera();

    this.renderOnChange = false; // true: render() draws only when the picture changed
    this._needsRender = true;
    this.controls = new OrbitControls(this.camera, this.canvas);
    this.controls.enableDamping = true;
    this.controls.dampingFactor = 0.12;
    this.controls.minDistance = 60;
    this.controls.maxDistance = 1500;
    // touch: one finger scrolls the page over the view (the browser keeps vertical pans), two turn and
    // zoom it; a mouse drags as before
    this.controls.touches = { ONE: -1, TWO: TOUCH.DOLLY_ROTATE };
    this.canvas.style.touchAction = 'pan-y';
    // a drag: every frame is drawn until it ends (render()), data or not
    this.controls.addEventListener('start', () => {
      if (!this.dragging) this._dragSinceMs = performance.now();
      this.dragging = true;
    });
    this.controls.addEventListener('end', () => {
      if (this.dragging) this._dragMs += performance.now() - this._dragSinceMs;
      this.dragging = false;
      this._needsRender = true; // (damping may still turn it a little: controls.update() says so)
    });

    this.output = inWorker
      ? new WorkerOutput(this, renderScale, early, (why) => this._fallBackToPage(why))
      : new PageOutput(this, renderScale);
    /** The board, the ghost and the labels (view-content.js): the frame loop and ghost.js write them. */
    this.content = buildViewContent(this.enu, { anisotropy: this.output.anisotropy });

    // Framing shift (three.js coordinates) and dolly factor: non-zero while a second (ghost) board
    // stands beside the main one, so the pair is centred (see frameOffset()).
    this._shift = new Vector3();
    this._dolly = 1;
    this._tmp = new Vector3();
    this.resetView();

    this._resize = this._resize.bind(this);
    new ResizeObserver(this._resize).observe(container);
    this._resize();
  }

  _makeCanvas(label, canvas = document.createElement('canvas')) {
    canvas.setAttribute('data-testid', 'view3d');
    canvas.setAttribute('role', 'img');
    canvas.setAttribute('aria-label', label);
    const input = (e) => {
      if (this._inputMs === null && (e.type === 'wheel' || e.buttons !== 0)) this._inputMs = e.timeStamp;
    };
    canvas.addEventListener('pointermove', input, { passive: true });
    canvas.addEventListener('wheel', input, { passive: true });
    // the keyboard reaches the view (Tab) and turns it: arrows by 10°, R or Home back to the default
    canvas.tabIndex = 0;
    canvas.setAttribute('aria-keyshortcuts', 'ArrowLeft ArrowRight ArrowUp ArrowDown R Home');
    canvas.title = 'drag (or arrow keys) to turn, wheel to zoom; R resets the view';
    canvas.addEventListener('keydown', (e) => {
      const step = (10 * Math.PI) / 180;
      const turns = { ArrowLeft: [-step, 0], ArrowRight: [step, 0], ArrowUp: [0, -step], ArrowDown: [0, step] };
      if (turns[e.key]) this.turnBy(...turns[e.key]);
      else if (e.key === 'r' || e.key === 'R' || e.key === 'Home') this.resetView();
      else return;
      e.preventDefault(); // (no page scroll while the view has the keys)
    });
    return canvas;
  }

  /** Turn the camera about the target: azimuth about the vertical, polar towards / from the top (rad). */
  turnBy(dAzimuth, dPolar) {
    const target = this.controls.target;
    const off = this._tmp.copy(this.camera.position).sub(target);
    const s = (this._spherical ??= new Spherical()).setFromVector3(off);
    s.theta += dAzimuth;
    s.phi = Math.min(Math.PI - 0.05, Math.max(0.05, s.phi + dPolar));
    off.setFromSpherical(s);
    this.camera.position.copy(target).add(off);
    this.controls.update();
    this._needsRender = true;
  }

  /** Where the view draws now: 'worker' or 'page'. */
  get renderMode() {
    return this.output instanceof WorkerOutput ? 'worker' : 'page';
  }

  /** The worker could not draw (no WebGL there, it did not load): a fresh canvas, drawn in the page. */
  _fallBackToPage(why) {
    console.warn(`imuscope: the 3D view draws in the page (the render worker failed: ${why})`);
    const old = this.canvas;
    this.canvas = this._makeCanvas(old.getAttribute('aria-label'));
    old.replaceWith(this.canvas);
    this.controls.disconnect();
    this.controls.connect(this.canvas);
    this.canvas.style.touchAction = 'pan-y'; // (connect sets none)
    this.output = new PageOutput(this, this.renderScale);
    this._resize();
    this._needsRender = true;
  }

  /** The container's size in CSS pixels (at least 1 x 1). */
  size() {
    return { w: Math.max(1, this.container.clientWidth), h: Math.max(1, this.container.clientHeight) };
  }

  resetView() {
    const cam = this.camera.position;
    const target = this.controls.target;
    enuToThree(...DEFAULT_TARGET_ENU, target);
    enuToThree(...DEFAULT_CAMERA_ENU, cam);
    cam.sub(target).multiplyScalar(this._dolly).add(target).add(this._shift);
    target.add(this._shift);
    this.camera.up.set(0, 1, 0);
    this.controls.update();
    this._needsRender = true;
  }

  /**
   * Frame the main board plus an object at `offsetEnu` (mm) beside it, or the board alone (null):
   * pans camera and target by half the offset and moves the camera back (or undoes both), keeping
   * the user's current viewing direction.
   */
  frameOffset(offsetEnu) {
    const shift = offsetEnu ? enuToThree(...offsetEnu, this._tmp).multiplyScalar(0.5) : this._tmp.set(0, 0, 0);
    const dolly = offsetEnu ? PAIR_DOLLY : 1;
    const cam = this.camera.position;
    const target = this.controls.target;
    const k = dolly / this._dolly;
    cam.sub(target).multiplyScalar(k);
    target.sub(this._shift).add(shift);
    cam.add(target);
    this._shift.copy(shift);
    this._dolly = dolly;
    this.controls.update();
    this._needsRender = true;
  }

  _resize() {
    const { w, h } = this.size();
    this.output.resize(w, h);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this._needsRender = true;
  }

  /** Your own object (custom-object.js parts, turned by orientation {forward, up}) in place of the
   * board, or the board again (null), in the page's model and where it draws. */
  setObject(parts, orientation) {
    setCustomObject(this.content, parts ? buildCustomObject(parts, orientation) : null);
    this.content.customName = parts ? parts.name : null;
    this.output.setObject(parts, orientation);
    this._object = parts ? { parts, orientation } : null;
    this._needsRender = true;
  }

  /** The world's axes and compass letters in display frame `frame` (ENU, NED, NWU), here and where it draws. */
  setDisplayFrame(frame) {
    setWorldFrame(this.world, frame);
    this.output.setFrame(this.world.frame);
    this._needsRender = true;
  }

  /** The picture is out of date (an object in the scene changed): render() draws the next frame. */
  invalidate() {
    this._needsRender = true;
  }

  /**
   * Draws a frame (in the worker: posts its pose); with `renderOnChange` set (the dashboard does), only
   * when the picture changed: the camera moved (a drag, its damping, a reset), the size changed, or
   * invalidate() was called. A frame not drawn costs nothing (no WebGL work, no read-back for a
   * software compositor) and the canvas keeps its last picture. Returns whether it drew.
   */
  render() {
    const moved = this.controls.update();
    if (this.renderOnChange && !moved && !this._needsRender && !this.dragging) return false;
    this._needsRender = false;
    const inputMs = this._inputMs;
    this._inputMs = null;
    this.output.draw(inputMs);
    return true;
  }

  /** A picture is on screen (`nowMs`: the frame after it began), answering the input events at `inputsMs`. */
  _pictureShown(nowMs, inputsMs) {
    if (this.firstPictureMs === null) {
      this.firstPictureMs = nowMs;
      this.onFirstPicture();
    }
    for (const ms of inputsMs) if (this._latencies.length < MAX_LATENCIES) this._latencies.push(nowMs - ms);
    if (this.dragging) this._dragPictures++;
  }

  /** Since resetDragStats(): {input_to_picture_ms: [...] (each drag or wheel event's wait for the
   * picture that showed it), pictures (shown while dragging), drag_s (time spent dragging)}. */
  dragStats() {
    const dragMs = this._dragMs + (this.dragging ? performance.now() - this._dragSinceMs : 0);
    return { input_to_picture_ms: [...this._latencies], pictures: this._dragPictures, drag_s: dragMs / 1000 };
  }

  resetDragStats() {
    this._latencies = [];
    this._dragPictures = 0;
    this._dragMs = 0;
    if (this.dragging) this._dragSinceMs = performance.now();
  }

  /** What the output drew last (a Promise): {mode, ready, software, render_scale, frames, draw_ms,
   * board_q, ghost_q, labels}, the quaternions in wire order. */
  drawnReport() {
    return { ...this.output.report(), first_picture_ms: this.firstPictureMs };
  }
}
