// Wiring and the frame loop. The WebSocket handler only writes DashboardState; everything visible is
// updated here, once per animation frame (renderer.setAnimationLoop).

import { DashboardState } from './state.js';
import { Connection } from './connection.js';
import { Scene3D } from './scene.js';
import { createBoardModel } from './board-model.js';
import { Charts } from './charts.js';
import { Readouts } from './readouts.js';
import { Controls } from './controls.js';
import { Ghost, GHOST_OFFSET_ENU } from './ghost.js';
import { Health } from './health.js';
import { CalibrationPanel } from './calibration-panel.js';
import { Timeline } from './timeline.js';
import { RecordingsPanel } from './recordings-panel.js';
import { setThreeQuaternionFromWire, wireArrayFromThreeQuaternion } from './frames.js';

const params = new URLSearchParams(window.location.search);
// 3D render resolution relative to CSS pixels (never above 1: hi-dpi screens don't multiply the cost).
// ?scale=0.5..1 forces it; by default it is 1, or 0.5 when WebGL runs in software (SwiftShader, e.g.
// headless Chromium), where every frame's pixels are also read back for software compositing.
const scaleParam = Number(params.get('scale'));
const renderScale = Number.isFinite(scaleParam) && scaleParam > 0 ? Math.min(1, Math.max(0.25, scaleParam)) : 'auto';

const state = new DashboardState();
const view = new Scene3D(document.getElementById('view3d'), { renderScale });
const board = createBoardModel({ anisotropy: view.softwareRenderer ? 1 : 4 });
view.addBoard(board);
const charts = new Charts(document.getElementById('charts'), state);
const readouts = new Readouts(document.body, state);
// ?mqtt=ws://BROKER:PORT: a read-only view through a broker (the mqtt package is loaded only then)
const connection = params.has('mqtt')
  ? (await import('./mqtt-connection.js')).mqttConnectionFromPage(state)
  : new Connection(state);
const ghost = new Ghost(board, view.enu, state, (shown) => view.frameOffset(shown ? GHOST_OFFSET_ENU : null));
const controls = new Controls(document.body, state, connection, view);
const health = new Health(document.querySelector('[data-testid="health"]'), state);
const calibration = new CalibrationPanel(document.body, state, (msg) => connection.send(msg));
const timeline = new Timeline(document.querySelector('[data-testid="timeline"]'), state, connection);
const recordings = new RecordingsPanel(document.body, state, (msg) => connection.send(msg));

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

const wireQ = { w: 1, x: 0, y: 0, z: 0 };
let shownSampleVersion = -1;
let shownSeq = null;
function frame(nowMs) {
  frameTimes[frameHead] = nowMs;
  frameHead = (frameHead + 1) % FRAME_SLOTS;
  frameCount++;

  if (state.sampleVersion !== shownSampleVersion && state.hasSample) {
    const q = state.q;
    wireQ.w = q[0]; wireQ.x = q[1]; wireQ.y = q[2]; wireQ.z = q[3];
    setThreeQuaternionFromWire(board.quaternion, wireQ);
    shownSampleVersion = state.sampleVersion;
    shownSeq = state.seq;
  }
  state.updateRate(nowMs);
  ghost.update();
  view.render();
  charts.update();
  readouts.update(nowMs);
  controls.update();
  health.update();
  calibration.update();
  timeline.update();
  recordings.update();
}
view.renderer.setAnimationLoop(frame);

connection.start();

// Test hooks.
window.imuscope = {
  /** [w, x, y, z] of the rendered board object now (its quaternion inside the ENU root). */
  boardQuaternion: () => wireArrayFromThreeQuaternion(board.quaternion),
  /** Frames rendered in the last second. */
  fps: () => measuredFps(),
  samplesReceived: () => state.samplesReceived,
  lastSeq: () => state.lastSeq,
  /** seq of the sample currently shown by the 3D view. */
  shownSeq: () => shownSeq,
  droppedSamples: () => state.dropped,
  connectionState: () => state.connection,
  sampleRate: () => state.rateHz,
  /** Copy of the newest sample's decoded fields. */
  latest: () => ({
    seq: state.seq, t: state.t, rx: state.rx, q: [...state.q], euler_deg: { ...state.euler },
    accel_mps2: [...state.accel], gyro_radps: [...state.gyro], mag_uT: [...state.mag],
  }),
  hello: () => state.hello,
  chartSetDataCalls: () => charts.setDataCalls,
  tare: () => connection.send({ type: 'tare' }),
  untare: () => connection.send({ type: 'untare' }),
  resetView: () => view.resetView(),
  /** [w, x, y, z] of the ghost board (compare filter), or null when it is hidden. */
  ghostQuaternion: () => ghost.quaternion(),
  /** Angle between the two filters from the newest sample (deg), null when not comparing. */
  compareAngle: () => (state.compare !== null && Number.isFinite(state.angleDeg) ? state.angleDeg : null),
  /** Current filter / comparison / saved calibration summary, as the gateway last said. */
  config: () => ({ filters: state.filters, filter: state.filter, compare: state.compare, calibration: state.calibration }),
  setFilter: (name) => controls.setFilter(name),
  setCompare: (name) => controls.setCompare(name ?? null),
  /** Filter health as shown: {mode, accel_rejected, mag_disturbed, at_rest, gyro_bias_dps} (null parts when unknown). */
  health: () => ({
    mode: state.healthMode, accel_rejected: state.hasHealth ? state.accelRejected : null,
    mag_disturbed: state.hasHealth ? state.magDisturbed : null, at_rest: state.hasHealth ? state.atRest : null,
    gyro_bias_dps: state.gyroBiasDps.every(Number.isFinite) ? [...state.gyroBiasDps] : null,
  }),
  /** Calibration run: {state, step, progress, message, quality, summary}. */
  calibrationRun: () => {
    const c = state.cal;
    return { state: c.state, step: c.step, progress: c.progress, message: c.message, quality: c.quality, summary: c.summary };
  },
  /** Points drawn in the calibration panel's sweep view now (0 while the panel / the view is hidden). */
  calibrationPoints: () => calibration.pointsShown(),
  openCalibration: (open = true) => calibration.setOpen(open),
  calibrate: (action, step) => connection.send(action === 'start' ? { type: 'calibrate', action, step } : { type: 'calibrate', action }),
  /** The running recording as shown: {state, name, format, durationS, rows, bytes, error}. */
  recording: () => ({ ...state.recording }),
  openRecordings: (open = true) => recordings.setOpen(open),
  /** Deletes a recording without asking (the button asks first). */
  deleteRecording: (name) => recordings.remove(name, true),
  /** The replay's timeline as the gateway last said ({state, t_s, start_s, end_s, speed, loop}), null if no replay. */
  timeline: () => (state.timeline ? { ...state.timeline } : null),
  /** Sends a replay_control ({action, t_s | speed | loop}). */
  replayControl: (fields) => timeline.send(fields),
  /** What the chart's cursor shows ({t_s, values: {column: value}}), null when it is off the chart. */
  cursorValues: (id) => charts.cursorValues(id),
  /** Client coordinates of time t on chart id (hover there to put the cursor on it). */
  chartPoint: (id, tS) => charts.pointAt(id, tS),
  /** The charts' zoomed time range [min, max] s, or null. */
  chartZoom: () => (charts.zoom ? [...charts.zoom] : null),
  resetChartZoom: () => charts.resetZoom(),
  disconnect: () => connection.stop(),
  connect: () => { if (connection.stopped) connection.start(); },
  // for debugging in the console
  _internals: { state, view, board, charts, connection, ghost, controls, health, calibration, recordings, timeline },
};
