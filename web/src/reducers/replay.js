// The replay: its timeline (`timeline` messages; null: the stream is no replay) and the whole
// recording's filter curves (`replay_curves`, after a filter switch or the first pass).
// timeline: {state, t_s, start_s, end_s, speed, loop, filtersProgress (0..1 while the gateway computes the
// filters over the recording, else null), loadProgress (0..1 while a long recording loads, its end_s null;
// else null)}; version bumps with it, curvesVersion with curves.

export function initialReplay() {
  return { timeline: null, version: 0, curves: null, curvesVersion: 0 };
}

const num = (v) => (Number.isFinite(v) ? v : NaN);

export const replayReducer = {
  /** A fresh session: no replay until the gateway says the stream is one (a `timeline`). */
  hello(st) {
    st.replay.timeline = null;
    st.replay.curves = null;
    st.replay.version++;
  },
  /** The source was swapped: a live one has no timeline (a replay's own `timeline` follows it). */
  source(st, m) {
    const kind = m.source && typeof m.source === 'object' ? m.source.kind : null;
    if (kind === 'replay') return;
    st.replay.timeline = null;
    st.replay.curves = null;
    st.replay.version++;
  },
  timeline(st, m) {
    const state = ['playing', 'paused', 'ended'].includes(m.state) ? m.state : 'paused';
    const wall = num(m.wall_start_unix_s);
    st.replay.timeline = { state, t_s: num(m.t_s), start_s: num(m.start_s), end_s: num(m.end_s), speed: num(m.speed),
      wallStartUnixS: Number.isFinite(wall) && wall > 0 && wall < 1e11 ? wall : null,
      loop: m.loop === true,
      filtersProgress: Number.isFinite(m.filters_progress) ? Math.min(Math.max(m.filters_progress, 0), 1) : null,
      loadProgress: Number.isFinite(m.load_progress) ? Math.min(Math.max(m.load_progress, 0), 1) : null };
    st.replay.version++;
  },
  replay_curves(st, m) {
    const ok = (a) => Array.isArray(a) && a.length === m.t_s.length;
    if (!Array.isArray(m.t_s) || !m.euler_deg || !ok(m.euler_deg.yaw)) return;
    st.replay.curves = m;
    st.replay.curvesVersion++;
  },
};
