// The link line's words for the outputs beside the source's counters (readouts.js linkText).
import { test } from 'node:test';
import assert from 'node:assert/strict';

import { linkText } from '../src/readouts.js';

test('the link line names the broker and the lab outlets with their states', () => {
  const link = { format: 'sim', broker: 'connected', lsl: 'streaming', osc: 'sending' };
  assert.equal(linkText(link), 'sim · broker connected · LSL streaming · OSC sending');
  assert.equal(linkText({ format: 'sim' }), 'sim');
});
