// Filters: the available ones [{name, params}] (hello), the current and the comparison ({name, params} |
// null: fused upstream / none), a replay's recorded orientation (`recorded`: null, or {playing, refilter}),
// the saved calibration's summary (null: uncalibrated), the board's name ({id, name} | null), the tare.
// version bumps when any changed, or a request failed (the selects resync).

export function initialConfig() {
  return { filters: [], filter: null, compare: null, calibration: null, recorded: null, board: null, filterName: '',
    tareYawDeg: 0, version: 0 };
}

const obj = (v) => (v && typeof v === 'object' && !Array.isArray(v) ? v : null);
const named = (v) => (obj(v) && typeof v.name === 'string' ? v : null);
/** The board as a person knows it ({id, name}: device-name.js shows `name (id)`), null: none named. */
const boardOf = (v) => (obj(v) && typeof v.id === 'string' && typeof v.name === 'string' && v.id && v.name
  ? { id: v.id, name: v.name } : null);

/** The comparison filter a hello / config / source message names (null: none). */
export const compareOf = (m) => named(m.compare);

/** `filter` / `compare` / `calibration` of a hello, a `config` broadcast or a `source` message. */
function applyConfig(st, m) {
  const c = st.config;
  c.filter = named(m.filter);
  // a replay of a file with its own orientation: {playing, refilter: null | why it cannot be re-filtered}
  const r = obj(m.recorded_orientation);
  c.recorded = r && typeof r.playing === 'boolean'
    ? { playing: r.playing, refilter: typeof r.refilter === 'string' ? r.refilter : null } : null;
  c.filterName = c.filter ? c.filter.name : c.recorded ? 'recorded orientation' : 'none (fused upstream)';
  c.compare = compareOf(m);
  c.calibration = obj(m.calibration);
  c.board = boardOf(m.board);
  c.version++;
  st.uiVersion++;
}

export const configReducer = {
  hello(st, h) {
    st.config.tareYawDeg = Number.isFinite(h.tare_yaw_deg) ? h.tare_yaw_deg : 0;
    st.config.filters = Array.isArray(h.filters) ? h.filters.filter((f) => f && typeof f.name === 'string') : [];
    applyConfig(st, h);
  },
  config: applyConfig,
  source: applyConfig,
  stats(st, m) {
    if (JSON.stringify(m.calibration ?? null) !== JSON.stringify(st.config.calibration)) {
      st.config.calibration = obj(m.calibration);
      st.config.version++;
    }
  },
  ack(st, m) {
    if (Number.isFinite(m.tare_yaw_deg)) st.config.tareYawDeg = m.tare_yaw_deg;
    st.uiVersion++;
  },
  /** A refused set_filter / compare: the selects go back to the real config. */
  error(st) {
    st.config.version++;
  },
};
