// The view through a broker (?mqtt=): a broker's hello never makes the page an operator's (anyone may
// publish one on a broker without the ACL), each topic carries only its own message type, and a
// subscription that stops delivering says since when and connects afresh. Issue 24 finding 11.

import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { dirname, join } from 'node:path';

import { DashboardState } from '../src/state.js';
import { MqttConnection } from '../src/mqtt-connection.js';

const ROOT = join(dirname(fileURLToPath(import.meta.url)), '..', '..');
const fullHello = JSON.parse(readFileSync(join(ROOT, 'protocol', 'v1', 'examples', 'hello.json'), 'utf8'))
  .find((e) => e.case === 'full').message;
const quiet = (fn) => {
  const warn = console.warn;
  console.warn = () => {};
  try { return fn(); } finally { console.warn = warn; }
};
const bytes = (msg) => new TextEncoder().encode(JSON.stringify(msg));
const OPTIONS = { url: 'ws://127.0.0.1:1', stream: 'main', prefix: 'imuscope', fields: 'all' };

test("a broker's hello never shows the operator's controls", () => {
  const state = new DashboardState();
  const mqtt = new MqttConnection(state, OPTIONS);
  assert.equal(state.link.role, 'viewer'); // from the start, before any hello
  const seen = [];
  const handle = mqtt.handleMessage.bind(mqtt);
  mqtt.handleMessage = (msg) => { seen.push(msg.role); handle(msg); }; // as the device panel hears it
  mqtt._onBrokerMessage('imuscope/main/hello', bytes({ ...fullHello, role: 'operator' }));
  assert.equal(state.link.role, 'viewer');
  assert.deepEqual(seen, ['viewer']);
  // a topic carries only its own message type
  quiet(() => mqtt._onBrokerMessage('imuscope/main/stats', bytes(fullHello)));
  assert.match(state.unshown.last, /the stats topic carried a hello/);
});

test('a subscription that stops delivering says since when', () => {
  const state = new DashboardState();
  const mqtt = new MqttConnection(state, OPTIONS);
  let destroyed = 0;
  mqtt.stopped = false;
  mqtt.client = { connected: true, stream: { destroy: () => { destroyed++; } } };
  mqtt.connectedAtMs = 1_000_000;
  mqtt._onBrokerMessage('imuscope/main/hello', bytes(fullHello));
  const last = mqtt.lastDataMs;
  mqtt._checkStall(last + 4000);
  assert.equal(state.link.reach.state, 'ok');
  mqtt._checkStall(last + 6000);
  assert.equal(state.link.reach.state, 'stalled');
  assert.equal(state.link.reach.sinceMs, last);
  assert.equal(destroyed, 1); // connects afresh
  mqtt._onBrokerMessage('imuscope/main/hello', bytes(fullHello));
  assert.equal(state.link.reach.state, 'stalled'); // (a retained hello is no data: samples end the stall)
  const samples = JSON.parse(readFileSync(join(ROOT, 'protocol', 'v1', 'examples', 'samples.json'), 'utf8'))[0].message;
  mqtt._onBrokerMessage('imuscope/main/samples', bytes(samples));
  assert.equal(state.link.reach.state, 'ok');
});
