// The charts' time axis labels (web/src/charts.js secondsLabels): seconds from the replay's first
// sample, with the decimals the ticks' spacing needs.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { secondsLabels } from '../src/charts.js';

test('a robot clock (Unix seconds) reads as recording time', () => {
  assert.deepEqual(secondsLabels([1700000002, 1700000004, 1700000006], 1700000000), ['2s', '4s', '6s']);
});

test('ticks closer than a second keep apart', () => {
  assert.deepEqual(secondsLabels([0.5, 1, 1.5], 0), ['0.5s', '1.0s', '1.5s']);
  assert.deepEqual(secondsLabels([0.25, 0.5, 0.75], 0), ['0.25s', '0.50s', '0.75s']);
  assert.deepEqual(secondsLabels([1700000000.5, 1700000001], 1700000000), ['0.5s', '1.0s']);
});

test('whole seconds, live (origin 0), and a single tick', () => {
  assert.deepEqual(secondsLabels([10, 20], 0), ['10s', '20s']);
  assert.deepEqual(secondsLabels([7], 0), ['7s']);
});
