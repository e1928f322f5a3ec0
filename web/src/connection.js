// WebSocket client for the wire protocol (v1): connects, checks each message against the protocol's rules
// (wire-check.js: one that breaks them is dropped and said) and hands it to the dispatcher (dispatch.js)
// that writes DashboardState, reconnects with back-off. It never renders. `onMessageTimed(ms)`, when
// set, hears how long each message took (parse + state), for the frame budget.
// Why a socket closed: a browser sees a refused handshake (401: a wrong or expired token) as a bare
// close, so after every close that was not ours the page asks /healthz?token=...: no answer is a gateway
// out of reach (retrying), `"token": "refused"` a link that will never work (no retrying).

import { dispatch } from './dispatch.js';
import { checkMessage } from './wire-check.js';
import { LINK_WORDS } from './wording.js';

const BACKOFF_MIN_MS = 500;
const BACKOFF_MAX_MS = 5000;
const BACKOFF_JITTER = 0.1; // each delay +-10 %: pages that lost the gateway together do not retry in step
const HEALTH_CHECK_TIMEOUT_MS = 3000;

/** http(s)://<host>/healthz with the WebSocket URL's token and stream. */
export function healthUrlOf(wsUrl) {
  const u = new URL(wsUrl);
  const query = new URLSearchParams();
  for (const key of ['token', 'stream']) if (u.searchParams.get(key) !== null) query.set(key, u.searchParams.get(key));
  const q = query.toString();
  return `${u.protocol === 'wss:' ? 'https:' : 'http:'}//${u.host}/healthz${q ? `?${q}` : ''}`;
}

/** What /healthz says about the link: 'unreachable' (no answer), 'invalid' (token refused) or 'ok'. */
export async function checkReach(wsUrl) {
  let response;
  try {
    response = await fetch(healthUrlOf(wsUrl), { cache: 'no-store', signal: AbortSignal.timeout(HEALTH_CHECK_TIMEOUT_MS) });
  } catch {
    return 'unreachable';
  }
  if (!response.ok) return 'ok'; // it answers; the WebSocket retry will tell more
  try {
    const body = await response.json();
    return body && body.token === 'refused' ? 'invalid' : 'ok';
  } catch {
    return 'ok';
  }
}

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
    /** @type {((ms: number) => void) | null} the timing hook: ms each message took */
    this.onMessageTimed = null;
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
    this.state.link.wsOpen = false;
    if (this.state.link.reach.state !== 'invalid') this.state.setReach('ok');
    this.state.setConnection('disconnected');
  }

  /** Send a client->server message; false when the socket is not open. */
  send(obj) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) {
      this.state.note('error', LINK_WORDS.notSent, 'link');
      return false;
    }
    this.ws.send(JSON.stringify(obj));
    return true;
  }

  _open() {
    if (this.stopped) return;
    const st = this.state;
    if (!st.stale) st.setConnection(this.everOpened || this.reconnects > 0 ? 'reconnecting' : 'connecting');
    let ws;
    try {
      ws = new WebSocket(this.url);
    } catch (err) {
      st.note('error', LINK_WORDS.addressUnusable(err.message), 'link');
      this._scheduleRetry();
      return;
    }
    this.ws = ws;
    let opened = false;
    ws.onopen = () => {
      if (ws !== this.ws) return;
      this.everOpened = true;
      this.backoffMs = BACKOFF_MIN_MS;
      st.link.wsOpen = true;
      opened = true;
      st.setReach('ok');
      st.setConnection(this.reconnects > 0 ? 'reconnecting' : 'connecting');
      // "connected" once the hello says the source is up; until then keep the pending label.
    };
    ws.onmessage = (ev) => {
      if (ws !== this.ws) return;
      this._timed(() => this._onMessage(ev.data));
    };
    ws.onclose = (ev) => {
      if (ws !== this.ws) return;
      this.ws = null;
      // the operator replaced the viewer link (policy close, server.rotate_viewer_token): /healthz then
      // refuses this page's token, and the overlay says why
      if (ev && ev.code === 1008 && /rotated/.test(ev.reason || '')) st.link.rotated = true;
      // a gateway stopped on purpose closes with 1001 "going away"; a crash or a cut cable sends no close
      st.link.stoppedCleanly = !!ev && ev.code === 1001;
      st.link.wsOpen = false;
      if (this.stopped) {
        st.setConnection('disconnected');
        return;
      }
      this._onUnexpectedClose(opened ? Date.now() : NaN);
    };
    ws.onerror = () => {
      // A close event always follows; nothing to do here (and nothing useful to show).
    };
  }

  /** The socket closed (or never opened) without us: ask /healthz why, then retry or give up. */
  async _onUnexpectedClose(lostAtMs) {
    const st = this.state;
    if (Number.isFinite(lostAtMs)) st.setConnection('reconnecting');
    const reach = await checkReach(this.url);
    if (this.stopped || this.ws !== null) return; // stopped, or another socket opened meanwhile
    if (reach === 'invalid') {
      this.stopped = true; // a refused token is refused again: no retrying
      st.setReach('invalid');
      return;
    }
    if (reach === 'unreachable') st.setReach('unreachable', 'gateway', Number.isFinite(lostAtMs) ? lostAtMs : Date.now());
    this._scheduleRetry();
  }

  _scheduleRetry() {
    if (this.stopped) return;
    this.reconnects++;
    if (!this.state.stale) this.state.setConnection('reconnecting');
    const delay = this.backoffMs * (1 - BACKOFF_JITTER + 2 * BACKOFF_JITTER * Math.random());
    this.backoffMs = Math.min(BACKOFF_MAX_MS, this.backoffMs * 2);
    clearTimeout(this._timer);
    this.nextRetryAtMs = Date.now() + delay; // the banner counts down to it
    this._timer = setTimeout(() => this._open(), delay);
  }

  /** The banner's "retry now": the next attempt at once, the back-off from its start. */
  retryNow() {
    if (this.stopped || this.ws !== null) return;
    clearTimeout(this._timer);
    this.backoffMs = BACKOFF_MIN_MS;
    this.nextRetryAtMs = Date.now();
    this._open();
  }

  _onMessage(data) {
    if (typeof data !== 'string') return; // v1 is JSON text only
    let msg;
    try {
      msg = JSON.parse(data);
    } catch {
      this.state.note('error', LINK_WORDS.notJson);
      return;
    }
    this.receive(msg);
  }

  /** A parsed message from the wire (this socket or a broker): checked against the protocol's rules,
   * then into the state. One that breaks them, or that a part of the page fails on, is said and dropped;
   * nothing else stops. */
  receive(msg) {
    const why = checkMessage(msg);
    const type = msg && typeof msg.type === 'string' ? msg.type.slice(0, 40) : 'untyped';
    if (why) {
      this.state.noteUnshown(`${type} refused`, why);
      return;
    }
    try {
      this.handleMessage(msg);
    } catch (err) {
      this.state.noteUnshown(`${type} handling`, `${type}: ${err && err.message}`, err);
    }
  }

  /** Run one message's handling, timed when the hook is set. */
  _timed(handle) {
    if (!this.onMessageTimed) {
      handle();
      return;
    }
    const t = performance.now();
    handle();
    this.onMessageTimed(performance.now() - t);
  }

  /** One checked wire protocol message into the state (the device panel hears each one here first). */
  handleMessage(msg) {
    dispatch(this.state, msg);
  }
}
