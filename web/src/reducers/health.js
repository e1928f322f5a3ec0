// Filter health: the flags from the samples' `health` (and `health2`, the comparison's), from stats'
// filter_health / compare_health while the samples carry none (a `?fields=q` page); the gyro bias from
// stats.filter_health. Runs after the latest-sample reducer (it reads the sample's sensor time) and
// before the config reducer (a new comparison drops the old one's flags).

import { RAD2DEG } from '../frames.js';
import { compareOf } from './config.js';

/** mode: '9D' | '6D' | 'gyro' | null; heading: 'settling' | 'ok' | 'disturbed' | 'none' | null;
 * accelRejected / atRest null: this filter has no such detector; accelRejectedAtT: sensor time of the
 * last sample with accel_rejected (the chips hold it); compare: the comparison filter's (readFilterHealth)
 * | null. fromSamples: the latest sample carried the flags. */
export function initialHealth() {
  return {
    has: false, fromSamples: false, mode: null, heading: null, accelRejected: false, magDisturbed: false,
    atRest: false, warmingUp: false, accelRejectedAtT: -Infinity, compare: null, compareAccelRejectedAtT: -Infinity,
    pushedAtT: -Infinity, // sensor time of the last sample whose accelerometer norm was off g (health.pushed)
    gyroBiasDps: [NaN, NaN, NaN], version: 0,
  };
}

/**
 * A sample's `health` (or `health2`) object: {mode, heading, accelRejected, magDisturbed, atRest,
 * warmingUp, pushed}. accelRejected / atRest are null when the filter never reports them (its library has no
 * such flag); pushed is the gateway's own reading of the accelerometer norm (the same for both filters).
 */
export function readFilterHealth(h) {
  const mode = h.mode === '9D' || h.mode === '6D' || h.mode === 'gyro' ? h.mode : null;
  const heading = ['settling', 'ok', 'disturbed', 'none'].includes(h.heading) ? h.heading : null;
  const flag = (v) => (v === true ? true : v === false ? false : null);
  return { mode, heading, accelRejected: flag(h.accel_rejected), magDisturbed: heading === 'disturbed',
    atRest: flag(h.at_rest), warmingUp: h.warming_up === true, pushed: flag(h.pushed) };
}

function setHealth(st, h) {
  const r = readFilterHealth(h);
  const hs = st.health;
  if (r.accelRejected) hs.accelRejectedAtT = st.t;
  if (r.pushed) hs.pushedAtT = st.t;
  if (r.mode !== hs.mode || r.heading !== hs.heading || r.accelRejected !== hs.accelRejected
    || r.magDisturbed !== hs.magDisturbed || r.atRest !== hs.atRest || r.warmingUp !== hs.warmingUp || !hs.has) {
    hs.mode = r.mode; hs.heading = r.heading; hs.accelRejected = r.accelRejected;
    hs.magDisturbed = r.magDisturbed; hs.atRest = r.atRest; hs.warmingUp = r.warmingUp;
    hs.has = true;
    hs.version++;
  }
}

function setCompareHealth(st, h) {
  const r = h && typeof h === 'object' ? readFilterHealth(h) : null;
  if (r && r.accelRejected) st.health.compareAccelRejectedAtT = st.t;
  if (JSON.stringify(r) !== JSON.stringify(st.health.compare)) {
    st.health.compare = r;
    st.health.version++;
  }
}

/** A comparison that stops, or starts afresh, shows none of the old one's flags. */
function onConfig(st, m) {
  if (!compareOf(m) || st.config.compare === null) {
    st.health.compare = null;
    st.health.version++;
  }
}

export const healthReducer = {
  hello: onConfig,
  config: onConfig,
  source: onConfig,
  stats(st, m) {
    const fh = m.filter_health;
    if (fh && typeof fh === 'object') {
      const b = fh.gyro_bias_radps;
      for (let i = 0; i < 3; i++) st.health.gyroBiasDps[i] = b && Number.isFinite(b[i]) ? b[i] * RAD2DEG : NaN;
      // flags from stats only when the samples carry none
      if (!st.health.fromSamples && typeof fh.mode === 'string') setHealth(st, fh);
      st.health.version++;
    }
    // the comparison's likewise (while comparing)
    if (st.config.compare && !st.health.fromSamples) setCompareHealth(st, m.compare_health);
  },
  sample(st, s) {
    const h = s.health;
    st.health.fromSamples = 'health' in s; // (absent: a `?fields=q` sample)
    if (h && typeof h === 'object') setHealth(st, h);
    if (st.config.compare && 'health2' in s) setCompareHealth(st, s.health2);
  },
};
