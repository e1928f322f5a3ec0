// The page's link to the gateway: its hello (role, shared, the hello itself) and how many watch
// (stats.viewers). The connection state and reach are set by the connections (DashboardState.setConnection,
// setReach); this reducer takes what the messages say.

/** connection, as data-testid="connection" shows it: connecting | connected | reconnecting | lost | ended |
 * disconnected | unreachable | invalid. reach: 'ok', 'unreachable' (the socket closed, retrying, since
 * sinceMs, wall clock) or 'invalid' (the token was refused: no retrying); `what`: gateway | broker. */
export function initialLink() {
  return {
    connection: 'connecting', wsOpen: false, reach: { state: 'ok', sinceMs: NaN, what: 'gateway' },
    hello: null, role: 'operator', shared: false,
    via: 'gateway', // 'broker': a view through a broker (mqtt-connection.js): read-only whatever its hello says
    viewers: NaN, // connections to the stream (stats.viewers), this page included
    rotated: false, // the operator replaced the viewer link this page held (its socket closed so)
  };
}

export const linkReducer = {
  hello(st, h) {
    st.link.hello = h;
    // the role comes only from the gateway's own /ws hello; a broker's (anyone may publish one) never makes
    // an operator
    st.link.role = st.link.via === 'gateway' && h.role === 'operator' ? 'operator' : 'viewer';
    st.link.shared = h.shared === true;
    st.uiVersion++;
  },
  stats(st, m) {
    st.link.viewers = Number.isInteger(m.viewers) && m.viewers >= 0 ? m.viewers : NaN;
    st.uiVersion++;
  },
};
