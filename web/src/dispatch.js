// The one dispatcher: every wire protocol message from the gateway (over /ws or through a broker) goes to
// the reducers of the concerns it touches, in a fixed order, each writing its own part of DashboardState.
// A `samples` batch is its samples one by one; a `history` goes to the reducers that start afresh from
// it (the charts), then is its samples between the counters' mark and their restoring (reducers/latest.js).
// A reducer that throws is isolated: the message is noted as not shown (DashboardState.noteUnshown) and
// the other reducers and messages go on.

import { linkReducer } from './reducers/link.js';
import { sourceReducer } from './reducers/source.js';
import { replayReducer } from './reducers/replay.js';
import { latestReducer, beginHistory, endHistory } from './reducers/latest.js';
import { comparedReducer } from './reducers/compared.js';
import { healthReducer } from './reducers/health.js';
import { configReducer } from './reducers/config.js';
import { calibrationReducer } from './reducers/calibration.js';
import { recordingReducer } from './reducers/recording.js';
import { chartReducer } from './reducers/chart.js';
import { notesReducer } from './reducers/notes.js';
import { markersReducer } from './reducers/markers.js';

// The order matters where one concern reads another's: health reads the sample's time (latest);
// compared and health see the config before the config reducer changes it (a comparison that starts or
// stops); the chart row is the sample as latest, compared and health left it.
const REDUCERS = {
  link: linkReducer, source: sourceReducer, replay: replayReducer, latest: latestReducer, compared: comparedReducer,
  health: healthReducer, config: configReducer, calibration: calibrationReducer, recording: recordingReducer,
  chart: chartReducer, notes: notesReducer, markers: markersReducer,
};

/** message type -> the reducers' handlers for it ([concern, handler]), in REDUCERS order. Unknown types
 * have none. */
const ROUTES = new Map();
for (const [concern, reducer] of Object.entries(REDUCERS)) {
  for (const [type, handler] of Object.entries(reducer)) {
    if (!ROUTES.has(type)) ROUTES.set(type, []);
    ROUTES.get(type).push([concern, handler]);
  }
}

function route(st, type, body) {
  const handlers = ROUTES.get(type);
  if (!handlers || !body || typeof body !== 'object') return;
  for (let i = 0; i < handlers.length; i++) {
    try {
      handlers[i][1](st, body);
    } catch (err) {
      st.noteUnshown(`${type} in the ${handlers[i][0]} state`, `${type}: ${err && err.message}`, err);
    }
  }
}

/** One parsed message into the state. */
export function dispatch(st, msg) {
  if (!msg || typeof msg !== 'object') return;
  switch (msg.type) {
    case 'samples':
      if (Array.isArray(msg.samples)) for (const s of msg.samples) route(st, 'sample', s);
      return;
    case 'history': {
      if (!Array.isArray(msg.samples)) return;
      route(st, 'history', msg); // (the charts start afresh from it)
      const mark = beginHistory(st);
      for (const s of msg.samples) {
        st.lastSeq = null; // decimated: no gaps to count
        route(st, 'sample', s);
      }
      endHistory(st, mark);
      return;
    }
    default:
      route(st, msg.type, msg);
  }
}
