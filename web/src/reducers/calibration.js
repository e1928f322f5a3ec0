// The calibration run (the `calibration` messages): state, step, progress, message, quality, summary,
// finished results, the saved file, the steps this source cannot do, the six faces; the magnetometer
// sweep's points and empty regions copied into fixed buffers (point-cloud.js draws them in place).

export const MAX_CAL_POINTS = 600; // mag sweep points the calibration message carries at most
export const MAX_CAL_MISSING = 200; // empty sphere regions (the gateway uses 100)

/** st.cal and the sweep's buffers: calVersion bumps with state / progress / message, calPointsVersion
 * with points / missing / sphere. */
export function initialCalibration() {
  return {
    cal: {
      state: 'idle', step: null, progress: 0, message: '', quality: null, summary: null,
      results: { gyro: null, accel: null, mag: null }, savedPath: null, unavailable: {}, faces: null,
      centre: [0, 0, 0], radius: NaN, // of the sweep points (uT): the sphere drawn around them
      applied: true, stored: undefined, // "none for this run" chosen: applied false; the stored one (undefined: not told yet)
    },
    calPoints: new Float32Array(MAX_CAL_POINTS * 3),
    calPointCount: 0,
    calMissing: new Float32Array(MAX_CAL_MISSING * 3),
    calMissingCount: 0,
    calVersion: 0,
    calPointsVersion: 0,
  };
}

const obj = (v) => (v && typeof v === 'object' && !Array.isArray(v) ? v : null);

function applySweep(st, m) {
  const c = st.cal;
  // `missing` comes with every sweep message, `points` (and the sphere) twice a second: a message
  // without points keeps the last ones
  const keepPoints = c.step === 'mag' && !Array.isArray(m.points);
  let n = 0;
  const P = st.calPoints;
  if (keepPoints) n = st.calPointCount;
  else if (c.step === 'mag') {
    for (const p of m.points) {
      if (n >= MAX_CAL_POINTS) break;
      if (!p || !Number.isFinite(p[0]) || !Number.isFinite(p[1]) || !Number.isFinite(p[2])) continue;
      P[3 * n] = p[0]; P[3 * n + 1] = p[1]; P[3 * n + 2] = p[2];
      n++;
    }
  }
  st.calPointCount = n;
  let k = 0;
  if (c.step === 'mag' && Array.isArray(m.missing)) {
    const M = st.calMissing;
    for (const d of m.missing) {
      if (k >= MAX_CAL_MISSING) break;
      if (!d || !Number.isFinite(d[0]) || !Number.isFinite(d[1]) || !Number.isFinite(d[2])) continue;
      const len = Math.hypot(d[0], d[1], d[2]) || 1;
      M[3 * k] = d[0] / len; M[3 * k + 1] = d[1] / len; M[3 * k + 2] = d[2] / len;
      k++;
    }
  }
  st.calMissingCount = k;
  // Sphere: the gateway sends the points corrected (centred on its hard-iron estimate), so the centre
  // is the origin; radius = the sphere fit's field (`field_uT`), else the quality's field, else the mean
  // distance from the centre, else a typical Earth field.
  if (keepPoints) {
    st.calPointsVersion++;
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
  st.calPointsVersion++;
}

export const calibrationReducer = {
  calibration(st, m) {
    const c = st.cal;
    c.state = typeof m.state === 'string' ? m.state : 'idle';
    c.step = typeof m.step === 'string' ? m.step : null;
    c.progress = Number.isFinite(m.progress) ? Math.max(0, Math.min(1, m.progress)) : 0;
    c.message = typeof m.message === 'string' ? m.message : '';
    c.quality = obj(m.quality);
    c.summary = obj(m.summary);
    // finished, unsaved results per step; the file the last save wrote; steps this source cannot do;
    // the six faces (accelerometer step)
    const r = obj(m.results) || {};
    c.results = { gyro: obj(r.gyro), accel: obj(r.accel), mag: obj(r.mag) };
    c.savedPath = typeof m.saved_path === 'string' ? m.saved_path : null;
    c.unavailable = obj(m.unavailable) || {};
    c.applied = m.applied !== false;
    c.stored = 'stored' in m ? obj(m.stored) : undefined;
    const a = obj(m.accel);
    const faces = (v) => (Array.isArray(v) ? v.filter((f) => typeof f === 'string') : []);
    c.faces = a ? { done: faces(a.faces_done), next: typeof a.next_face === 'string' ? a.next_face : null,
      hint: typeof a.next_hint === 'string' ? a.next_hint : '', on: typeof a.on_face === 'string' ? a.on_face : null } : null;
    st.calVersion++;
    if (Array.isArray(m.points) || Array.isArray(m.missing) || c.step !== 'mag') applySweep(st, m);
  },
};
