// The comparison's ghost board and the two filters' labels (built in view-content.js): the ghost is
// shown only while the gateway compares two filters and turns with the comparison filter's
// orientation; "live: <name>" shows whenever a filter runs. update() runs once per frame and only
// reads the state (q2 written by the WebSocket handler).

import { setThreeQuaternionFromWire, wireArrayFromThreeQuaternion } from './frames.js';

import { shownContent } from './view-content.js';

export { GHOST_OFFSET_ENU } from './view-content.js';

export class Ghost {
  /**
   * @param {object} content  the view's content (view-content.js buildViewContent: board, ghost, labels)
   * @param {import('./state.js').DashboardState} state
   * @param {(visible: boolean) => void} onVisibility  the scene re-frames for the pair
   */
  constructor(content, state, onVisibility = () => {}) {
    this.state = state;
    this.onVisibility = onVisibility;
    this.holder = content.ghostHolder;
    this.board = content.ghostBoard;
    this.label = content.ghostLabel;
    this.mainLabel = content.mainLabel;
    this.content = content;
    this._wq = { w: 1, x: 0, y: 0, z: 0 };
    this._sampleVersion = -1;
  }

  get visible() {
    return this.holder.visible;
  }

  /** The labels' texts now: {main, ghost} (null: not shown). */
  labels() {
    return shownContent(this.content).labels;
  }

  /** Frame loop. */
  update() {
    const st = this.state;
    // a replay is named a replay: its filter runs over the recording, not live
    const mode = st.replay.timeline !== null ? 'replay' : 'live';
    const recorded = st.config.recorded?.playing ? `${mode}: recorded orientation` : null;
    this.mainLabel.set(st.config.filter ? `${mode}: ${st.config.filter.name}` : recorded);
    const show = st.config.compare !== null && st.compared.has;
    if (show !== this.holder.visible) {
      this.holder.visible = show;
      this.onVisibility(show);
    }
    if (!show) return;
    this.label.set(`compare: ${st.config.compare.name} (ghost)`);
    if (st.sampleVersion !== this._sampleVersion) {
      this._sampleVersion = st.sampleVersion;
      const q = st.compared.q;
      const w = this._wq;
      w.w = q[0]; w.x = q[1]; w.y = q[2]; w.z = q[3];
      setThreeQuaternionFromWire(this.board.quaternion, w);
    }
  }

  /** [w, x, y, z] of the ghost as the page holds it, or null when it is hidden. */
  quaternion() {
    return this.holder.visible ? wireArrayFromThreeQuaternion(this.board.quaternion) : null;
  }
}
