// The calibration sweep's sphere in DashboardState: what the gateway sends (field_uT, points
// corrected about the origin) is what the dashboard draws.

import { test } from 'node:test';
import assert from 'node:assert/strict';

import { DashboardState } from '../src/state.js';
import { dispatch } from '../src/dispatch.js';

const sweep = (extra) => ({
  type: 'calibration', state: 'running', step: 'mag', progress: 0.4, message: 'turn the board', quality: null,
  summary: null, points: [[40, 0, 0], [-40, 0, 0], [0, 40, 0], [0, -40, 0], [0, 0, 40]], missing: [[0, 0, -1]], ...extra,
});

test('the sphere has the fitted radius the gateway sends, about the origin', () => {
  const st = new DashboardState();
  dispatch(st, sweep({ field_uT: 47.25 }));
  assert.equal(st.cal.radius, 47.25);
  assert.deepEqual(st.cal.centre, [0, 0, 0]);
  assert.equal(st.calPointCount, 5);
  assert.equal(st.calMissingCount, 1);
});

test('before a fit (field_uT null) the radius is the points\' mean distance from the origin', () => {
  const st = new DashboardState();
  dispatch(st, sweep({ field_uT: null }));
  assert.equal(st.cal.radius, 40);
});
