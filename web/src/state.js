// Dashboard state: written by the WebSocket handler (connection.js), read by the frame loop (main.js).
// Nothing here touches the DOM or the renderer. Buffers are preallocated and mutated in place.

import { eulerDegFromWire } from './frames.js';

/** Chart columns, in ring order after the time column. One source of truth for charts.js. */
export const CHART_COLUMNS = [
  'qw', 'qx', 'qy', 'qz',
  'roll', 'pitch', 'yaw',
  'ax', 'ay', 'az',
  'gx', 'gy', 'gz',
  'mx', 'my', 'mz',
];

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
const RATE_SLOTS = 16;

export class DashboardState {
  constructor() {
    // Connection, as shown in data-testid="connection":
    // connecting | connected | reconnecting | lost | disconnected
    this.connection = 'connecting';
    this.wsOpen = false;
    this.sourceState = null; // connected | lost | reconnected | ended (from hello / status)
    this.sourceDetail = '';
    this.link = null; // serial link counters from the gateway's `stats` messages
    this.hello = null;
    this.sourceDescription = '';
    this.filterName = '';
    this.tareYawDeg = 0;
    this.messages = []; // {kind: 'error'|'info', text, atMs}; drained by the UI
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
    this.rateHz = 0;
  }

  setConnection(c) {
    if (this.connection !== c) {
      this.connection = c;
      this.uiVersion++;
    }
  }

  note(kind, text) {
    this.messages.push({ kind, text, atMs: performance.now() });
    if (this.messages.length > 20) this.messages.shift();
    this.uiVersion++;
  }

  /** A hello from the gateway: a fresh session. Sequence tracking restarts (seq may restart too). */
  applyHello(h) {
    this.hello = h;
    this.sourceDescription = (h.source && (h.source.description || h.source.spec)) || '';
    this.filterName = h.filter && h.filter.name ? h.filter.name : 'none (fused upstream)';
    this.tareYawDeg = Number.isFinite(h.tare_yaw_deg) ? h.tare_yaw_deg : 0;
    this.lastSeq = null;
    this.applySourceState(h.state || 'connected', '');
    if (h.protocol !== 1) this.note('error', `gateway speaks protocol ${h.protocol}, dashboard expects 1`);
    this.uiVersion++;
  }

  /** The gateway's once-a-second `stats`: link counters of a serial source (null for others). */
  applyStats(msg) {
    this.link = msg.link && typeof msg.link === 'object' && Object.keys(msg.link).length ? msg.link : null;
    this.uiVersion++;
  }

  applySourceState(state, detail) {
    this.sourceState = state;
    this.sourceDetail = detail || '';
    if (this.wsOpen) this.setConnection(state === 'lost' || state === 'ended' ? 'lost' : 'connected');
    this.uiVersion++;
  }

  applyTare(yawDeg) {
    if (Number.isFinite(yawDeg)) this.tareYawDeg = yawDeg;
    this.uiVersion++;
  }

  /** One sample object (type "sample", or an element of "samples"). Malformed ones are skipped. */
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
    copy3(this.accel, s.accel_mps2);
    copy3(this.gyro, s.gyro_radps);
    copy3(this.mag, s.mag_uT);
    this.t = Number.isFinite(s.t) ? s.t : performance.now() / 1000;
    this.rx = Number.isFinite(s.rx) ? s.rx : NaN;
    this.sampleVersion++;

    this._pushChart();
  }

  _pushChart() {
    const t = this.t;
    if (t < this._lastChartT - 0.5) {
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
    if (dCount <= 0) {
      this.rateHz = 0;
      return;
    }
    const dT = this.t - this._rateT[k];
    const dNow = (nowMs - this._rateNow[k]) / 1000;
    // Sensor time gives the exact source rate; arrival time is the fallback after a time reset.
    this.rateHz = dT > 0 && dT < 3 * dNow + 1 ? dCount / dT : dCount / dNow;
  }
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
