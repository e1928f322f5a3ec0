// WebSocket client for protocol v1: connects, parses messages into DashboardState, reconnects with
// back-off. It only writes state; it never renders.

const BACKOFF_MIN_MS = 500;
const BACKOFF_MAX_MS = 5000;

/** ws(s)://<host>/ws, carrying the page's ?token=... and ?stream=... along. */
export function defaultWsUrl(loc = window.location) {
  const scheme = loc.protocol === 'https:' ? 'wss:' : 'ws:';
  const page = new URLSearchParams(loc.search);
  const query = new URLSearchParams();
  for (const key of ['token', 'stream', 'fields', 'rate']) if (page.get(key) !== null) query.set(key, page.get(key));
  const q = query.toString();
  return `${scheme}//${loc.host}/ws${q ? `?${q}` : ''}`;
}

export class Connection {
  /** @param {import('./state.js').DashboardState} state */
  constructor(state, url = defaultWsUrl()) {
    this.state = state;
    this.url = url;
    this.ws = null;
    this.backoffMs = BACKOFF_MIN_MS;
    this.everOpened = false;
    this.stopped = true;
    this._timer = null;
    this.reconnects = 0;
  }

  start() {
    this.stopped = false;
    this._open();
  }

  /** Open again at once with `url` (another subscription, e.g. ?fields=q): the hello and history
   * of the new connection refill the state. */
  reopen(url) {
    this.url = url;
    if (this.stopped) return;
    clearTimeout(this._timer);
    const old = this.ws;
    this.ws = null; // its close event is not ours any more
    if (old) old.close(1000, 'new subscription');
    this._open();
  }

  /** Close for good (tests, page teardown): connection shows `disconnected`. */
  stop() {
    this.stopped = true;
    clearTimeout(this._timer);
    this._timer = null;
    if (this.ws) this.ws.close(1000, 'client stop');
    this.ws = null;
    this.state.wsOpen = false;
    this.state.setConnection('disconnected');
  }

  /** Send a client->server message; false when the socket is not open. */
  send(obj) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) {
      this.state.note('error', `not connected: "${obj.type}" not sent`);
      return false;
    }
    this.ws.send(JSON.stringify(obj));
    return true;
  }

  _open() {
    if (this.stopped) return;
    const st = this.state;
    st.setConnection(this.everOpened || this.reconnects > 0 ? 'reconnecting' : 'connecting');
    let ws;
    try {
      ws = new WebSocket(this.url);
    } catch (err) {
      st.note('error', `bad WebSocket URL: ${err.message}`);
      this._scheduleRetry();
      return;
    }
    this.ws = ws;
    ws.onopen = () => {
      if (ws !== this.ws) return;
      this.everOpened = true;
      this.backoffMs = BACKOFF_MIN_MS;
      st.wsOpen = true;
      // "connected" once the hello says the source is up; until then keep the pending label.
    };
    ws.onmessage = (ev) => {
      if (ws !== this.ws) return;
      this._onMessage(ev.data);
    };
    ws.onclose = () => {
      if (ws !== this.ws) return;
      this.ws = null;
      st.wsOpen = false;
      if (this.stopped) {
        st.setConnection('disconnected');
        return;
      }
      this._scheduleRetry();
    };
    ws.onerror = () => {
      // A close event always follows; nothing to do here (and nothing useful to show).
    };
  }

  _scheduleRetry() {
    if (this.stopped) return;
    this.reconnects++;
    this.state.setConnection('reconnecting');
    const delay = this.backoffMs * (0.9 + 0.2 * Math.random());
    this.backoffMs = Math.min(BACKOFF_MAX_MS, this.backoffMs * 2);
    clearTimeout(this._timer);
    this._timer = setTimeout(() => this._open(), delay);
  }

  _onMessage(data) {
    const st = this.state;
    if (typeof data !== 'string') return; // v1 is JSON text only
    let msg;
    try {
      msg = JSON.parse(data);
    } catch {
      st.note('error', 'gateway sent a message that is not JSON');
      return;
    }
    if (!msg || typeof msg !== 'object') return;
    this.handleMessage(msg);
  }

  /** One parsed protocol v1 message into the state (also used by MqttConnection). */
  handleMessage(msg) {
    const st = this.state;
    switch (msg.type) {
      case 'sample':
        st.ingest(msg);
        break;
      case 'samples':
        if (Array.isArray(msg.samples)) for (const s of msg.samples) st.ingest(s);
        break;
      case 'history':
        st.ingestHistory(msg.samples);
        break;
      case 'hello':
        st.applyHello(msg);
        break;
      case 'status':
        st.applySourceState(msg.state, msg.detail);
        if (msg.state !== 'connected') st.note('info', `source ${msg.state}${msg.detail ? `: ${msg.detail}` : ''}`);
        break;
      case 'stats':
        st.applyStats(msg);
        break;
      case 'config':
        st.applyConfig(msg);
        break;
      case 'calibration':
        st.applyCalibration(msg);
        break;
      case 'ack':
        st.applyTare(msg.tare_yaw_deg);
        st.note('info', `${msg.request} ok${Number.isFinite(msg.tare_yaw_deg) ? ` (tare yaw ${msg.tare_yaw_deg.toFixed(1)}°)` : ''}`);
        break;
      case 'error':
        st.note('error', `${msg.error || 'error'}${msg.detail ? `: ${msg.detail}` : ''}`);
        st.configVersion++; // a refused set_filter / compare: the selects go back to the real config
        break;
      case 'recording':
        st.applyRecording(msg);
        break;
      case 'source':
        st.applySource(msg);
        break;
      case 'timeline':
        st.applyTimeline(msg);
        break;
      case 'replay_curves':
        st.applyCurves(msg);
        break;
      default:
        // Unknown types are ignored: newer gateways may add some.
        break;
    }
  }
}
