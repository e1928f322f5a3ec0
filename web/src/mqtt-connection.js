// Read-only viewer through an MQTT broker (`/?mqtt=ws://BROKER:PORT&stream=NAME`), over MQTT-over-WebSocket
// with the `mqtt` package. It feeds DashboardState the same wire protocol messages the gateway's WebSocket
// gives (Connection.handleMessage), from the topics the gateway publishes (gateway/mqtt_publisher.py):
//   PREFIX/STREAM/hello    retained: the viewer hello
//   PREFIX/STREAM/status   retained: {"state":"online"|"offline",...} (offline: the gateway's last will)
//   PREFIX/STREAM/samples  full samples, batched ({"type":"samples","samples":[...]}) — the default
//   PREFIX/STREAM/q        compact orientation at a lower rate (&fields=q: orientation only)
//   PREFIX/STREAM/stats    the once-a-second stats
// It never publishes: the broker's ACL gives viewers read access only. What comes through a broker is
// checked like what comes over /ws (Connection.receive), each topic carries only its own message type,
// and a broker's hello never makes the page an operator's. A subscription that stops delivering (a
// broker that dropped us silently, a message over its size limit) shows "no data from the broker
// since HH:MM:SS" and the page connects afresh.

import mqtt from 'mqtt';
import { Connection } from './connection.js';
import { setSourceState } from './reducers/source.js';
import { LINK_WORDS } from './wording.js';

const RECONNECT_MS = 1000;
// stats come once a second: this long with nothing at all from a connected broker is a stalled subscription
const STALL_AFTER_MS = 5000;
const STALL_CHECK_MS = 1000;
/** the message types each topic may carry */
const TOPIC_TYPES = { hello: ['hello'], samples: ['samples', 'sample'], stats: ['stats'], q: ['sample'] };
const SOURCE_STATES = ['connecting', 'connected', 'lost', 'reconnected', 'ended', 'error'];
const DEFAULT_PREFIX = 'imuscope';
const TOPIC_LEVEL = /^[^+#/\u0000]+$/;

/** {url, stream, prefix, fields} from the page's query, or null when there is no ?mqtt=. */
export function mqttOptionsFromPage(loc = window.location) {
  const page = new URLSearchParams(loc.search);
  const url = page.get('mqtt');
  if (!url) return null;
  const prefix = page.get('prefix') || DEFAULT_PREFIX;
  return {
    url,
    stream: page.get('stream') || 'main',
    prefix,
    fields: page.get('fields') === 'q' ? 'q' : 'all',
  };
}

/** The topics to subscribe to, one per kind of message. */
export function topicsFor({ prefix, stream, fields }) {
  const base = `${prefix}/${stream}`;
  return [`${base}/hello`, `${base}/status`, `${base}/stats`, fields === 'q' ? `${base}/q` : `${base}/samples`];
}

export class MqttConnection extends Connection {
  /** @param {import('./state.js').DashboardState} state */
  constructor(state, options) {
    super(state, options.url);
    this.options = options;
    this.client = null;
    this.decoder = new TextDecoder();
    this.lastDataMs = -Infinity; // wall clock of the last message from the broker
    this.connectedAtMs = NaN; // of the last connect
    this._stallTimer = null;
    state.link.via = 'broker';
    state.link.role = 'viewer';
  }

  start() {
    const st = this.state;
    const { url, prefix, stream } = this.options;
    if (!/^wss?:\/\//.test(url) || !prefix.split('/').every((l) => TOPIC_LEVEL.test(l)) || !TOPIC_LEVEL.test(stream)) {
      st.note('error', LINK_WORDS.brokerOptions(url));
      st.setConnection('disconnected');
      return;
    }
    this.stopped = false;
    st.setConnection('connecting');
    let client;
    try {
      client = mqtt.connect(url, { protocolVersion: 4, clean: true, reconnectPeriod: RECONNECT_MS, connectTimeout: 10000,
        clientId: `imuscope-view-${Math.random().toString(16).slice(2, 10)}` });
    } catch (err) {
      st.note('error', LINK_WORDS.brokerUrl(err.message));
      st.setConnection('disconnected');
      return;
    }
    this.client = client;
    client.on('connect', () => {
      this.everOpened = true;
      st.link.wsOpen = true; // "connected" once the retained hello says the source is up
      this.connectedAtMs = Date.now(); // (the stall clock starts at the subscription)
      if (st.link.reach.state !== 'stalled') st.setReach('ok', 'broker'); // (a stall ends with data only)
      client.subscribe(topicsFor(this.options), { qos: 0 }, (err) => {
        if (err) st.note('error', LINK_WORDS.brokerRefusedSubscription(err.message));
      });
    });
    client.on('message', (topic, payload) => this._timed(() => this._onBrokerMessage(topic, payload)));
    client.on('reconnect', () => {
      this.reconnects++;
      if (!st.stale) st.setConnection('reconnecting');
    });
    client.on('close', () => {
      st.link.wsOpen = false;
      // the broker went away (or never answered): what the page shows is stale until it is back
      if (!this.stopped && st.link.reach.state !== 'stalled') st.setReach('unreachable', 'broker');
    });
    client.on('error', (err) => st.note('error', LINK_WORDS.broker(err.message), 'link'));
    clearInterval(this._stallTimer);
    this._stallTimer = setInterval(() => this._checkStall(), STALL_CHECK_MS);
  }

  /** Nothing from a connected broker for STALL_AFTER_MS since the last message (or the connect): say since
   * when, and connect afresh (the socket is dropped; the client's own reconnecting takes over). */
  _checkStall(nowMs = Date.now()) {
    const st = this.state;
    const client = this.client;
    if (this.stopped || !client || !client.connected) return;
    const since = Math.max(this.lastDataMs, this.connectedAtMs);
    if (!(nowMs - since > STALL_AFTER_MS)) return;
    st.setReach('stalled', 'broker', Number.isFinite(this.lastDataMs) ? this.lastDataMs : this.connectedAtMs);
    if (client.stream && typeof client.stream.destroy === 'function') client.stream.destroy();
  }

  stop() {
    this.stopped = true;
    clearInterval(this._stallTimer);
    this._stallTimer = null;
    if (this.client) this.client.end(true);
    this.client = null;
    this.state.link.wsOpen = false;
    this.state.setReach('ok');
    this.state.setConnection('disconnected');
  }

  /** Read-only: nothing goes back through the broker. */
  send(obj) {
    this.state.note('error', LINK_WORDS.readOnly, 'link');
    return false;
  }

  _onBrokerMessage(topic, payload) {
    const st = this.state;
    this.lastDataMs = Date.now();
    const kind = topic.slice(topic.lastIndexOf('/') + 1);
    if (st.link.reach.state === 'stalled' && (kind === 'samples' || kind === 'q')) { // (samples end a stall)
      st.setReach('ok', 'broker');
      if (st.source.state) setSourceState(st, st.source.state, st.source.detail);
    }
    let msg;
    try {
      msg = JSON.parse(this.decoder.decode(payload));
    } catch {
      st.note('error', LINK_WORDS.brokerNotJson(topic));
      return;
    }
    if (kind === 'status') {
      this._onGatewayStatus(msg);
      return;
    }
    if (!Object.hasOwn(TOPIC_TYPES, kind)) return;
    if (kind === 'q' && msg && typeof msg === 'object' && !Array.isArray(msg)) msg = { type: 'sample', ...msg };
    if (!msg || !TOPIC_TYPES[kind].includes(msg.type)) {
      st.noteUnshown(`${kind} topic`, `the ${kind} topic carried ${msg && typeof msg.type === 'string' ? `a ${msg.type.slice(0, 40)}` : 'no protocol message'}`);
      return;
    }
    this.receive(msg);
  }

  /** Through a broker the page is a viewer, whatever a hello there says (its device panel too). */
  receive(msg) {
    super.receive(msg && msg.type === 'hello' && msg.role !== 'viewer' ? { ...msg, role: 'viewer' } : msg);
  }

  /** The gateway's own link to the broker: "offline" (a clean stop or its last will) shows as lost. */
  _onGatewayStatus(msg) {
    const st = this.state;
    if (!msg || typeof msg !== 'object') return;
    if (msg.state === 'offline') {
      setSourceState(st, 'lost', LINK_WORDS.gatewayOfflineDetail(typeof msg.reason === 'string' ? msg.reason.slice(0, 200) : ''));
      st.note('info', LINK_WORDS.gatewayOffline, 'source');
    } else if (msg.state === 'online' && st.source.state === 'lost' && st.link.hello) {
      setSourceState(st, SOURCE_STATES.includes(msg.source_state) ? msg.source_state : st.link.hello.state || 'connected', '');
    }
  }
}

/** The MqttConnection the page's ?mqtt=...&stream=...&prefix=...&fields=... asks for. */
export function mqttConnectionFromPage(state, loc = window.location) {
  return new MqttConnection(state, mqttOptionsFromPage(loc));
}
