// Frame conventions, fixed in one place.
//
// Wire: quaternion {w, x, y, z}, unit length, rotates sensor-frame vectors into the world frame ENU
// (x east, y north, z up). three.js: Quaternion is (x, y, z, w) and the world is Y-up.
//
// Mapping: the scene holds one "ENU root" Object3D rotated -90 deg about three's X axis. Inside it
// local x = East, local y = North, local z = Up. The board object is a child of that root, its geometry is
// built in sensor-frame coordinates, and its quaternion is the wire quaternion as is (only reordered).
// So the identity quaternion shows the board flat, component side up, sensor x pointing East.

// No imports: the page, the render worker (web/src/render-worker.js) and node's tests all use this file.

/** Makes `root` (a three.js Object3D) the root whose local frame is ENU (x East, y North, z Up) inside
 * three.js's Y-up world; returns it. */
export function makeEnuRoot(root) {
  root.name = 'ENU root';
  root.rotation.x = -Math.PI / 2;
  return root;
}

/** ENU coordinates -> three.js world coordinates into `target` (a Vector3), for the camera, which lives
 * outside the ENU root. */
export function enuToThree(e, n, u, target) {
  // rotation.x = -pi/2 maps local y (North) to -Z and local z (Up) to +Y.
  return target.set(e, u, -n);
}

/**
 * THE quaternion reorder: wire {w,x,y,z} -> three.js Quaternion (x,y,z,w), written into `target`.
 * Returns false (and leaves target alone) when q is missing or not a usable number set.
 */
export function setThreeQuaternionFromWire(target, q) {
  if (!q) return false;
  const { w, x, y, z } = q;
  if (!Number.isFinite(w) || !Number.isFinite(x) || !Number.isFinite(y) || !Number.isFinite(z)) return false;
  const n = Math.hypot(w, x, y, z);
  if (!(n > 1e-9)) return false;
  target.set(x / n, y / n, z / n, w / n);
  return true;
}

/** three.js Quaternion -> [w, x, y, z] (the wire order). */
export function wireArrayFromThreeQuaternion(q) {
  return [q.w, q.x, q.y, q.z];
}

/** Radians -> degrees: the page's one conversion factor. */
export const RAD2DEG = 180 / Math.PI;

/**
 * Intrinsic Z-Y'-X'' Euler angles (degrees) of a wire-order quaternion: yaw about Up, then pitch about
 * the new y, then roll about the new x. Used when a sample comes without euler_deg.
 */
export function eulerDegFromWire(w, x, y, z, out = { roll: 0, pitch: 0, yaw: 0 }) {
  const sinp = 2 * (w * y - z * x);
  out.roll = Math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)) * RAD2DEG;
  out.pitch = Math.asin(Math.max(-1, Math.min(1, sinp))) * RAD2DEG;
  out.yaw = Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) * RAD2DEG;
  return out;
}
