// The noise report page's pure parts (noise-page.js): the read-off lines drawn on the Allan chart,
// the log axis labels, the chart's y range and the figures' wording.
import { test } from 'node:test';
import assert from 'node:assert/strict';

import { figureRows, logRange, logTick, parameterRows, readOffLines } from '../src/noise-page.js';

test('the read-off lines are N/sqrt(tau), 0.664 B and K sqrt(tau/3); a zero term draws nothing', () => {
  const [white, bias, walk] = readOffLines([1, 4], { white: 2, bias_instability: 1, random_walk: 3 });
  assert.deepEqual(white, [2, 1]);
  assert.deepEqual(bias, [0.664, 0.664]);
  assert.ok(Math.abs(walk[0] - 3 / Math.sqrt(3)) < 1e-12 && Math.abs(walk[1] - 3 * Math.sqrt(4 / 3)) < 1e-12);
  assert.deepEqual(readOffLines([1, 4], { white: 2, bias_instability: 1, random_walk: 0 })[2], [null, null]);
});

test('log axis labels keep small values and the y range follows the measured curves', () => {
  assert.deepEqual([1e-4, 0.01, 1, 100, 1e5].map(logTick), ['1e-4', '0.01', '1', '100', '1e5']);
  assert.equal(logTick(0), '');
  assert.deepEqual(logRange([[1e-3, 2e-3], [4e-4, null]]), [2e-4, 4e-3]);
});

test('the gyro figures name their customary units and the datasheet ratio', () => {
  const rows = figureRows('gyro', {
    arw_deg_rth: 0.4647, density_dps_rthz: 0.01101, bias_instability_deg_h: 18.05, bias_instability_tau_s: 40.4,
    rrw_deg_h_rth: 77.7, datasheet: { part: 'L3GD20H', says: 'rate noise density 0.011 dps/sqrt(Hz) typ.', board_over_datasheet: 0.996 },
  });
  assert.deepEqual(rows[0], ['angle random walk', '0.465 deg/√h (noise density 0.011 dps/√Hz)']);
  assert.equal(rows[1][1], '18.1 deg/h at τ = 40.4 s');
  assert.match(rows[3][1], /this board 1\.00 × the datasheet$/);
});

test('the implied filter parameters stand beside the current ones, and say which the filters take', () => {
  const rows = parameterRows([
    { parameter: 'vqf.rest_th_gyro_dps', current: 2, implied: 0.5725, applies: true, why: '' },
    { parameter: 'complementary.bias_time_constant_s', current: 0.5, implied: 28.4, applies: false, why: '' },
  ]);
  assert.deepEqual(rows, [['vqf.rest_th_gyro_dps', '2', '0.573', 'with noise --apply'],
    ['complementary.bias_time_constant_s', '0.5', '28.4', 'advice only']]);
});
