// Recording (the `recording` messages): running (with name, format, duration, rows, bytes, markers for the
// operator; a viewer's carry the state only) or stopped, and a write error.

export function initialRecording() {
  return { state: 'stopped', name: null, format: null, durationS: NaN, rows: NaN, bytes: NaN, markers: 0, error: null, version: 0 };
}

const num = (v) => (Number.isFinite(v) ? v : NaN);

export const recordingReducer = {
  recording(st, m) {
    const r = st.recording;
    r.state = m.state === 'running' ? 'running' : 'stopped';
    r.name = typeof m.name === 'string' ? m.name : null;
    r.format = typeof m.format === 'string' ? m.format : null;
    r.durationS = num(m.duration_s);
    r.rows = num(m.rows);
    r.bytes = num(m.bytes);
    r.markers = Number.isInteger(m.markers) && m.markers >= 0 ? m.markers : 0; // dropped into it so far
    r.error = typeof m.error === 'string' ? m.error : null;
    r.version++;
  },
};
