// Wiring and the frame loop. The WebSocket handler only writes DashboardState; everything visible is
// updated here, once per animation frame; the 3D view's drawing runs in its render worker (scene.js).

import { CHART_WINDOW_S, DashboardState } from './state.js';
import { Connection } from './connection.js';
import { Scene3D } from './scene.js';
import { viewOptionsFromUrl } from './render-worker-start.js';
import { Charts } from './charts.js';
import { Readouts } from './readouts.js';
import { Controls } from './controls.js';
import { Ghost, GHOST_OFFSET_ENU } from './ghost.js';
import { Health } from './health.js';
import { CalibrationPanel } from './calibration-panel.js';
import { Timeline } from './timeline.js';
import { MarkerDrop, MarkerTimeline } from './markers.js';
import { RecordingsPanel } from './recordings-panel.js';
import { DevicePanel } from './device-panel.js';
import { NoiseSettingsPanel } from './noise-settings-panel.js';
import { SpectrumChart } from './spectrum-chart.js';
import { ObjectPanel } from './object-panel.js';
import { FrameChoice } from './frame-choice.js';
import { setThreeQuaternionFromWire } from './frames.js';
import { FrameProfile } from './frame-profile.js';
import { Toasts } from './toasts.js';
import { LinkStatus } from './link-status.js';
import { installTestHooks } from './test-hooks.js';

const MAIN_MODULE_MS = performance.now(); // this module's graph loaded (the first-picture figures)
const params = new URLSearchParams(window.location.search);
// 3D render resolution: the device's pixel ratio (at most 3; view-world.js viewPixelRatio) times the
// render scale. ?scale=0.25..1 forces the scale; by default it is 1, or 0.5 when WebGL runs in software
// (SwiftShader, e.g. headless Chromium; the device ratio then counts up to 2), where every frame's
// pixels are also read back for software compositing.
// The 3D view draws in a worker where the browser can (scene.js); ?render=page draws it in the page.
const { renderScale, render } = viewOptionsFromUrl();

const state = new DashboardState();
// "connecting…" over the view until its first picture is on screen (the worker's default view)
const viewStarting = document.querySelector('[data-testid="view3d-starting"]');
const view = new Scene3D(document.getElementById('view3d'), { renderScale, render,
  onFirstPicture: () => { viewStarting.hidden = true; },
  label: '3D view: the board in its orientation, its sensor axes x y z, '
    + 'the ground grid and the world axes East North Up; drag to turn the view, scroll to zoom' });
const board = view.content.board;
const charts = new Charts(document.getElementById('charts'), state);
const readouts = new Readouts(document.body, state);
// ?mqtt=ws://BROKER:PORT: a read-only view through a broker (the mqtt package is loaded only then)
const connection = params.has('mqtt')
  ? (await import('./mqtt-connection.js')).mqttConnectionFromPage(state)
  : new Connection(state);
const ghost = new Ghost(view.content, state, (shown) => view.frameOffset(shown ? GHOST_OFFSET_ENU : null));
const controls = new Controls(document.body, state, connection, view);
const health = new Health(document.querySelector('[data-testid="health"]'), state);
const toasts = new Toasts(document.querySelector('[data-testid="messages"]'), state);
const linkStatus = new LinkStatus(document.querySelector('[data-testid="link-overlay"]'), state, connection);
const calibration = new CalibrationPanel(document.body, state, (msg) => connection.send(msg));
const timeline = new Timeline(document.querySelector('[data-testid="timeline"]'), state, connection);
const recordings = new RecordingsPanel(document.body, state, (msg) => connection.send(msg));
const markerDrop = new MarkerDrop(document.body, state, (msg) => connection.send(msg));
const markerTimeline = new MarkerTimeline(document.querySelector('[data-testid="timeline"]'), state, timeline);
new DevicePanel(document.body, state, connection); // draws itself on the next animation frame
new NoiseSettingsPanel(document.body, connection); // the device's noise settings, with the operator's undo
// the optional live spectrum chart (off until its toggle or ?spectrum=SENSOR); its ms go to the frame profile
new SpectrumChart(document.getElementById('charts'), connection, (ms) => profile.add('spectrum', ms));
const objectPanel = new ObjectPanel(document.getElementById('view3d'), view);
new FrameChoice(document, state, view); // ENU / NED / NWU for what a person reads

// fps over the last second: timestamps of recent frames in a small ring.
const FRAME_SLOTS = 256;
const frameTimes = new Float64Array(FRAME_SLOTS);
let frameHead = 0;
let frameCount = 0;
function measuredFps(nowMs = performance.now()) {
  let n = 0;
  for (let i = 1; i <= Math.min(frameCount, FRAME_SLOTS); i++) {
    const t = frameTimes[(frameHead - i + FRAME_SLOTS) % FRAME_SLOTS];
    if (nowMs - t > 1000) break;
    n++;
  }
  return n;
}

// Where the time goes (frameBudget() below): the 3D render, each chart's redraw, the readouts and
// panels, and the message handling (parse + state) between frames.
const profile = new FrameProfile();

// The 3D view draws only when its picture changes (Scene3D.renderOnChange): the board turned by more
// than REDRAW_ANGLE_DEG since the last drawn frame (less moves its corners by under 0.3 CSS px), the
// ghost is shown, the gateway's config / source / labels may have changed, the camera moved; and at
// least every SAFETY_REDRAW_MS for anything else in the scene.
const REDRAW_ANGLE_DEG = 0.1;
const REDRAW_COS_HALF = Math.cos((REDRAW_ANGLE_DEG * Math.PI) / 180 / 2);
const SAFETY_REDRAW_MS = 250;
view.renderOnChange = true;
const drawnQ = [1, 0, 0, 0];
let drawnUiVersion = -1;
let drawnConfigVersion = -1;
let framesDrawn3d = 0;
let lastDrawMs = -Infinity;

// The numbers change with every sample; 20 times a second is as fast as anyone reads them, and each
// change costs the page a style, layout and paint of the readouts.
const READOUTS_EVERY_MS = 50;
let lastReadoutsMs = -Infinity;

const wireQ = { w: 1, x: 0, y: 0, z: 0 };
let shownSampleVersion = -1;
let shownSeq = null;
/** The newest sample onto the board; the rate; the ghost. */
function showSample(nowMs) {
  if (state.sampleVersion !== shownSampleVersion && state.hasSample) {
    const q = state.q;
    wireQ.w = q[0]; wireQ.x = q[1]; wireQ.y = q[2]; wireQ.z = q[3];
    setThreeQuaternionFromWire(board.quaternion, wireQ);
    shownSampleVersion = state.sampleVersion;
    shownSeq = state.seq;
    if (Math.abs(q[0] * drawnQ[0] + q[1] * drawnQ[1] + q[2] * drawnQ[2] + q[3] * drawnQ[3]) < REDRAW_COS_HALF) {
      drawnQ[0] = q[0]; drawnQ[1] = q[1]; drawnQ[2] = q[2]; drawnQ[3] = q[3];
      view.invalidate();
    }
  }
  state.updateRate(nowMs);
  if (!viewStarting.hidden) { // connected before the view's first picture: say what it still waits for
    const text = state.link.connection === 'connected' ? 'drawing the 3D view…' : 'connecting…';
    if (viewStarting.textContent !== text) viewStarting.textContent = text;
  }
  ghost.update();
}
function draw3d(nowMs) {
  if (ghost.visible || state.uiVersion !== drawnUiVersion || state.config.version !== drawnConfigVersion
      || nowMs - lastDrawMs > SAFETY_REDRAW_MS) view.invalidate();
  if (view.render()) {
    lastDrawMs = nowMs;
    drawnUiVersion = state.uiVersion;
    drawnConfigVersion = state.config.version;
    framesDrawn3d++;
  }
}
function updateReadouts(nowMs) {
  if (nowMs - lastReadoutsMs >= READOUTS_EVERY_MS) {
    lastReadoutsMs = nowMs;
    readouts.update(nowMs);
  }
}
// The parts of the page the frame updates after the 3D view and the charts, each on its own: one that
// throws (a value it cannot show) is noted and the others, and the next frames, go on.
const PANELS = [
  ['the readouts', updateReadouts], ['the controls', () => controls.update()], ['the health chips', () => health.update()],
  ['the messages', (nowMs) => toasts.update(nowMs)], ['the link status', () => linkStatus.update()],
  ['the calibration panel', () => calibration.update()], ['the timeline', () => timeline.update()],
  ['the recordings panel', () => recordings.update()],
  ['the markers', () => { markerDrop.update(); markerTimeline.update(); }],
];
/** One part of the frame, isolated: a failure is noted (once in the console) and the frame goes on. */
function run(part, update, nowMs) {
  try {
    update(nowMs);
  } catch (err) {
    state.noteUnshown(part, `${part} failed on it: ${err && err.message}`, err);
  }
}
function frame(nowMs) {
  frameTimes[frameHead] = nowMs;
  frameHead = (frameHead + 1) % FRAME_SLOTS;
  frameCount++;

  run('the board', showSample, nowMs);
  const t0 = performance.now();
  run('the 3D view', draw3d, nowMs);
  const t1 = performance.now();
  run('the charts', () => charts.update(), nowMs); // the charts' own drawing runs after this callback, timed by their draw hooks
  const t2 = performance.now();
  for (let i = 0; i < PANELS.length; i++) run(PANELS[i][0], PANELS[i][1], nowMs);
  const t3 = performance.now();
  profile.add('3d render', t1 - t0);
  profile.add('charts update', t2 - t1);
  profile.add('readouts and panels', t3 - t2);
  profile.frame(nowMs);
}

let firstMessageMs = null; // page time the first message from the gateway was handled (the first-picture figures)
connection.onMessageTimed = (ms) => {
  firstMessageMs ??= performance.now();
  profile.add('messages', ms);
};
const chartDrawTotals = () => Object.fromEntries(charts.charts.map((c) => [`chart ${c.spec.id}`, c.timing.ms]));
let framesDrawn3dAtReset = 0;
let drawnAtReset = { frames: 0, draw_ms: 0 };
function resetFrameBudget() {
  profile.reset();
  framesDrawn3dAtReset = framesDrawn3d;
  for (const [part, total] of Object.entries(chartDrawTotals())) profile.baseline(part, total);
  drawnAtReset = view.drawnReport();
  view.resetDragStats();
}
/** The page's frame budget since the reset, and the 3D view's drawing where it ran (view_3d: in the
 * render worker its frames and JavaScript are not part of the page's). */
function frameBudget() {
  const budget = { ...profile.snapshot(chartDrawTotals()), frames_3d_drawn: framesDrawn3d - framesDrawn3dAtReset };
  const now = view.drawnReport();
  const frames = now.frames - drawnAtReset.frames;
  budget.view_3d = { mode: now.mode, software: now.software, render_scale: now.render_scale, pixel_ratio: now.pixel_ratio ?? null, frames,
    fps: budget.seconds > 0 ? frames / budget.seconds : 0,
    ms_per_drawn_frame: frames > 0 ? (now.draw_ms - drawnAtReset.draw_ms) / frames : 0,
    first_picture_ms: now.first_picture_ms, worker_started_ms: now.worker_started_ms ?? null,
    worker_loaded_ms: now.worker_loaded_ms ?? null, worker_ready_ms: now.worker_ready_ms ?? null,
    first_draw_ms: now.first_draw_ms ?? null, first_message_ms: firstMessageMs, main_module_ms: MAIN_MODULE_MS,
    ...view.dragStats() };
  return budget;
}
function loop(nowMs) {
  requestAnimationFrame(loop); // first: nothing in this frame can stop the next one
  frame(nowMs);
}
requestAnimationFrame(loop);

connection.start();

// ?benchmark=S: once the charts hold a whole window (CHART_WINDOW_S of sensor time: the steady state),
// measure S seconds and print the frame budget to the console as one line 'imuscope-benchmark {json}'
// (python -m benchmarks dashboard reads it from the browser's log: nothing attached to the page while it
// measures).
const benchmarkS = Number(params.get('benchmark'));
if (Number.isFinite(benchmarkS) && benchmarkS > 0 && benchmarkS <= 3600) { // (a longer timer fires at once)
  const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
  (async () => {
    while (!state.hasSample) await sleep(100);
    const firstT = state.t;
    // &warmup=S: seconds of sensor time before measuring (default: a whole chart window)
    const warmup = params.has('warmup') ? Math.max(0, Number(params.get('warmup')) || 0) : CHART_WINDOW_S;
    while (!(state.t - firstT >= warmup) || view.firstPictureMs === null) await sleep(100);
    resetFrameBudget();
    console.log('imuscope-benchmark-measuring');
    const fromT = state.t;
    await sleep(benchmarkS * 1000);
    const budget = frameBudget();
    budget.sensor_time_s = [fromT, state.t];
    budget.viewport = [window.innerWidth, window.innerHeight];
    budget.samples_received = state.samplesReceived;
    budget.dropped = state.dropped;
    console.log(`imuscope-benchmark ${JSON.stringify(budget)}`);
  })();
}

// the controls were inert (dimmed, neither clickable nor focusable) until their handlers were here:
// the page's modules load after the 3D view's first picture (dashboard-start.js)
for (const el of document.querySelectorAll('[data-until-ready]')) {
  el.inert = false;
  delete el.dataset.untilReady;
}

installTestHooks({
  state, view, board, charts, readouts, connection, ghost, controls, health, calibration, recordings, timeline, profile, objectPanel,
  fps: () => measuredFps(),
  frameBudget: () => frameBudget(),
  resetFrameBudget: () => resetFrameBudget(),
  drawnView: () => view.drawnReport(),
  shownSeq: () => shownSeq,
});
