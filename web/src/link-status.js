// The page's link to the gateway, made visible (data-testid="link-overlay" over the 3D view, and
// body[data-link] that dims the view and greys the readouts in style.css): "gateway unreachable since
// HH:MM:SS, retrying" while the socket is down, "this link is invalid or has expired" once a token was
// refused (no retrying, no operator controls); "no data from the broker since HH:MM:SS" when a broker's
// subscription stalled (mqtt-connection.js). The state is DashboardState.reach (connection.js).

function clockText(ms) {
  const d = new Date(ms);
  const two = (v) => String(v).padStart(2, '0');
  return `${two(d.getHours())}:${two(d.getMinutes())}:${two(d.getSeconds())}`;
}

const STALL_MS = 800; // no sample for this long while the link is up: "no data since"

/** The overlay's line for a reach ({state, sinceMs, what}); '' when the link is fine. retryInS: seconds to
 * the next attempt (NaN: unknown); stopped: the gateway closed the socket on purpose (1001). */
export function reachText(reach, rotated = false, retryInS = NaN, stopped = false) {
  const retry = Number.isFinite(retryInS) ? `retrying in ${Math.max(0, Math.ceil(retryInS))} s` : 'retrying';
  if (reach.state === 'unreachable' && stopped) return `the gateway was stopped at ${clockText(reach.sinceMs)}; ${retry}`;
  if (reach.state === 'unreachable') return `${reach.what} unreachable since ${clockText(reach.sinceMs)}, ${retry}`;
  if (reach.state === 'stalled' && reach.what === 'broker') return `no data from the broker since ${clockText(reach.sinceMs)}`;
  if (reach.state === 'stalled') return `no data since ${clockText(reach.sinceMs)}: the board sends nothing (the link is up)`;
  if (reach.state === 'invalid' && rotated) return 'the operator made a new viewer link: this one no longer works, ask them for the new one';
  if (reach.state === 'invalid') return 'this link is invalid or has expired: ask whoever shared it for a new one';
  return '';
}

export class LinkStatus {
  /**
   * @param {HTMLElement|null} overlay  the data-testid="link-overlay" element
   * @param {import('./state.js').DashboardState} state
   * @param {{retryNow?: () => void, nextRetryAtMs?: number}|null} connection  for "retry now" and the countdown
   */
  constructor(overlay, state, connection = null) {
    this.overlay = overlay;
    this.state = state;
    this.connection = connection;
    this.text = null;
    this.lastCount = -1;
    this.lastSampleMs = NaN; // performance.now() of the last new sample
    this.lastSampleWallMs = NaN; // and its wall clock, for "no data since"
    this.wasAway = false;
    if (overlay) {
      this.line = document.createElement('span');
      this.line.dataset.testid = 'link-line';
      this.retry = document.createElement('button');
      this.retry.type = 'button';
      this.retry.dataset.testid = 'link-retry';
      this.retry.textContent = 'retry now';
      this.retry.hidden = true;
      this.retry.addEventListener('click', () => this.connection?.retryNow?.());
      overlay.replaceChildren(this.line, this.retry);
    }
  }

  /** Samples stopped while the socket is up and the source says it is connected: a stall. */
  _watchStall(now) {
    const st = this.state;
    if (st.samplesReceived !== this.lastCount) {
      this.lastCount = st.samplesReceived;
      this.lastSampleMs = now;
      this.lastSampleWallMs = Date.now();
      if (st.link.reach.state === 'stalled') {
        st.setReach('ok');
        st.setConnection('connected');
      }
      return;
    }
    // (a replay pauses, seeks and ends by itself: its timeline says so; only a live source stalls)
    const replay = st.replay && st.replay.timeline;
    const expecting = st.link.wsOpen && st.link.reach.state === 'ok' && st.link.connection === 'connected'
      && Number.isFinite(this.lastSampleMs) && !replay;
    if (expecting && now - this.lastSampleMs > STALL_MS) st.setReach('stalled', st.link.via, this.lastSampleWallMs);
  }

  update() {
    const st = this.state;
    const now = performance.now();
    this._watchStall(now);
    const r = st.link.reach;
    const away = r.state === 'unreachable' || r.state === 'stalled';
    if (away) this.wasAway = true;
    else if (this.wasAway && r.state === 'ok' && st.link.connection === 'connected') {
      this.wasAway = false;
      st.link.stoppedCleanly = false;
      st.note('info', 'reconnected: live again', 'link');
    }
    const retryIn = r.state === 'unreachable' && this.connection && Number.isFinite(this.connection.nextRetryAtMs)
      ? (this.connection.nextRetryAtMs - Date.now()) / 1000 : NaN;
    const text = reachText(r, st.link.rotated === true, retryIn, st.link.stoppedCleanly === true);
    if (text === this.text) return;
    this.text = text;
    document.body.dataset.link = r.state;
    // the controls that need the gateway do nothing while it is away: not clickable, not focusable
    for (const el of document.querySelectorAll('.bar-controls, .view-tools .operator-only')) el.inert = away;
    if (!this.overlay) return;
    this.line.textContent = text;
    this.retry.hidden = r.state !== 'unreachable';
    this.overlay.hidden = text === '';
  }
}
