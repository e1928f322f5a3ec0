// The source: its state (connected | lost | reconnected | ended | error) and detail (hello, `status`),
// description and kind (hello, `source`: a replay offers "back to live"), a serial link's counters (`stats`).

export function initialSource() {
  return { state: null, detail: '', description: '', kind: '', counters: null, version: 0 };
}

/** The source's state; while the link is open it is also the connection's (lost / ended / connected). */
export function setSourceState(st, state, detail) {
  st.source.state = state;
  st.source.detail = detail || '';
  const down = state === 'lost' || state === 'error'; // error: the source restarts
  // a replay that reached its end is not a fault: it shows "ended" (and may be played again)
  if (st.link.wsOpen) st.setConnection(state === 'ended' ? 'ended' : down ? 'lost' : 'connected');
  st.uiVersion++;
}

function describe(st, s) {
  st.source.description = (s && (s.description || s.spec)) || '';
  st.source.kind = s && typeof s.kind === 'string' ? s.kind : '';
  st.source.version++;
  st.uiVersion++;
}

export const sourceReducer = {
  hello(st, h) {
    describe(st, h.source && typeof h.source === 'object' ? h.source : null);
    setSourceState(st, h.state || 'connected', '');
  },
  /** The stream's source was swapped (a replay, back to live). */
  source(st, m) {
    describe(st, m.source && typeof m.source === 'object' ? m.source : null);
  },
  status(st, m) {
    setSourceState(st, m.state, m.detail);
  },
  stats(st, m) {
    st.source.counters = m.link && typeof m.link === 'object' && Object.keys(m.link).length ? m.link : null;
  },
};
