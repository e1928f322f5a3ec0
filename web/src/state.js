// Dashboard state: written by the reducers (reducers/*.js, one per concern) that the one dispatcher
// (dispatch.js) feeds with the messages the connection receives; read by the frame loop (main.js).
// Nothing here touches the DOM or the renderer. Buffers are preallocated and mutated in place.
// One sub-state per concern: link (the page's link to the gateway), source, config (filters, tare),
// compared (the comparison filter's output), health, cal, recording, replay; the latest sample, its counters,
// the chart ring and the rate at the top. Each concern's `version` bumps when it changed.

import { initialLink } from './reducers/link.js';
import { initialSource } from './reducers/source.js';
import { initialConfig } from './reducers/config.js';
import { initialCompared } from './reducers/compared.js';
import { initialHealth } from './reducers/health.js';
import { initialCalibration } from './reducers/calibration.js';
import { initialRecording } from './reducers/recording.js';
import { initialReplay } from './reducers/replay.js';
import { initialMarkers } from './reducers/markers.js';
import { initialLatest } from './reducers/latest.js';
import { initialChart } from './reducers/chart.js';
import { unshownText } from './wording.js';

export { CHART_COLUMNS, CHART_WINDOW_S, CHART_MAX_POINTS_PER_S } from './reducers/chart.js';
export { MAX_CAL_POINTS, MAX_CAL_MISSING } from './reducers/calibration.js';

const RATE_SNAPSHOT_MS = 100;
const RATE_SPAN_MS = 1000;
const MAX_PLAUSIBLE_RATE_HZ = 20000; // above it, sensor time must have jumped: count arrivals instead
const RATE_SLOTS = 16;
// The rate is said once RATE_MIN_SPAN_S of sensor time of live samples is behind it (a late joiner's
// history and the first batch after it are no rate); by arrival time only over RATE_MIN_WALL_S.
const RATE_MIN_SPAN_S = 0.3;
const RATE_MIN_WALL_S = 0.5;
const MAX_MESSAGES = 20; // toasts kept (toasts.js shows the newest few)
const UNSHOWN_NOTE_EVERY_MS = 1000; // a flood of bad messages renews its toast at most this often

export class DashboardState {
  constructor() {
    this.link = initialLink(); // connection, reach, hello, role, shared, viewers
    this.source = initialSource(); // state, detail, description, kind, counters
    this.config = initialConfig(); // filters, filter, compare, calibration, filterName, tareYawDeg
    this.compared = initialCompared(); // the comparison filter's q, angleDeg
    this.health = initialHealth(); // the filters' flags and the gyro bias
    Object.assign(this, initialCalibration()); // cal, calPoints, calMissing and their counts and versions
    this.recording = initialRecording();
    this.replay = initialReplay(); // timeline, curves
    this.markers = initialMarkers(); // the replay's markers (markers.js draws them on the timeline)
    Object.assign(this, initialLatest()); // q, euler, accel, gyro, mag, t, rx, seq; samplesReceived, dropped, lastSeq
    Object.assign(this, initialChart()); // ring

    // The world frame the page shows its readouts, charts and world axes in (display-frame.js; the wire's
    // is ENU): set by frame-choice.js, read by the chart reducer, readouts.js and charts.js.
    this.displayFrame = 'ENU';
    this.displayFrameVersion = 0;
    this.messages = []; // {kind: 'error'|'info', text, topic, atMs}: the toasts (toasts.js); one per topic
    this.uiVersion = 0; // bumps when connection/source/tare text may have changed
    // Messages not shown (refused by the protocol's rules, or a part of the page failed on them).
    this.unshown = { count: 0, last: '', logged: new Set(), notedAtMs: -Infinity };

    // Rate: snapshots of (arrival ms, samplesReceived, sensor t) every RATE_SNAPSHOT_MS.
    this._rateNow = new Float64Array(RATE_SLOTS);
    this._rateCount = new Float64Array(RATE_SLOTS);
    this._rateT = new Float64Array(RATE_SLOTS);
    this._rateHead = 0;
    this._rateFilled = 0;
    this._rateCountAtReset = 0;
    this.rateHz = NaN; // NaN: not known yet
  }

  /** Measure the rate afresh (a hello, a history, a source swap: what came before is not live). */
  resetRate() {
    this._rateHead = 0;
    this._rateFilled = 0;
    this._rateCountAtReset = this.samplesReceived;
    this.rateHz = NaN;
  }

  /** Readouts and charts in display frame `name` (ENU, NED, NWU): the charts start afresh in it. */
  setDisplayFrame(name) {
    if (this.displayFrame === name) return;
    this.displayFrame = name;
    this.displayFrameVersion++;
    this.ring.clear();
    this.chartLastT = -Infinity;
    this.uiVersion++;
  }

  setConnection(c) {
    if (this.link.connection !== c) {
      this.link.connection = c;
      this.uiVersion++;
    }
  }

  /** A toast. A note on the same `topic` (default: its text) replaces the older one. */
  note(kind, text, topic = text) {
    const i = this.messages.findIndex((m) => m.topic === topic);
    if (i >= 0) this.messages.splice(i, 1);
    this.messages.push({ kind, text, topic, atMs: performance.now() });
    if (this.messages.length > MAX_MESSAGES) this.messages.shift();
    this.uiVersion++;
  }

  /**
   * A message the page could not show: the wire check refused it, or a reducer or a view threw on it.
   * The page goes on; the console hears of each kind once, the toast says it in plain words.
   * @param {string} kind  what failed (`hello refused`, `the calibration panel`, ...): logged once each
   * @param {string} detail  what was wrong
   */
  noteUnshown(kind, detail, err = undefined) {
    const u = this.unshown;
    u.count++;
    u.last = detail;
    if (!u.logged.has(kind)) {
      u.logged.add(kind);
      console.warn(`imuscope: a message could not be shown (${kind}): ${detail}`, ...(err ? [err] : []));
    }
    const now = performance.now();
    if (now - u.notedAtMs < UNSHOWN_NOTE_EVERY_MS) return;
    u.notedAtMs = now;
    this.note('error', unshownText(detail), 'unshown');
  }

  /** The link to the gateway: 'ok' | 'unreachable' | 'invalid' (sinceMs: when it stopped being ok). */
  setReach(reachState, what = this.link.reach.what, sinceMs = Date.now()) {
    const r = this.link.reach;
    if (r.state === reachState && r.what === what) return;
    if (reachState === 'ok') r.sinceMs = NaN;
    else if (r.state === 'ok') r.sinceMs = sinceMs;
    r.state = reachState;
    r.what = what;
    if (reachState !== 'ok') this.setConnection(reachState);
    this.uiVersion++;
    this.health.version++;
  }

  /** Nothing shown from the gateway is current: its link is down or refused. */
  get stale() {
    return this.link.reach.state !== 'ok';
  }

  /** Called from the frame loop: updates rateHz (received samples per second of sensor time). */
  updateRate(nowMs) {
    const last = (this._rateHead + RATE_SLOTS - 1) % RATE_SLOTS;
    if (this._rateFilled > 0 && nowMs - this._rateNow[last] < RATE_SNAPSHOT_MS) return;
    const h = this._rateHead;
    this._rateNow[h] = nowMs;
    this._rateCount[h] = this.samplesReceived;
    this._rateT[h] = this.t;
    this._rateHead = (h + 1) % RATE_SLOTS;
    if (this._rateFilled < RATE_SLOTS) this._rateFilled++;

    // Oldest snapshot no older than RATE_SPAN_MS (plus one slot of slack).
    let k = h;
    for (let n = 1; n < this._rateFilled; n++) {
      const i = (h + RATE_SLOTS - n) % RATE_SLOTS;
      if (nowMs - this._rateNow[i] > RATE_SPAN_MS + RATE_SNAPSHOT_MS / 2) break;
      k = i;
    }
    if (k === h) return;
    const dCount = this.samplesReceived - this._rateCount[k];
    const dT = this.t - this._rateT[k];
    const dNow = (nowMs - this._rateNow[k]) / 1000;
    if (dCount <= 0) {
      // nothing came for a while: a stop (but no live sample yet since a reset is "not known yet", and a
      // short gap, or the page itself busy, is no stop)
      if (dNow >= RATE_MIN_WALL_S && this.samplesReceived > this._rateCountAtReset) this.rateHz = 0;
      return;
    }
    // Sensor time gives the exact source rate, also while a link catches up in a burst or a replay
    // runs faster; arrival time is the fallback after a time reset (sensor time went back) or a jump.
    const bySensorTime = dT > 0 ? dCount / dT : Infinity;
    if (bySensorTime <= MAX_PLAUSIBLE_RATE_HZ) {
      if (dT >= RATE_MIN_SPAN_S) this.rateHz = bySensorTime;
    } else if (dNow >= RATE_MIN_WALL_S) {
      this.rateHz = dCount / dNow;
    }
  }
}
