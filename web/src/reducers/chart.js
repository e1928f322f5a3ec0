// The charts' ring (ColumnRing): one row per sample, at most CHART_MAX_POINTS_PER_S a second. Runs after
// the latest-sample, compared and health reducers: a row is the sample as they left it. Sensor time
// going back (a restarted source, a seek) starts the charts afresh.

import { ColumnRing } from '../column-ring.js';
import { RAD2DEG } from '../frames.js';
import { displayQuaternion, eulerDeg } from '../display-frame.js';

/** Chart columns, in ring order after the time column. One source of truth for charts.js. */
export const CHART_COLUMNS = [
  'qw', 'qx', 'qy', 'qz', // the orientation in the display frame (st.displayFrame; the wire's is ENU)
  'roll', 'pitch', 'yaw',
  'ax', 'ay', 'az',
  'gx', 'gy', 'gz', // °/s (the wire's rad/s, converted)
  'mx', 'my', 'mz',
  'cmp', // angle between the main and the compare filter, deg (NaN when not comparing)
];

export const CHART_WINDOW_S = 10;
// At most this many chart points per second are kept (higher source rates are subsampled for the
// charts only; the 3D view and the readouts always use the newest sample).
export const CHART_MAX_POINTS_PER_S = 200;
const CHART_CAPACITY = Math.ceil(CHART_WINDOW_S * CHART_MAX_POINTS_PER_S * 1.2);
const CHART_MIN_DT_S = (1 / CHART_MAX_POINTS_PER_S) * 0.98;
const CHART_RESTART_BACK_S = 0.5; // sensor time going back more than this: a restarted source

/** st.ring, the row it is written from, the sensor time of its newest row. */
export function initialChart() {
  return {
    ring: new ColumnRing(CHART_CAPACITY, 1 + CHART_COLUMNS.length),
    chartRow: new Float64Array(1 + CHART_COLUMNS.length),
    chartLastT: -Infinity,
  };
}

const shownQ = [1, 0, 0, 0];
const shownEuler = { roll: 0, pitch: 0, yaw: 0 };

function restart(st) {
  st.ring.clear();
  st.chartLastT = -Infinity;
}

export const chartReducer = {
  source: restart,
  /** A `history` is the window before now (a late joiner's, or the recording's before a seek's new
   * position): the charts start from it, not from what they showed before. */
  history: restart,
  /** A replay's jump back (a seek) starts the charts afresh at the new position. */
  timeline(st, m) {
    if (Number.isFinite(m.t_s) && m.t_s < st.chartLastT - 1e-9) restart(st);
  },
  sample(st) {
    const t = st.t;
    if (t < st.chartLastT - CHART_RESTART_BACK_S) restart(st);
    if (t - st.chartLastT < CHART_MIN_DT_S) return;
    st.chartLastT = t;
    const r = st.chartRow;
    r[0] = t;
    if (st.displayFrame === 'ENU') { // (the wire's frame: as they came)
      r[1] = st.q[0]; r[2] = st.q[1]; r[3] = st.q[2]; r[4] = st.q[3];
      r[5] = st.euler.roll; r[6] = st.euler.pitch; r[7] = st.euler.yaw;
    } else {
      const q = displayQuaternion(st.displayFrame, st.q[0], st.q[1], st.q[2], st.q[3], shownQ);
      r[1] = q[0]; r[2] = q[1]; r[3] = q[2]; r[4] = q[3];
      const e = eulerDeg(q[0], q[1], q[2], q[3], shownEuler);
      r[5] = e.roll; r[6] = e.pitch; r[7] = e.yaw;
    }
    r[8] = st.accel[0]; r[9] = st.accel[1]; r[10] = st.accel[2];
    r[11] = st.gyro[0] * RAD2DEG; r[12] = st.gyro[1] * RAD2DEG; r[13] = st.gyro[2] * RAD2DEG; // °/s on the page
    r[14] = st.mag[0]; r[15] = st.mag[1]; r[16] = st.mag[2];
    // (while either filter warms up the difference means nothing: the chart notes it instead)
    const h = st.health;
    r[17] = st.config.compare && !h.warmingUp && !(h.compare && h.compare.warmingUp) ? st.compared.angleDeg : NaN;
    st.ring.push(r);
  },
};
