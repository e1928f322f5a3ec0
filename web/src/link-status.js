// The page's link to the gateway, made visible (data-testid="link-overlay" over the 3D view, and
// body[data-link] that dims the view and greys the readouts in style.css): "gateway unreachable since
// HH:MM:SS, retrying" while the socket is down, "this link is invalid or has expired" once a token was
// refused (no retrying, no operator controls). The state is DashboardState.reach (connection.js).

function clockText(ms) {
  const d = new Date(ms);
  const two = (v) => String(v).padStart(2, '0');
  return `${two(d.getHours())}:${two(d.getMinutes())}:${two(d.getSeconds())}`;
}

/** The overlay's line for a reach ({state, sinceMs, what}); '' when the link is fine. */
export function reachText(reach, rotated = false) {
  if (reach.state === 'unreachable') return `${reach.what} unreachable since ${clockText(reach.sinceMs)}, retrying`;
  if (reach.state === 'invalid' && rotated) return 'the operator made a new viewer link: this one no longer works, ask them for the new one';
  if (reach.state === 'invalid') return 'this link is invalid or has expired: ask whoever shared it for a new one';
  return '';
}

export class LinkStatus {
  /**
   * @param {HTMLElement|null} overlay  the data-testid="link-overlay" element
   * @param {import('./state.js').DashboardState} state
   */
  constructor(overlay, state) {
    this.overlay = overlay;
    this.state = state;
    this.text = null;
  }

  update() {
    const r = this.state.link.reach;
    const text = reachText(r, this.state.link.rotated === true);
    if (text === this.text) return;
    this.text = text;
    document.body.dataset.link = r.state;
    if (!this.overlay) return;
    this.overlay.textContent = text;
    this.overlay.hidden = text === '';
  }
}
