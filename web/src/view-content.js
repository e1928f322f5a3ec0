// What the 3D view shows in its world besides the ground: the board, the comparison filter's "ghost"
// board (a translucent clone beside the main one, GHOST_OFFSET_ENU in the ENU root) and the two
// filters' labels ("live: <name>" under the solid board, "compare: <name> (ghost)" under the ghost,
// just above the grid where they do not turn with the boards).
//
// Built by the same function in the page, where it is the model the frame loop, the ghost logic
// (ghost.js) and the tests write and read, and in the render worker, which draws it. The pose below is
// everything that changes between the two: the frame loop writes it, the worker applies it.

import * as THREE from './three.js';
import { createBoardModel } from './board-model.js';
import { TextLabel } from './primitives.js';
import { wireArrayFromThreeQuaternion } from './frames.js';

export const GHOST_OPACITY = 0.35;
// mm, in ENU: 90 mm towards East-North-East (bearing 58 deg), which is straight to the right of the
// main board in the default camera view (the camera looks from the south-south-east), so the two
// stand side by side instead of one in front of the other.
export const GHOST_OFFSET_ENU = [76, 48, 0];
const LABEL_UP_MM = -34; // below the sensor: under the boards, just above the grid (at -45)
const LABEL_OPTS = { size: 9 };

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

/**
 * The board, the ghost (hidden) and the labels (empty), added to `enu` (the world's ENU root).
 * `anisotropy`: silkscreen texture filtering (1 is cheapest).
 */
export function buildViewContent(enu, { anisotropy = 4 } = {}) {
  const board = createBoardModel({ anisotropy });
  enu.add(board);
  const ghostHolder = new THREE.Group(); // carries the offset; the ghost turns inside it about the sensor
  ghostHolder.name = 'ghost holder';
  ghostHolder.position.set(...GHOST_OFFSET_ENU);
  ghostHolder.visible = false;
  const ghostBoard = translucentClone(board);
  ghostHolder.add(ghostBoard);
  enu.add(ghostHolder);
  return {
    board, ghostHolder, ghostBoard,
    ghostLabel: new TextLabel(ghostHolder, [0, 0, LABEL_UP_MM], { ...LABEL_OPTS, color: 0xc9d4e3 }),
    mainLabel: new TextLabel(enu, [0, 0, LABEL_UP_MM], { ...LABEL_OPTS, color: 0xffffff }),
  };
}

// The pose: [board quaternion x y z w, ghost shown 0|1, ghost quaternion x y z w (three.js order),
// camera position xyz, quaternion xyzw, up xyz, aspect, the orbit target xyz].
export const POSE_LENGTH = 23;

/** Writes the content's and the camera's pose into `out` (a Float64Array of POSE_LENGTH). */
export function writePose(content, camera, target, out) {
  content.board.quaternion.toArray(out, 0);
  out[4] = content.ghostHolder.visible ? 1 : 0;
  content.ghostBoard.quaternion.toArray(out, 5);
  camera.position.toArray(out, 9);
  camera.quaternion.toArray(out, 12);
  camera.up.toArray(out, 16);
  out[19] = camera.aspect;
  target.toArray(out, 20);
  return out;
}

/** Applies a pose written by writePose to another copy of the content and its camera. */
export function applyPose(content, camera, target, pose) {
  content.board.quaternion.fromArray(pose, 0);
  content.ghostHolder.visible = pose[4] === 1;
  content.ghostBoard.quaternion.fromArray(pose, 5);
  camera.position.fromArray(pose, 9);
  camera.quaternion.fromArray(pose, 12);
  camera.up.fromArray(pose, 16);
  if (camera.aspect !== pose[19]) {
    camera.aspect = pose[19];
    camera.updateProjectionMatrix();
  }
  target.fromArray(pose, 20);
}

/** What a copy of the content shows: the board and ghost quaternions in wire order [w, x, y, z] (ghost:
 * null while hidden) and the labels shown ({main, ghost}, null: none). */
export function shownContent(content) {
  const ghostShown = content.ghostHolder.visible;
  return {
    board_q: wireArrayFromThreeQuaternion(content.board.quaternion),
    ghost_q: ghostShown ? wireArrayFromThreeQuaternion(content.ghostBoard.quaternion) : null,
    labels: { main: content.mainLabel.text, ghost: ghostShown ? content.ghostLabel.text : null },
    object: content.customName ?? null, // your own object's name (custom-object.js), null: the board
  };
}

/** The labels' texts ({main, ghost}, null: not shown), as the worker needs them. */
export function labelTexts(content) {
  return { main: content.mainLabel.text, ghost: content.ghostLabel.text };
}

export function setLabelTexts(content, texts) {
  content.mainLabel.set(texts.main);
  content.ghostLabel.set(texts.ghost);
}
