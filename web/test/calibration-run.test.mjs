// The calibration run in DashboardState and the panel's words: finished results, the saved path, the
// six faces, and a sweep message without points keeping the last points (missing comes every time).

import { test } from 'node:test';
import assert from 'node:assert/strict';

import { DashboardState } from '../src/state.js';
import { dispatch } from '../src/dispatch.js';
import { figuresText, resultRows } from '../src/calibration-panel.js';

const base = {
  type: 'calibration', state: 'running', step: 'mag', progress: 0.4, message: '', summary: null,
  quality: { gaps_pct: 30, spread_pct: 0.8, wobble_pct: 2.5, fit_error_pct: 0.7, field_uT: 49.5 },
  results: { gyro: { offset_radps: [0.01, -0.02, 0.0] }, accel: null, mag: null }, saved_path: null, unavailable: {},
};

test('a sweep message without points keeps the points and updates the missing regions', () => {
  const st = new DashboardState();
  dispatch(st, { ...base, points: [[49, 0, 0], [0, 49, 0], [0, 0, 49], [-49, 0, 0]], missing: [[0, 0, -1], [1, 0, 0]], field_uT: 49 });
  assert.equal(st.calPointCount, 4);
  assert.equal(st.calMissingCount, 2);
  dispatch(st, { ...base, missing: [[0, 0, -1]] });
  assert.equal(st.calPointCount, 4);
  assert.equal(st.calMissingCount, 1);
  assert.equal(st.cal.radius, 49);
});

test('results, saved path, unavailable steps and faces are read from the message', () => {
  const st = new DashboardState();
  dispatch(st, { ...base, step: 'accel', saved_path: '/x/sim.json', unavailable: { mag: 'needs a real board' },
    accel: { faces_done: ['+z', '-z'], missing: ['+x', '-x', '+y', '-y'], next_face: '+x', next_hint: 'standing on its USB-jack end', current_face: null, on_face: '-z' } });
  assert.deepEqual(st.cal.faces, { done: ['+z', '-z'], next: '+x', hint: 'standing on its USB-jack end', on: '-z' });
  assert.equal(st.cal.savedPath, '/x/sim.json');
  assert.deepEqual(st.cal.unavailable, { mag: 'needs a real board' });
  assert.deepEqual(st.cal.results.gyro.offset_radps, [0.01, -0.02, 0.0]);
  dispatch(st, { ...base, results: 'bad', accel: 7 });
  assert.deepEqual(st.cal.results, { gyro: null, accel: null, mag: null });
  assert.equal(st.cal.faces, null);
});

test('the panel words carry numbers with units', () => {
  assert.equal(figuresText(base.quality), 'gaps 30 % · variance 0.8 % · wobble 2.5 % · fit error 0.7 % · field 49.5 µT');
  assert.deepEqual(resultRows('gyro', base.results.gyro), [['gyro offsets (x y z)', '0.573 -1.146 0.000 °/s']]);
  const mag = resultRows('mag', { hard_iron_uT: [10, -5, 2], soft_iron: [[1, 0, 0], [0, 1, 0], [0, 0, 1]], field_uT: 48,
    quality: { gaps_pct: 4, spread_pct: 0.6, wobble_pct: 3, fit_error_pct: 0.6 } });
  assert.deepEqual(mag.map((r) => r[0]), ['hard iron (x y z)', 'soft iron', 'field strength', 'mag quality']);
  assert.equal(mag[0][1], '10.00 -5.00 2.00 µT');
  assert.equal(mag[2][1], '48.0 µT');
});
