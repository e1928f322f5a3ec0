// The latest sample (preallocated, written in place) and its counters: samples received, dropped
// (gaps in seq), the last seq. A hello or a source swap starts the sequence tracking and the rate afresh.

import { eulerDegFromWire } from '../frames.js';

export function initialLatest() {
  return {
    hasSample: false,
    q: [1, 0, 0, 0], // w, x, y, z
    euler: { roll: 0, pitch: 0, yaw: 0 },
    accel: [NaN, NaN, NaN],
    gyro: [NaN, NaN, NaN],
    mag: [NaN, NaN, NaN],
    t: NaN,
    rx: NaN,
    seq: null,
    sampleVersion: 0,
    samplesReceived: 0,
    dropped: 0,
    lastSeq: null,
  };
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

/** A fresh session or source: seq may restart, what came before is no rate. */
function restart(st) {
  st.lastSeq = null;
  st.resetRate();
}

/** `history`, a late joiner's last seconds (decimated), fills the charts and the latest state but counts
 * neither received nor dropped samples (the decimation is not a loss): the counters before it. */
export function beginHistory(st) {
  return { received: st.samplesReceived, dropped: st.dropped };
}

export function endHistory(st, mark) {
  st.samplesReceived = mark.received;
  st.dropped = mark.dropped;
  restart(st);
}

export const latestReducer = {
  hello: restart,
  source: restart,
  sample(st, s) {
    st.samplesReceived++;
    const seq = s.seq;
    if (Number.isInteger(seq)) {
      // seq <= lastSeq: the source restarted; take the new numbering as it comes.
      if (st.lastSeq !== null && seq > st.lastSeq + 1) st.dropped += seq - st.lastSeq - 1;
      st.lastSeq = seq;
      st.seq = seq;
    }
    const q = s.q;
    if (q && Number.isFinite(q.w) && Number.isFinite(q.x) && Number.isFinite(q.y) && Number.isFinite(q.z)) {
      st.q[0] = q.w; st.q[1] = q.x; st.q[2] = q.y; st.q[3] = q.z;
      const e = s.euler_deg;
      if (e && Number.isFinite(e.roll) && Number.isFinite(e.pitch) && Number.isFinite(e.yaw)) {
        st.euler.roll = e.roll; st.euler.pitch = e.pitch; st.euler.yaw = e.yaw;
      } else {
        eulerDegFromWire(q.w, q.x, q.y, q.z, st.euler);
      }
      st.hasSample = true;
    }
    copy3(st.accel, s.accel_mps2);
    copy3(st.gyro, s.gyro_radps);
    copy3(st.mag, s.mag_uT);
    st.t = Number.isFinite(s.t) ? s.t : performance.now() / 1000;
    st.rx = Number.isFinite(s.rx) ? s.rx : NaN;
    st.sampleVersion++;
  },
};
