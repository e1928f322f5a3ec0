// The noise settings panel's pure parts (noise-settings-panel.js): the date and the applied values in words.
import { test } from 'node:test';
import assert from 'node:assert/strict';

import { appliedRows, dateText } from '../src/noise-settings-panel.js';

test('the date is UTC to the minute, and an unknown one says so', () => {
  assert.equal(dateText(1766590200), '2025-12-24 15:30 UTC');
  assert.equal(dateText(null), 'unknown date');
  assert.equal(dateText(1e300), 'unknown date'); // no Date holds it: toISOString would throw
});

test('the applied values name their filter, what they set and their unit, in a fixed order', () => {
  const rows = appliedRows({ 'vqf.rest_th_gyro_dps': 0.5725, 'complementary.gain_per_s': 0.644 });
  assert.deepEqual(rows, [['complementary', 'tilt gain', '0.644 1/s'], ['vqf', 'rest: gyro threshold', '0.573 °/s']]);
  assert.deepEqual(appliedRows({ 'complementary.rest.gyro_std_radps': 0.01 }),
    [['complementary', 'rest: gyro spread', '0.573 °/s']]); // an angular rate in °/s, like the page
  assert.deepEqual(appliedRows({ 'new.thing': 1 }), [['new', 'new.thing', '1.00']]);
  assert.deepEqual(appliedRows(null), []);
});
