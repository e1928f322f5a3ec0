// The display frame: the world frame the page shows its world axes and readouts in, ENU (the wire's),
// NED or NWU. The wire, files and the gateway stay ENU; only what a person reads is turned. No imports:
// the page, the render worker and node's tests use this file.
//
// Each frame is a proper rotation of ENU: R maps ENU coordinates to the frame's, and its quaternion r
// turns the wire's q (sensor -> ENU) into r ⊗ q (sensor -> the frame). The sensor frame stays the
// board's (its printed x y z), so in NED a board lying flat, component side up, reads roll 180° (its z
// points up, against D) and yaw is the compass heading of its x (0 north, 90 east); in NWU yaw is 0
// with x to the north and grows counter-clockwise, as in ENU.
//   NED: x = N, y = E, z = -Up: 180° about (E + N)/√2, r = (0, 1/√2, 1/√2, 0)
//   NWU: x = N, y = -E, z = Up: -90° about Up, r = (1/√2, 0, 0, -1/√2)

const S = Math.SQRT1_2;
const R2D = 180 / Math.PI;

/** name -> {r: [w, x, y, z] (ENU -> the frame), axes: [[label, [e, n, u] direction], ...] for x, y, z,
 * words: its one-line meaning}. */
export const DISPLAY_FRAMES = Object.freeze({
  ENU: { r: [1, 0, 0, 0], axes: [['E', [1, 0, 0]], ['N', [0, 1, 0]], ['Up', [0, 0, 1]]],
    words: 'x east, y north, z up (the wire\'s frame)' },
  NED: { r: [0, S, S, 0], axes: [['N', [0, 1, 0]], ['E', [1, 0, 0]], ['Down', [0, 0, -1]]],
    words: 'x north, y east, z down (aerospace; yaw is the compass heading)' },
  NWU: { r: [S, 0, 0, -S], axes: [['N', [0, 1, 0]], ['W', [-1, 0, 0]], ['Up', [0, 0, 1]]],
    words: 'x north, y west, z up (ROS REP 103 for bodies; the sketches\' frame)' },
});

export const DEFAULT_DISPLAY_FRAME = 'ENU';

/** `name` if it is a display frame, else ENU. */
export function displayFrameName(name) {
  return Object.prototype.hasOwnProperty.call(DISPLAY_FRAMES, name) ? name : DEFAULT_DISPLAY_FRAME;
}

/** The wire's quaternion (w, x, y, z; sensor -> ENU) in the display frame: r ⊗ q into `out` [w, x, y, z]. */
export function displayQuaternion(frame, w, x, y, z, out = [1, 0, 0, 0]) {
  const [a, b, c, d] = DISPLAY_FRAMES[displayFrameName(frame)].r;
  out[0] = a * w - b * x - c * y - d * z;
  out[1] = a * x + b * w + c * z - d * y;
  out[2] = a * y - b * z + c * w + d * x;
  out[3] = a * z + b * y - c * x + d * w;
  return out;
}

/** Intrinsic Z-Y'-X'' Euler angles in degrees (yaw, then pitch, then roll) of a quaternion, the page's
 * one convention (frames.js eulerDegFromWire, the gateway's euler_deg). */
export function eulerDeg(w, x, y, z, out = { roll: 0, pitch: 0, yaw: 0 }) {
  const sinp = 2 * (w * y - z * x);
  out.roll = Math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)) * R2D;
  out.pitch = Math.asin(Math.max(-1, Math.min(1, sinp))) * R2D;
  out.yaw = Math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)) * R2D;
  return out;
}

/** The quaternion [w, x, y, z] of Z-Y'-X'' Euler angles in degrees. */
export function quaternionFromEulerDeg(roll, pitch, yaw, out = [1, 0, 0, 0]) {
  const cr = Math.cos((roll / R2D) / 2); const sr = Math.sin((roll / R2D) / 2);
  const cp = Math.cos((pitch / R2D) / 2); const sp = Math.sin((pitch / R2D) / 2);
  const cy = Math.cos((yaw / R2D) / 2); const sy = Math.sin((yaw / R2D) / 2);
  out[0] = cr * cp * cy + sr * sp * sy;
  out[1] = sr * cp * cy - cr * sp * sy;
  out[2] = cr * sp * cy + sr * cp * sy;
  out[3] = cr * cp * sy - sr * sp * cy;
  return out;
}

const tmp = [1, 0, 0, 0];
/** ENU Euler angles (degrees; the wire's euler_deg) in the display frame, into `out`. */
export function displayEulerFromEnuEuler(frame, roll, pitch, yaw, out = { roll: 0, pitch: 0, yaw: 0 }) {
  if (displayFrameName(frame) === 'ENU') {
    out.roll = roll; out.pitch = pitch; out.yaw = yaw;
    return out;
  }
  const q = quaternionFromEulerDeg(roll, pitch, yaw, tmp);
  displayQuaternion(frame, q[0], q[1], q[2], q[3], q);
  return eulerDeg(q[0], q[1], q[2], q[3], out);
}
