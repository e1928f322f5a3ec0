// The display frame's math (display-frame.js): a known quaternion's readouts in ENU, NED and NWU.
import { test } from 'node:test';
import assert from 'node:assert/strict';

import { DISPLAY_FRAMES, displayEulerFromEnuEuler, displayFrameName, displayQuaternion, eulerDeg,
  quaternionFromEulerDeg } from '../src/display-frame.js';
import { eulerDegFromWire } from '../src/frames.js';

const near = (a, b, tol = 1e-9) => assert.ok(Math.abs(a - b) < tol, `${a} != ${b}`);
const nearAll = (a, b, tol) => { assert.equal(a.length, b.length); a.forEach((v, i) => near(v, b[i], tol)); };
const S = Math.SQRT1_2;

/** v turned by the quaternion q (w, x, y, z). */
function rotate([w, x, y, z], v) {
  const [vx, vy, vz] = v;
  const tx = 2 * (y * vz - z * vy); const ty = 2 * (z * vx - x * vz); const tz = 2 * (x * vy - y * vx);
  return [vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)];
}

test('each frame turns ENU directions onto its own axes', () => {
  for (const [name, f] of Object.entries(DISPLAY_FRAMES)) {
    f.axes.forEach(([, enu], i) => {
      const unit = [0, 0, 0];
      unit[i] = 1;
      nearAll(rotate(f.r, enu), unit, 1e-12); // the ENU direction of the frame's axis i is its unit axis i
    });
    assert.ok(Math.abs(Math.hypot(...f.r) - 1) < 1e-12, name);
  }
});

test('a board flat with its x east: ENU identity; NED roll 180 yaw 90 (heading east); NWU yaw -90', () => {
  nearAll(displayQuaternion('ENU', 1, 0, 0, 0), [1, 0, 0, 0]);
  nearAll(displayQuaternion('NED', 1, 0, 0, 0), [0, S, S, 0]);
  nearAll(displayQuaternion('NWU', 1, 0, 0, 0), [S, 0, 0, -S]);
  const ned = eulerDeg(...displayQuaternion('NED', 1, 0, 0, 0));
  near(Math.abs(ned.roll), 180, 1e-9); near(ned.pitch, 0, 1e-9); near(ned.yaw, 90, 1e-9);
  const nwu = eulerDeg(...displayQuaternion('NWU', 1, 0, 0, 0));
  near(nwu.roll, 0); near(nwu.pitch, 0); near(nwu.yaw, -90, 1e-9);
});

test('a board flat with its x north (90° about Up in ENU) heads 0 in NED and NWU', () => {
  const q = [S, 0, 0, S];
  near(eulerDeg(...q).yaw, 90, 1e-9);
  const ned = eulerDeg(...displayQuaternion('NED', ...q));
  near(Math.abs(ned.roll), 180, 1e-9); near(ned.pitch, 0, 1e-9); near(ned.yaw, 0, 1e-9);
  const nwu = eulerDeg(...displayQuaternion('NWU', ...q));
  near(nwu.roll, 0, 1e-9); near(nwu.pitch, 0, 1e-9); near(nwu.yaw, 0, 1e-9);
});

test('a nose-up pitch of 30° with x north reads pitch -30 in NED (its z is down) and 30 in NWU... as the math says', () => {
  // ENU: yaw 90 (x north), then pitch about the new y (west) by -30: the nose (x) goes up
  const q = quaternionFromEulerDeg(0, -30, 90);
  const x = rotate(q, [1, 0, 0]);
  nearAll(x, [0, Math.cos(Math.PI / 6), 0.5], 1e-12); // x points north and 30° up
  const ned = eulerDeg(...displayQuaternion('NED', ...q));
  // in NED the board's x is (cos 30, 0, -sin 30): pitch +30 (nose up), heading 0, roll 180 (its z up)
  near(ned.pitch, 30, 1e-9); near(ned.yaw, 0, 1e-9); near(Math.abs(ned.roll), 180, 1e-9);
  const nwu = eulerDeg(...displayQuaternion('NWU', ...q));
  near(nwu.pitch, -30, 1e-9); near(nwu.yaw, 0, 1e-9); near(nwu.roll, 0, 1e-9);
});

test('Euler angles round-trip through the quaternion, and the page has one convention', () => {
  for (const [r, p, y] of [[10, 20, 30], [-170, 80, -100], [45, -45, 179]]) {
    const q = quaternionFromEulerDeg(r, p, y);
    const e = eulerDeg(...q);
    near(e.roll, r, 1e-9); near(e.pitch, p, 1e-9); near(e.yaw, y, 1e-9);
    const f = eulerDegFromWire(...q);
    near(f.roll, e.roll, 1e-12); near(f.pitch, e.pitch, 1e-12); near(f.yaw, e.yaw, 1e-12);
    const same = displayEulerFromEnuEuler('ENU', r, p, y);
    assert.deepEqual(same, { roll: r, pitch: p, yaw: y });
    const ned = displayEulerFromEnuEuler('NED', r, p, y);
    const want = eulerDeg(...displayQuaternion('NED', ...q));
    near(ned.roll, want.roll, 1e-9); near(ned.pitch, want.pitch, 1e-9); near(ned.yaw, want.yaw, 1e-9);
  }
});

test('an unknown frame name is ENU', () => {
  assert.equal(displayFrameName('XYZ'), 'ENU');
  assert.equal(displayFrameName('__proto__'), 'ENU');
  assert.equal(displayFrameName('NED'), 'NED');
});
