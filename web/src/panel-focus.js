// An opened panel takes the keyboard's focus (its first control that can take it) and gives it back on
// close to what had it before (the panel's toggle, as a rule); Escape inside the panel closes it.
// Used by the device, recordings, object, calibration and noise settings panels.

const FOCUSABLE = 'button, select, input, a[href], textarea, [tabindex]:not([tabindex="-1"])';

/** The first control inside `panel` that can take the focus now (shown, enabled), or null. */
export function firstFocusable(panel) {
  for (const el of panel.querySelectorAll(FOCUSABLE)) {
    if (!el.disabled && !el.hidden && el.getClientRects().length) return el;
  }
  return null;
}

export class PanelFocus {
  /** @param {HTMLElement} panel  @param {() => void} close  closes the panel (then calls closed()) */
  constructor(panel, close) {
    this.panel = panel;
    this.returnTo = null;
    panel.addEventListener('keydown', (e) => {
      if (e.key !== 'Escape') return;
      e.preventDefault();
      e.stopPropagation();
      close();
    });
  }

  /** The panel is shown now: the focus goes into it (the panel itself when nothing in it can take it). */
  opened() {
    const active = document.activeElement;
    if (!this.panel.contains(active)) this.returnTo = active;
    const target = firstFocusable(this.panel);
    if (target) target.focus();
    else {
      this.panel.tabIndex = -1;
      this.panel.focus();
    }
  }

  /** The panel is hidden now: the focus, if it was inside (or fell to the page), goes back. */
  closed() {
    const back = this.returnTo;
    this.returnTo = null;
    const active = document.activeElement;
    const lost = !active || active === document.body || this.panel.contains(active);
    if (lost && back && back.isConnected && !back.disabled && back.getClientRects().length) back.focus();
  }
}
