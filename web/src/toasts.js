// Toasts (data-testid="messages"): what the gateway answered or what happened, in plain words.
// The words are in wording.js; DashboardState.note keeps one toast per topic (a newer one replaces it,
// never stacks), this draws the newest few.

export const TOAST_LIMIT = 3; // on show at once, newest last
export const TOAST_SHOW_MS = { info: 5000, error: 12000 }; // errors stay longer: they need reading

export class Toasts {
  /**
   * @param {HTMLElement|null} box  the data-testid="messages" element
   * @param {import('./state.js').DashboardState} state
   */
  constructor(box, state) {
    this.box = box;
    this.state = state;
    this.shown = '';
  }

  /** Per frame; touches the DOM only when the set on show changed. */
  update(nowMs) {
    if (!this.box) return;
    const live = this.state.messages
      .filter((m) => nowMs - m.atMs < (TOAST_SHOW_MS[m.kind] ?? TOAST_SHOW_MS.info))
      .slice(-TOAST_LIMIT);
    const key = live.map((m) => `${m.atMs}|${m.text}`).join('\n');
    if (key === this.shown) return;
    this.shown = key;
    this.box.replaceChildren(...live.map((m) => {
      const d = document.createElement('div');
      d.className = `msg msg-${m.kind === 'error' ? 'error' : 'info'}`;
      d.textContent = m.text;
      return d;
    }));
  }
}
