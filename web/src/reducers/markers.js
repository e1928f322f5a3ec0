// A replay's markers (the `markers` message, and a late joiner's hello): the recording they belong to,
// the markers in time order ({name, t_s on the timeline's clock, recording_s}) and the note on what the
// gateway refused reading them. Empty while no replay runs. version bumps with them.

export const MAX_MARKERS = 1000;

export function initialMarkers() {
  return { recording: null, list: [], note: null, version: 0 };
}

function take(st, body) {
  const m = st.markers;
  const list = body && Array.isArray(body.markers) ? body.markers : [];
  m.recording = body && typeof body.recording === 'string' ? body.recording : null;
  m.list = list.slice(0, MAX_MARKERS)
    .filter((k) => k && typeof k.name === 'string' && Number.isFinite(k.t_s) && Number.isFinite(k.recording_s))
    .map((k) => ({ name: k.name, t_s: k.t_s, recording_s: k.recording_s }))
    .sort((a, b) => a.t_s - b.t_s);
  m.note = body && typeof body.note === 'string' ? body.note : null;
  if (m.note) st.note('info', `markers: ${m.note}`, 'markers');
  m.version++;
}

export const markersReducer = {
  hello(st, h) { take(st, h.markers); },
  markers(st, m) { take(st, m); },
};
