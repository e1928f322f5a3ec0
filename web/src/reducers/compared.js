// The comparison filter's orientation (w, x, y, z) and the angle between the two filters, from the samples.
// Runs before the config reducer: a message that starts or stops a comparison drops the old one's output.

import { compareOf } from './config.js';

export function initialCompared() {
  return { q: [1, 0, 0, 0], has: false, angleDeg: NaN };
}

function reset(st) {
  st.compared.has = false;
  st.compared.angleDeg = NaN;
}

/** A comparison that stops, or starts afresh, shows nothing of the one before. */
function onConfig(st, m) {
  if (!compareOf(m) || st.config.compare === null) reset(st);
}

export const comparedReducer = {
  hello: onConfig,
  config: onConfig,
  source(st, m) {
    onConfig(st, m);
    st.compared.has = false;
  },
  sample(st, s) {
    if (!st.config.compare) return;
    const q2 = s.q2;
    if (q2 && Number.isFinite(q2.w) && Number.isFinite(q2.x) && Number.isFinite(q2.y) && Number.isFinite(q2.z)) {
      const q = st.compared.q;
      q[0] = q2.w; q[1] = q2.x; q[2] = q2.y; q[3] = q2.z;
      st.compared.has = true;
    }
    st.compared.angleDeg = Number.isFinite(s.angle_deg) ? s.angle_deg : NaN;
  },
};
