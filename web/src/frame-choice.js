// The display frame's select (in the object panel: "world frame" ENU / NED / NWU), kept in this
// browser (localStorage) for the next visit: it turns the readouts, the charts' orientation and the 3D
// view's world axes and compass letters (display-frame.js; the wire stays ENU) and says which frame the
// legend and the Euler readout are in.

import { DEFAULT_DISPLAY_FRAME, DISPLAY_FRAMES, displayFrameName } from './display-frame.js';

export const DISPLAY_FRAME_KEY = 'imuscope.displayFrame';
const AXIS_CLASSES = ['cx', 'cy', 'cz'];

function kept() {
  try {
    return window.localStorage.getItem(DISPLAY_FRAME_KEY);
  } catch {
    return null; // no storage here (a locked-down browser): the default
  }
}

export class FrameChoice {
  /** @param {ParentNode} root  the page; state: DashboardState; view: Scene3D */
  constructor(root, state, view) {
    this.state = state;
    this.view = view;
    this.select = root.querySelector('[data-testid="display-frame"]');
    this.legend = root.querySelector('[data-testid="legend-world"]');
    this.eulerKey = root.querySelector('[data-testid="euler-key"]');
    this.quaternionKey = root.querySelector('[data-testid="quaternion-key"]');
    for (const [name, f] of Object.entries(DISPLAY_FRAMES)) {
      const o = new Option(name, name);
      o.title = f.words;
      this.select.add(o);
    }
    this.select.addEventListener('change', () => this.set(this.select.value, true));
    this.set(kept() ?? DEFAULT_DISPLAY_FRAME, false);
  }

  /** Shows everything in frame `name` (an unknown name: ENU); `keep`: remember it in this browser. */
  set(name, keep) {
    const frame = displayFrameName(name);
    this.state.setDisplayFrame(frame);
    this.view.setDisplayFrame(frame);
    this.select.value = frame;
    this.select.title = `world frame of the readouts, the charts and the 3D axes: ${DISPLAY_FRAMES[frame].words}`;
    if (this.legend) {
      const parts = DISPLAY_FRAMES[frame].axes.map(([label], i) => {
        const b = document.createElement('b');
        b.className = AXIS_CLASSES[i];
        b.textContent = label;
        return b;
      });
      this.legend.replaceChildren(parts[0], ' ', parts[1], ' ', parts[2], ` world axes (${frame})`);
    }
    const suffix = frame === 'ENU' ? '' : ` ${frame}`;
    if (this.eulerKey) this.eulerKey.textContent = `roll pitch yaw °${suffix}`;
    if (this.quaternionKey) this.quaternionKey.textContent = `q (w x y z)${suffix}`;
    if (keep) {
      try {
        window.localStorage.setItem(DISPLAY_FRAME_KEY, frame);
      } catch { /* not kept: shown for this visit */ }
    }
  }
}
