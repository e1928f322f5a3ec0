// The "ghost" board: the comparison filter's orientation, drawn as a translucent clone of the board
// model beside the main one (GHOST_OFFSET_ENU, in the ENU root), with a label "ghost: <name>".
// Visible only while the gateway compares two filters; update() runs once per frame and only reads
// the state (q2 written by the WebSocket handler).

import * as THREE from 'three';
import { setThreeQuaternionFromWire, wireArrayFromThreeQuaternion } from './frames.js';
import { makeTextSprite } from './primitives.js';

export const GHOST_OPACITY = 0.35;
// mm, in ENU: 90 mm towards East-North-East (bearing 58 deg), which is straight to the right of the
// main board in the default camera view (the camera looks from the south-south-east), so the two
// stand side by side instead of one in front of the other.
export const GHOST_OFFSET_ENU = [76, 48, 0];

/** A translucent copy of `board` (shared geometries and textures, own materials). */
function translucentClone(board) {
  const ghost = board.clone(true);
  ghost.name = 'ghost board (compare filter)';
  const mats = new Map();
  const fade = (m) => {
    if (!mats.has(m)) {
      const c = m.clone();
      c.transparent = true;
      c.opacity = GHOST_OPACITY * (m.opacity ?? 1);
      c.depthWrite = false;
      mats.set(m, c);
    }
    return mats.get(m);
  };
  ghost.traverse((o) => {
    if (o.material) o.material = Array.isArray(o.material) ? o.material.map(fade) : fade(o.material);
  });
  return ghost;
}

export class Ghost {
  /**
   * @param {THREE.Object3D} board  the main board model (cloned here)
   * @param {THREE.Object3D} enuRoot  the scene's ENU root (Scene3D.enu)
   * @param {import('./state.js').DashboardState} state
   */
  constructor(board, enuRoot, state, onVisibility = () => {}) {
    this.state = state;
    this.onVisibility = onVisibility; // (visible) => void: the scene re-frames for the pair
    this.holder = new THREE.Group(); // carries the offset; the ghost turns inside it about the sensor
    this.holder.name = 'ghost holder';
    this.holder.position.set(...GHOST_OFFSET_ENU);
    this.holder.visible = false;
    this.board = translucentClone(board);
    this.holder.add(this.board);
    enuRoot.add(this.holder);
    this.label = null;
    this.labelName = null;
    this._wq = { w: 1, x: 0, y: 0, z: 0 };
    this._sampleVersion = -1;
  }

  get visible() {
    return this.holder.visible;
  }

  _setLabel(name) {
    if (name === this.labelName) return;
    this.labelName = name;
    if (this.label) {
      this.holder.remove(this.label);
      this.label.material.map.dispose();
      this.label.material.dispose();
    }
    this.label = makeTextSprite(`ghost: ${name}`, { color: 0xc9d4e3, size: 9 });
    this.label.position.set(0, 0, -34); // under the ghost, just above the grid (does not turn with it)
    this.holder.add(this.label);
  }

  /** Frame loop. */
  update() {
    const st = this.state;
    const show = st.compare !== null && st.hasQ2;
    if (show !== this.holder.visible) {
      this.holder.visible = show;
      this.onVisibility(show);
    }
    if (!show) return;
    this._setLabel(st.compare.name);
    if (st.sampleVersion !== this._sampleVersion) {
      this._sampleVersion = st.sampleVersion;
      const q = st.q2;
      const w = this._wq;
      w.w = q[0]; w.x = q[1]; w.y = q[2]; w.z = q[3];
      setThreeQuaternionFromWire(this.board.quaternion, w);
    }
  }

  /** [w, x, y, z] of the rendered ghost, or null when it is hidden. */
  quaternion() {
    return this.holder.visible ? wireArrayFromThreeQuaternion(this.board.quaternion) : null;
  }
}
