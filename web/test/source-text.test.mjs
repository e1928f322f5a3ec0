// The top bar's source line (readouts.js sourceText): the board's name first where the OS names it,
// a replay's speed now.
import { test } from 'node:test';
import assert from 'node:assert/strict';

import { sourceText } from '../src/readouts.js';

const st = (over = {}) => ({
  source: { description: 'serial port /dev/ttyACM0 at 115200 baud', kind: 'serial' },
  config: { board: null },
  replay: { timeline: null },
  ...over,
});

test('a named board is named before its port', () => {
  assert.equal(sourceText(st()), 'serial port /dev/ttyACM0 at 115200 baud');
  assert.equal(sourceText(st({ config: { board: { id: 'usb-2341-0043-A0B1', name: 'Arduino Uno' } } })),
    'Arduino Uno on serial port /dev/ttyACM0 at 115200 baud');
});

test('no description reads as a dash, a replay with its speed', () => {
  assert.equal(sourceText(st({ source: { description: '', kind: 'sim' } })), '—');
  const replay = st({ source: { description: 'replay of run.csv', kind: 'replay' },
    replay: { timeline: { end_s: 10, speed: 4 } } });
  assert.equal(sourceText(replay), 'replay of run.csv at 4×');
});
