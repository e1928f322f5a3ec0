// The page's words for what the gateway answered or what happened (the toasts): one module that the
// reducers, the connections and the views all take their wording from.

/** An `ack` in plain words, and its topic (the toast it replaces); null: nothing worth saying. */
export function ackText(msg) {
  const a = msg.action;
  switch (msg.request) {
    case 'tare': return { topic: 'heading', text: 'heading zeroed' };
    case 'untare': return { topic: 'heading', text: 'heading back to magnetic north' };
    case 'set_filter': return { topic: 'filter', text: `now running the ${msg.name} filter` };
    case 'compare': return { topic: 'compare', text: msg.name ? `now comparing with ${msg.name}` : 'comparison off' };
    case 'record': return { topic: 'record', text: a === 'start' ? `recording to ${msg.name}` : 'recording stopped' };
    case 'replay': return { topic: 'source', text: `replaying ${msg.name}` };
    case 'live': return { topic: 'source', text: 'back to the live source' };
    case 'marker': return { topic: 'marker', text: `marker ${msg.count}: “${msg.name}” at ${Number(msg.recording_s).toFixed(1)} s` };
    case 'calibrate': {
      const words = { start: 'calibration started', cancel: 'calibration cancelled', discard: 'calibration results dropped',
        finish: 'magnetometer sweep finished', save: 'calibration saved and applied',
        use: msg.calibration === 'none' ? 'no calibration for this run (the saved one is kept)' : 'saved calibration applied again' };
      return words[a] ? { topic: 'calibration', text: words[a] } : null;
    }
    case 'rotate_viewer_token': {
      // the link itself, for the operator to pass on (this page's address with the new token)
      const url = typeof msg.viewer_token === 'string' && typeof location !== 'undefined'
        ? ` ${location.origin}${location.pathname}?token=${encodeURIComponent(msg.viewer_token)}` : '';
      return { topic: 'share', text: `new viewer link:${url} (the old one no longer works; its viewers were told)` };
    }
    default: return null; // replay_control and others: the page shows their effect itself
  }
}

/** An `error` in plain words: the gateway's detail says what and why; only a refusal names itself. */
export function errorText(msg) {
  const detail = typeof msg.detail === 'string' && msg.detail ? msg.detail : 'the gateway refused the request';
  return msg.error === 'forbidden' ? `forbidden: ${detail}` : detail;
}

/** A source `status` in plain words (null for "connected": the chip says it). */
export function sourceText(state, detail) {
  const words = { lost: 'the sensor stopped sending', reconnected: 'the sensor is back', ended: 'the replay reached its end',
    error: 'the sensor failed; the gateway restarts it' };
  if (state === 'connected') return null;
  const what = words[state] || `sensor ${state}`;
  return detail ? `${what} (${detail})` : what;
}

/** A hello in another protocol version than this page's. */
export function protocolMismatchText(protocol) {
  return `gateway speaks protocol ${protocol}, dashboard expects 1`;
}

/** The connections' own notes (connection.js, mqtt-connection.js). */
export const LINK_WORDS = {
  notSent: 'not connected to the gateway: nothing was sent',
  readOnly: 'a view through a broker is read-only: nothing was sent',
  notJson: 'gateway sent a message that is not JSON',
  addressUnusable: (why) => `the gateway's address is not usable: ${why}`,
  brokerNotJson: (topic) => `broker sent a message that is not JSON on ${topic}`,
  brokerOptions: (url) => `?mqtt= needs ws://HOST:PORT (or wss://) and plain ?stream= / ?prefix= names; got ${url.slice(0, 80)}`,
  brokerUrl: (why) => `bad broker URL: ${why}`,
  brokerRefusedSubscription: (why) => `broker refused the subscription: ${why}`,
  broker: (why) => `the broker: ${why}`,
  gatewayOffline: 'the gateway is offline: waiting for it to come back',
  gatewayOfflineDetail: (reason) => `the gateway is offline${reason ? ` (${reason})` : ''}`,
};

/** A message the page could not show: the protocol's rules refused it, or a part of the page failed on it. */
export function unshownText(where) {
  return `a message could not be shown${where ? ` (${where})` : ''}`;
}

const MAX_DATE_S = 8.64e12; // the latest time a Date holds (beyond it toISOString throws)

/** A Unix time (s) as `2026-12-24 15:30 UTC`, to the minute; null for one no Date holds (null, NaN, 1e300). */
export function utcMinuteText(unixS) {
  if (!Number.isFinite(unixS) || Math.abs(unixS) >= MAX_DATE_S) return null;
  return `${new Date(unixS * 1000).toISOString().slice(0, 16).replace('T', ' ')} UTC`;
}
