// Dashboard state: written by the WebSocket handler (connection.js), read by the frame loop (main.js).
// Nothing here touches the DOM or the renderer. Buffers are preallocated and mutated in place.
// One sub-state per concern: link (the page's link to the gateway), source, config (filters, tare),
// compared (the comparison filter's output), health, cal, recording, replay; the latest sample, its counters,
// the chart ring and the rate at the top. Each concern's `version` bumps when it changed.

import { eulerDegFromWire } from './frames.js';

/** Chart columns, in ring order after the time column. One source of truth for charts.js. */
export const CHART_COLUMNS = [
  'qw', 'qx', 'qy', 'qz',
  'roll', 'pitch', 'yaw',
  'ax', 'ay', 'az',
  'gx', 'gy', 'gz',
  'mx', 'my', 'mz',
  'cmp', // angle between the main and the compare filter, deg (NaN when not comparing)
];

export const MAX_CAL_POINTS = 600; // mag sweep points the calibration message carries at most
export const MAX_CAL_MISSING = 200; // empty sphere regions (the gateway uses 100)
const RAD2DEG = 180 / Math.PI;

/**
 * Columnar ring buffer for uPlot: column 0 is time, the others are series. Every value is written
 * twice (at i and i + capacity), so the window in time order is always ONE contiguous subarray:
 * views() hands uPlot zero-copy Float64Array views, oldest first.
 */
export class ColumnRing {
  constructor(capacity, nColumns) {
    this.capacity = capacity;
    this.columns = Array.from({ length: nColumns }, () => new Float64Array(2 * capacity));
    this.head = 0; // next write position, in [0, capacity)
    this.count = 0;
    this.version = 0; // bumps on every change; charts redraw only when it moved
    this._views = new Array(nColumns);
  }

  clear() {
    this.head = 0;
    this.count = 0;
    this.version++;
  }

  /** Write one row; `row` is an array-like of nColumns numbers (NaN for "no value"). */
  push(row) {
    const i = this.head;
    const j = i + this.capacity;
    const cols = this.columns;
    for (let c = 0; c < cols.length; c++) {
      const v = row[c];
      cols[c][i] = v;
      cols[c][j] = v;
    }
    this.head = (i + 1) % this.capacity;
    if (this.count < this.capacity) this.count++;
    this.version++;
  }

  /** Zero-copy views of all columns, oldest first. The returned array is reused. */
  views() {
    const start = this.count < this.capacity ? 0 : this.head;
    const end = start + this.count;
    for (let c = 0; c < this.columns.length; c++) this._views[c] = this.columns[c].subarray(start, end);
    return this._views;
  }

  lastTime() {
    if (this.count === 0) return NaN;
    const i = (this.head + this.capacity - 1) % this.capacity;
    return this.columns[0][i];
  }
}

export const CHART_WINDOW_S = 10;
// At most this many chart points per second are kept (higher source rates are subsampled for the
// charts only; the 3D view and the readouts always use the newest sample).
export const CHART_MAX_POINTS_PER_S = 200;
const CHART_CAPACITY = Math.ceil(CHART_WINDOW_S * CHART_MAX_POINTS_PER_S * 1.2);
const CHART_MIN_DT_S = (1 / CHART_MAX_POINTS_PER_S) * 0.98;

const RATE_SNAPSHOT_MS = 100;
const RATE_SPAN_MS = 1000;
const MAX_PLAUSIBLE_RATE_HZ = 20000; // above it, sensor time must have jumped: count arrivals instead
const RATE_SLOTS = 16;
// The rate is said once RATE_MIN_SPAN_S of sensor time of live samples is behind it (a late joiner's
// history and the first batch after it are no rate); by arrival time only over RATE_MIN_WALL_S.
const RATE_MIN_SPAN_S = 0.3;
const RATE_MIN_WALL_S = 0.5;
const MAX_MESSAGES = 20; // toasts kept (toasts.js shows the newest few)
const CHART_RESTART_BACK_S = 0.5; // sensor time going back more than this: a restarted source

export class DashboardState {
  constructor() {
    // The page's link to the gateway (connection.js). connection, as data-testid="connection" shows it:
    // connecting | connected | reconnecting | lost | ended | disconnected | unreachable | invalid.
    // reach: 'ok', 'unreachable' (the socket closed, retrying, since sinceMs, wall clock) or 'invalid'
    // (the token was refused: no retrying); `what`: gateway | broker. role / shared / hello: the hello's.
    this.link = {
      connection: 'connecting', wsOpen: false, reach: { state: 'ok', sinceMs: NaN, what: 'gateway' },
      hello: null, role: 'operator', shared: false,
      viewers: NaN, // connections to the stream (stats.viewers), this page included
    };

    // The source (hello / status / `source`): its state (connected | lost | reconnected | ended | error),
    // description, kind (a replay offers "back to live"), the serial link counters of `stats`.
    this.source = { state: null, detail: '', description: '', kind: '', counters: null, version: 0 };

    // Filters (hello / config): available ones [{name, params}], current and comparison ({name, params}
    // | null: fused upstream / none), saved calibration summary (null: uncalibrated), the tare.
    // version bumps when any changed (or a request failed: the selects resync).
    this.config = {
      filters: [], filter: null, compare: null, calibration: null, filterName: '', tareYawDeg: 0, version: 0,
    };

    // The comparison filter's orientation (w, x, y, z) and the angle between the two (from samples).
    this.compared = { q: [1, 0, 0, 0], has: false, angleDeg: NaN };

    // Filter health: flags from the samples, gyro bias from stats.filter_health (see readFilterHealth).
    // mode: '9D' | '6D' | 'gyro' | null; heading: 'settling' | 'ok' | 'disturbed' | 'none' | null (an older
    // gateway: from mode); accelRejected / atRest null: this filter has no such detector; accelRejectedAtT:
    // sensor time of the last sample with accel_rejected (the chips hold it); compare: the comparison
    // filter's (samples' health2, readFilterHealth) | null. fromSamples: the latest sample carried the
    // flags (a `?fields=q` one carries none: then stats' filter_health and compare_health give them).
    this.health = {
      has: false, fromSamples: false, mode: null, heading: null, accelRejected: false, magDisturbed: false,
      atRest: false, warmingUp: false, accelRejectedAtT: -Infinity, compare: null, compareAccelRejectedAtT: -Infinity,
      gyroBiasDps: [NaN, NaN, NaN], version: 0,
    };

    // Calibration run (the `calibration` messages).
    this.cal = {
      state: 'idle', step: null, progress: 0, message: '', quality: null, summary: null,
      results: { gyro: null, accel: null, mag: null }, savedPath: null, unavailable: {}, faces: null,
      centre: [0, 0, 0], radius: NaN, // of the sweep points (uT): the sphere drawn around them
    };
    this.calPoints = new Float32Array(MAX_CAL_POINTS * 3);
    this.calPointCount = 0;
    this.calMissing = new Float32Array(MAX_CAL_MISSING * 3);
    this.calMissingCount = 0;
    this.calVersion = 0; // state / progress / message
    this.calPointsVersion = 0; // points / missing / sphere

    // Recording (the `recording` messages; a viewer's carry the state only).
    this.recording = {
      state: 'stopped', name: null, format: null, durationS: NaN, rows: NaN, bytes: NaN, error: null, version: 0,
    };

    // Replay timeline (the `timeline` messages; null: the stream is no replay) and the whole
    // recording's filter curves (`replay_curves`, after a filter switch or the first pass).
    // timeline: {state, t_s, start_s, end_s, speed, loop}; version bumps with it, curvesVersion with curves.
    this.replay = { timeline: null, version: 0, curves: null, curvesVersion: 0 };

    this.messages = []; // {kind: 'error'|'info', text, topic, atMs}: the toasts (toasts.js); one per topic
    this.uiVersion = 0; // bumps when connection/source/tare text may have changed

    // Latest sample (preallocated).
    this.hasSample = false;
    this.q = [1, 0, 0, 0]; // w, x, y, z
    this.euler = { roll: 0, pitch: 0, yaw: 0 };
    this.accel = [NaN, NaN, NaN];
    this.gyro = [NaN, NaN, NaN];
    this.mag = [NaN, NaN, NaN];
    this.t = NaN;
    this.rx = NaN;
    this.seq = null;
    this.sampleVersion = 0;

    // Counters.
    this.samplesReceived = 0;
    this.dropped = 0;
    this.lastSeq = null;

    // Charts.
    this.ring = new ColumnRing(CHART_CAPACITY, 1 + CHART_COLUMNS.length);
    this._row = new Float64Array(1 + CHART_COLUMNS.length);
    this._lastChartT = -Infinity;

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

  /** A hello from the gateway: a fresh session. Sequence tracking restarts (seq may restart too). */
  applyHello(h) {
    this.link.hello = h;
    this.resetRate();
    this.replay.timeline = null; // until the gateway says the stream is a replay (a `timeline`)
    this.replay.curves = null;
    this.replay.version++;
    this.link.role = h.role === 'viewer' ? 'viewer' : 'operator';
    this.link.shared = h.shared === true;
    this.source.description = (h.source && (h.source.description || h.source.spec)) || '';
    this.source.kind = (h.source && typeof h.source.kind === 'string') ? h.source.kind : '';
    this.source.version++;
    this.config.filterName = h.filter && h.filter.name ? h.filter.name : 'none (fused upstream)';
    this.config.tareYawDeg = Number.isFinite(h.tare_yaw_deg) ? h.tare_yaw_deg : 0;
    this.config.filters = Array.isArray(h.filters) ? h.filters.filter((f) => f && typeof f.name === 'string') : [];
    this.applyConfig(h);
    this.lastSeq = null;
    this.applySourceState(h.state || 'connected', '');
    if (h.protocol !== 1) this.note('error', `gateway speaks protocol ${h.protocol}, dashboard expects 1`);
    this.uiVersion++;
  }

  /**
   * `filter` / `compare` / `calibration` from a hello or a `config` broadcast. Fields that are absent
   * (an older gateway's hello) count as null; `filters` (the available ones) only come in hello.
   */
  applyConfig(m) {
    const obj = (v) => (v && typeof v === 'object' && !Array.isArray(v) ? v : null);
    this.config.filter = obj(m.filter) && typeof m.filter.name === 'string' ? m.filter : null;
    this.config.filterName = this.config.filter ? this.config.filter.name : 'none (fused upstream)';
    const wasComparing = this.config.compare !== null;
    this.config.compare = obj(m.compare) && typeof m.compare.name === 'string' ? m.compare : null;
    if (!this.config.compare || !wasComparing) {
      this.compared.has = false;
      this.compared.angleDeg = NaN;
      this.health.compare = null;
      this.health.version++;
    }
    if ('calibration' in m) this.config.calibration = obj(m.calibration);
    this.config.version++;
    this.uiVersion++;
  }

  /** The gateway's once-a-second `stats`: link counters of a serial source (null for others). */
  applyStats(msg) {
    this.source.counters = msg.link && typeof msg.link === 'object' && Object.keys(msg.link).length ? msg.link : null;
    this.link.viewers = Number.isInteger(msg.viewers) && msg.viewers >= 0 ? msg.viewers : NaN;
    const fh = msg.filter_health;
    if (fh && typeof fh === 'object') {
      const b = fh.gyro_bias_radps;
      for (let i = 0; i < 3; i++) this.health.gyroBiasDps[i] = b && Number.isFinite(b[i]) ? b[i] * RAD2DEG : NaN;
      // flags from stats only when the samples carry none
      if (!this.health.fromSamples && typeof fh.mode === 'string') this._setHealth(fh);
      this.health.version++;
    }
    // the comparison's likewise (while comparing; an older gateway sends none)
    if (this.config.compare && !this.health.fromSamples && 'compare_health' in msg) {
      this._setCompareHealth(msg.compare_health);
    }
    if ('calibration' in msg && JSON.stringify(msg.calibration ?? null) !== JSON.stringify(this.config.calibration)) {
      this.config.calibration = msg.calibration && typeof msg.calibration === 'object' ? msg.calibration : null;
      this.config.version++;
    }
    this.uiVersion++;
  }

  _setHealth(h) {
    const r = readFilterHealth(h);
    if (r.accelRejected) this.health.accelRejectedAtT = this.t;
    if (r.mode !== this.health.mode || r.heading !== this.health.heading || r.accelRejected !== this.health.accelRejected
      || r.magDisturbed !== this.health.magDisturbed || r.atRest !== this.health.atRest || r.warmingUp !== this.health.warmingUp || !this.health.has) {
      this.health.mode = r.mode; this.health.heading = r.heading; this.health.accelRejected = r.accelRejected;
      this.health.magDisturbed = r.magDisturbed; this.health.atRest = r.atRest; this.health.warmingUp = r.warmingUp;
      this.health.has = true;
      this.health.version++;
    }
  }

  _setCompareHealth(h) {
    const r = h && typeof h === 'object' ? readFilterHealth(h) : null;
    if (r && r.accelRejected) this.health.compareAccelRejectedAtT = this.t;
    const old = this.health.compare;
    if (JSON.stringify(r) !== JSON.stringify(old)) {
      this.health.compare = r;
      this.health.version++;
    }
  }

  /** A `calibration` progress broadcast. Points and missing regions are copied into fixed buffers. */
  applyCalibration(m) {
    const c = this.cal;
    c.state = typeof m.state === 'string' ? m.state : 'idle';
    c.step = typeof m.step === 'string' ? m.step : null;
    c.progress = Number.isFinite(m.progress) ? Math.max(0, Math.min(1, m.progress)) : 0;
    c.message = typeof m.message === 'string' ? m.message : '';
    c.quality = m.quality && typeof m.quality === 'object' ? m.quality : null;
    c.summary = m.summary && typeof m.summary === 'object' ? m.summary : null;
    const obj = (v) => (v && typeof v === 'object' && !Array.isArray(v) ? v : null);
    // finished, unsaved results per step; the file the last save wrote; steps this source cannot do;
    // the six faces (accelerometer step)
    const r = obj(m.results) || {};
    c.results = { gyro: obj(r.gyro), accel: obj(r.accel), mag: obj(r.mag) };
    c.savedPath = typeof m.saved_path === 'string' ? m.saved_path : null;
    c.unavailable = obj(m.unavailable) || {};
    const a = obj(m.accel);
    const faces = (v) => (Array.isArray(v) ? v.filter((f) => typeof f === 'string') : []);
    c.faces = a ? { done: faces(a.faces_done), next: typeof a.next_face === 'string' ? a.next_face : null,
      hint: typeof a.next_hint === 'string' ? a.next_hint : '' } : null;
    this.calVersion++;
    if (Array.isArray(m.points) || Array.isArray(m.missing) || c.step !== 'mag') this._applySweep(m);
  }

  _applySweep(m) {
    const c = this.cal;
    // `missing` comes with every sweep message, `points` (and the sphere) twice a second: a message
    // without points keeps the last ones
    const keepPoints = c.step === 'mag' && !Array.isArray(m.points);
    let n = 0;
    const P = this.calPoints;
    if (keepPoints) n = this.calPointCount;
    else if (c.step === 'mag') {
      for (const p of m.points) {
        if (n >= MAX_CAL_POINTS) break;
        if (!p || !Number.isFinite(p[0]) || !Number.isFinite(p[1]) || !Number.isFinite(p[2])) continue;
        P[3 * n] = p[0]; P[3 * n + 1] = p[1]; P[3 * n + 2] = p[2];
        n++;
      }
    }
    this.calPointCount = n;
    let k = 0;
    if (c.step === 'mag' && Array.isArray(m.missing)) {
      const M = this.calMissing;
      for (const d of m.missing) {
        if (k >= MAX_CAL_MISSING) break;
        if (!d || !Number.isFinite(d[0]) || !Number.isFinite(d[1]) || !Number.isFinite(d[2])) continue;
        const len = Math.hypot(d[0], d[1], d[2]) || 1;
        M[3 * k] = d[0] / len; M[3 * k + 1] = d[1] / len; M[3 * k + 2] = d[2] / len;
        k++;
      }
    }
    this.calMissingCount = k;
    // Sphere: the gateway sends the points corrected (centred on its hard-iron estimate), so the centre
    // is the origin; radius = the sphere fit's field (`field_uT`), else the quality's field, else the mean
    // distance from the centre, else a typical Earth field.
    if (keepPoints) {
      this.calPointsVersion++;
      return;
    }
    const q = c.quality || {};
    c.centre[0] = 0; c.centre[1] = 0; c.centre[2] = 0;
    let r = Number.isFinite(m.field_uT) ? m.field_uT : Number.isFinite(q.field_uT) ? q.field_uT : NaN;
    if (!Number.isFinite(r) && n >= 4) {
      let s = 0;
      for (let i = 0; i < n; i++) s += Math.hypot(P[3 * i] - c.centre[0], P[3 * i + 1] - c.centre[1], P[3 * i + 2] - c.centre[2]);
      r = s / n;
    }
    c.radius = Number.isFinite(r) && r > 1 ? r : 50;
    this.calPointsVersion++;
  }

  applySourceState(state, detail) {
    this.source.state = state;
    this.source.detail = detail || '';
    const down = state === 'lost' || state === 'error'; // error: the source restarts
    // a replay that reached its end is not a fault: it shows "ended" (and may be played again)
    if (this.link.wsOpen) this.setConnection(state === 'ended' ? 'ended' : down ? 'lost' : 'connected');
    this.uiVersion++;
  }

  /** A replay's `timeline`. A jump back (a seek) starts the charts afresh at the new position. */
  applyTimeline(m) {
    const num = (v) => (Number.isFinite(v) ? v : NaN);
    const state = ['playing', 'paused', 'ended'].includes(m.state) ? m.state : 'paused';
    const tl = { state, t_s: num(m.t_s), start_s: num(m.start_s), end_s: num(m.end_s), speed: num(m.speed), loop: m.loop === true };
    if (tl.t_s < this._lastChartT - 1e-9) {
      this.ring.clear();
      this._lastChartT = -Infinity;
    }
    this.replay.timeline = tl;
    this.replay.version++;
  }

  /** `replay_curves`: the filter (and comparison) over the whole recording, decimated. */
  applyCurves(m) {
    const ok = (a) => Array.isArray(a) && a.length === m.t_s.length;
    if (!Array.isArray(m.t_s) || !m.euler_deg || !ok(m.euler_deg.yaw)) return;
    this.replay.curves = m;
    this.replay.curvesVersion++;
  }

  /** A `recording` broadcast: running (with name, duration, rows, bytes for the operator) or stopped. */
  applyRecording(m) {
    const num = (v) => (Number.isFinite(v) ? v : NaN);
    const r = this.recording;
    r.state = m.state === 'running' ? 'running' : 'stopped';
    r.name = typeof m.name === 'string' ? m.name : null;
    r.format = typeof m.format === 'string' ? m.format : null;
    r.durationS = num(m.duration_s);
    r.rows = num(m.rows);
    r.bytes = num(m.bytes);
    r.error = typeof m.error === 'string' ? m.error : null;
    this.recording.version++;
  }

  /** A `source` message: the stream's source was swapped (a replay, back to live). The charts and
   *  the sequence tracking start afresh; the config comes with it. */
  applySource(m) {
    const s = m.source && typeof m.source === 'object' ? m.source : {};
    this.source.description = s.description || s.spec || '';
    this.source.kind = typeof s.kind === 'string' ? s.kind : '';
    this.applyConfig(m);
    this.ring.clear();
    this._lastChartT = -Infinity;
    this.lastSeq = null;
    this.compared.has = false;
    this.resetRate();
    this.source.version++;
    this.uiVersion++;
  }

  applyTare(yawDeg) {
    if (Number.isFinite(yawDeg)) this.config.tareYawDeg = yawDeg;
    this.uiVersion++;
  }

  /** One sample object (type "sample", or an element of "samples"). Malformed ones are skipped. */
  /** `history`: a late joiner's last seconds (decimated). Fills the charts and the latest state,
   *  counts neither received nor dropped samples (the decimation is not a loss). */
  ingestHistory(samples) {
    if (!Array.isArray(samples)) return;
    const received = this.samplesReceived;
    const dropped = this.dropped;
    for (const s of samples) {
      this.lastSeq = null;
      this.ingest(s);
    }
    this.samplesReceived = received;
    this.dropped = dropped;
    this.lastSeq = null;
    this.resetRate();
  }

  ingest(s) {
    if (!s || typeof s !== 'object') return;
    this.samplesReceived++;

    const seq = s.seq;
    if (Number.isInteger(seq)) {
      if (this.lastSeq !== null) {
        if (seq > this.lastSeq + 1) this.dropped += seq - this.lastSeq - 1;
        // seq <= lastSeq: the source restarted; take the new numbering as it comes.
      }
      this.lastSeq = seq;
      this.seq = seq;
    }

    const q = s.q;
    if (q && Number.isFinite(q.w) && Number.isFinite(q.x) && Number.isFinite(q.y) && Number.isFinite(q.z)) {
      this.q[0] = q.w; this.q[1] = q.x; this.q[2] = q.y; this.q[3] = q.z;
      const e = s.euler_deg;
      if (e && Number.isFinite(e.roll) && Number.isFinite(e.pitch) && Number.isFinite(e.yaw)) {
        this.euler.roll = e.roll; this.euler.pitch = e.pitch; this.euler.yaw = e.yaw;
      } else {
        eulerDegFromWire(q.w, q.x, q.y, q.z, this.euler);
      }
      this.hasSample = true;
    }
    if (this.config.compare) {
      const q2 = s.q2;
      if (q2 && Number.isFinite(q2.w) && Number.isFinite(q2.x) && Number.isFinite(q2.y) && Number.isFinite(q2.z)) {
        this.compared.q[0] = q2.w; this.compared.q[1] = q2.x; this.compared.q[2] = q2.y; this.compared.q[3] = q2.z;
        this.compared.has = true;
      }
      this.compared.angleDeg = Number.isFinite(s.angle_deg) ? s.angle_deg : NaN;
    }
    copy3(this.accel, s.accel_mps2);
    copy3(this.gyro, s.gyro_radps);
    copy3(this.mag, s.mag_uT);
    this.t = Number.isFinite(s.t) ? s.t : performance.now() / 1000;
    const h = s.health;
    this.health.fromSamples = 'health' in s; // (absent: a `?fields=q` sample)
    if (h && typeof h === 'object') this._setHealth(h);
    if (this.config.compare && 'health2' in s) this._setCompareHealth(s.health2);
    this.rx = Number.isFinite(s.rx) ? s.rx : NaN;
    this.sampleVersion++;

    this._pushChart();
  }

  _pushChart() {
    const t = this.t;
    if (t < this._lastChartT - CHART_RESTART_BACK_S) {
      // Sensor time went back (source or gateway restarted): start the charts afresh.
      this.ring.clear();
      this._lastChartT = -Infinity;
    }
    if (t - this._lastChartT < CHART_MIN_DT_S) return;
    this._lastChartT = t;
    const r = this._row;
    r[0] = t;
    r[1] = this.q[0]; r[2] = this.q[1]; r[3] = this.q[2]; r[4] = this.q[3];
    r[5] = this.euler.roll; r[6] = this.euler.pitch; r[7] = this.euler.yaw;
    r[8] = this.accel[0]; r[9] = this.accel[1]; r[10] = this.accel[2];
    r[11] = this.gyro[0]; r[12] = this.gyro[1]; r[13] = this.gyro[2];
    r[14] = this.mag[0]; r[15] = this.mag[1]; r[16] = this.mag[2];
    // (while either filter warms up the difference means nothing: the chart notes it instead)
    r[17] = this.config.compare && !this.health.warmingUp && !(this.health.compare && this.health.compare.warmingUp) ? this.compared.angleDeg : NaN;
    this.ring.push(r);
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

/**
 * A sample's `health` (or `health2`) object: {mode, heading, accelRejected, magDisturbed, atRest,
 * warmingUp}. accelRejected / atRest are null when the filter never reports them (its library has no
 * such flag); heading comes from `mode` / `mag_disturbed` for an older gateway without it.
 */
export function readFilterHealth(h) {
  const mode = h.mode === '9D' || h.mode === '6D' || h.mode === 'gyro' ? h.mode : null;
  const md = h.mag_disturbed === true;
  const headings = ['settling', 'ok', 'disturbed', 'none'];
  const heading = headings.includes(h.heading) ? h.heading
    : md ? 'disturbed' : mode === '9D' ? 'ok' : mode === null ? null : 'none';
  const flag = (v) => (v === true ? true : v === false ? false : null);
  return { mode, heading, accelRejected: flag(h.accel_rejected), magDisturbed: heading === 'disturbed',
    atRest: flag(h.at_rest), warmingUp: h.warming_up === true };
}

function copy3(dst, src) {
  if (src && src.length === 3) {
    dst[0] = Number.isFinite(src[0]) ? src[0] : NaN;
    dst[1] = Number.isFinite(src[1]) ? src[1] : NaN;
    dst[2] = Number.isFinite(src[2]) ? src[2] : NaN;
  } else {
    dst[0] = NaN; dst[1] = NaN; dst[2] = NaN;
  }
}
