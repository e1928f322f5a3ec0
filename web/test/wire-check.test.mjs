// The page survives what it is sent: every message type's schema examples, mutated field by field
// (null, a wrong type, 1e300, Infinity as JSON's 1e400 parses, a huge array), through the real
// Connection.receive -> wire check -> dispatcher -> reducers. A message that breaks the protocol's rules
// is refused in one plain sentence and changes nothing; nothing throws; a good message after a bad one
// is taken. A reducer that throws is isolated.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync, readdirSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';

import { DashboardState } from '../src/state.js';
import { Connection } from '../src/connection.js';
import { checkMessage } from '../src/wire-check.js';

const ROOT = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const EXAMPLES_DIR = join(ROOT, 'protocol', 'v1', 'examples');
const examples = readdirSync(EXAMPLES_DIR).filter((f) => f.endsWith('.json'))
  .flatMap((f) => JSON.parse(readFileSync(join(EXAMPLES_DIR, f), 'utf8')));
const fullHello = examples.find((e) => e.message.type === 'hello' && e.case === 'full').message;

const HOSTILE = [null, 'x', true, {}, [], 1e300, -1e300, Infinity, -Infinity, NaN, new Array(20001).fill(0)];

/** Every path (as a list of keys) to a value inside `v`, the root excluded. */
function paths(v, prefix = []) {
  if (v === null || typeof v !== 'object') return [];
  const out = [];
  const keys = Array.isArray(v) ? (v.length ? [0] : []) : Object.keys(v);
  for (const k of keys) {
    out.push([...prefix, k]);
    out.push(...paths(v[k], [...prefix, k]));
  }
  return out;
}

function mutated(message, path, value) {
  const m = structuredClone(message);
  let node = m;
  for (const k of path.slice(0, -1)) node = node[k];
  node[path[path.length - 1]] = value;
  return m;
}

/** A page's state after the full hello, silenced console (the warnings are expected). */
function page() {
  const state = new DashboardState();
  const connection = new Connection(state, 'ws://127.0.0.1:1/ws');
  state.link.wsOpen = true;
  connection.receive(structuredClone(fullHello));
  return { state, connection };
}

const quiet = (fn) => {
  const warn = console.warn;
  console.warn = () => {};
  try { return fn(); } finally { console.warn = warn; }
};

test('every schema example passes the wire check', () => {
  for (const e of examples) assert.equal(checkMessage(e.message), null, `${e.message.type} ${e.case}`);
});

test('every field of every message, made hostile, is refused or taken without a throw', () => {
  let refused = 0;
  let cases = 0;
  quiet(() => {
    for (const e of examples.filter((x) => x.case === 'full')) {
      for (const path of paths(e.message)) {
        if (path[0] === 'type') continue;
        for (const value of HOSTILE) {
          cases++;
          const { state, connection } = page();
          const before = state.unshown.count;
          const message = mutated(e.message, path, value);
          assert.doesNotThrow(() => connection.receive(message), `${e.message.type} ${path.join('.')} = ${String(value).slice(0, 20)}`);
          const why = checkMessage(message);
          if (why) {
            refused++;
            assert.equal(state.unshown.count, before + 1, why);
            assert.match(state.unshown.last, /^[a-z_]+: \S.*$/, 'one plain line');
            assert.ok(!state.unshown.last.includes('\n'));
          }
        }
      }
    }
  });
  assert.ok(cases > 2000 && refused > cases * 0.6, `${refused} of ${cases} refused`); // (the rest: open objects, nullable fields)
});

test('a refused hello changes nothing, and the good one after it is taken (finding 1)', () => {
  const { state, connection } = page();
  const bad = [
    mutated(fullHello, ['streams'], [null, null]),
    mutated(fullHello, ['calibration', 'created_unix_s'], 1e300),
  ];
  quiet(() => { for (const m of bad) connection.receive(m); });
  assert.equal(state.unshown.count, 2);
  assert.ok(state.messages.some((m) => m.text.startsWith('a message could not be shown (hello: ')), JSON.stringify(state.messages));
  assert.deepEqual(state.link.hello.streams, fullHello.streams);
  const good = mutated(fullHello, ['stream'], 'other');
  connection.receive(good);
  assert.equal(state.link.hello.stream, 'other');
});

test("a reducer that throws is isolated: the others, and the next messages, go on", () => {
  const { state, connection } = page();
  const sample = examples.find((e) => e.message.type === 'sample' && e.case === 'full').message;
  const ring = state.ring;
  state.ring = { clear() {}, push() { throw new Error('boom'); } }; // the chart's part fails
  quiet(() => connection.receive(structuredClone(sample)));
  assert.equal(state.samplesReceived, 1); // the latest-sample reducer ran
  assert.match(state.unshown.last, /^sample: boom$/);
  state.ring = ring;
  connection.receive({ ...structuredClone(sample), seq: sample.seq + 1, t: sample.t + 1 });
  assert.equal(state.samplesReceived, 2);
  assert.equal(ring.count, 1);
});
