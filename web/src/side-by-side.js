// The side-by-side page (/side-by-side.html?streams=a,b): one compact view per stream, each with its
// own state and WebSocket (?stream=NAME&fields=q: the board, the angles and the health need no more)
// and the dashboard's own modules (Scene3D, the board model, Readouts, Health). One frame loop
// updates every view (each 3D view draws in its own render worker).

import { DashboardState } from './state.js';
import { Connection, defaultWsUrl } from './connection.js';
import { Scene3D } from './scene.js';
import { Readouts } from './readouts.js';
import { Health } from './health.js';
import { setThreeQuaternionFromWire, wireArrayFromThreeQuaternion } from './frames.js';

const STREAM_NAME = /^[A-Za-z][A-Za-z0-9_-]{0,31}$/; // as the gateway names streams (gateway/cli.py)

const params = new URLSearchParams(window.location.search);
const requested = (params.get('streams') || '').split(',').map((s) => s.trim()).filter(Boolean);
const names = [...new Set(requested)].filter((n) => STREAM_NAME.test(n));
const token = params.get('token');
const grid = document.querySelector('[data-testid="side-by-side-grid"]');
document.querySelector('[data-testid="stream-names"]').textContent = names.length ? names.join(' · ') : '—';
const dashboardLink = document.querySelector('[data-testid="dashboard-link"]');
if (token !== null) dashboardLink.href = `/?${new URLSearchParams({ token })}`;

/** The page URL for one stream's full dashboard (keeps the token). */
function dashboardUrl(name) {
  const q = new URLSearchParams({ stream: name });
  if (token !== null) q.set('token', token);
  return `/?${q}`;
}

function wsUrl(name) {
  const loc = new URL(window.location.href);
  loc.search = new URLSearchParams({ ...(token !== null ? { token } : {}), stream: name, fields: 'q' }).toString();
  return defaultWsUrl(loc);
}

function viewBox(name) {
  const box = document.createElement('section');
  box.className = 'sbs-view';
  box.dataset.testid = `stream-view-${name}`;
  box.dataset.stream = name;
  box.setAttribute('aria-label', `stream ${name}`);
  box.innerHTML = `
    <header class="sbs-head">
      <a class="sbs-name" data-testid="stream-name" title="open this stream's full dashboard"></a>
      <span class="conn" data-testid="connection" data-state="connecting">connecting</span>
      <span class="sbs-source" data-testid="source">—</span>
    </header>
    <div class="view sbs-3d"></div>
    <footer class="sbs-readouts">
      <span class="field"><span class="k">q</span> <span class="num" data-testid="quaternion">—</span></span>
      <span class="field"><span class="k">roll pitch yaw °</span> <span class="num" data-testid="euler">—</span></span>
      <span class="field"><span class="k">rate Hz</span> <span class="num" data-testid="rate">0.0</span></span>
      <span class="field"><span class="k">dropped</span> <span class="num" data-testid="dropped">0</span></span>
      <span class="field" title="filter health (mode, rejected / disturbed sensors, rest, gyro bias)"><span class="k">health</span> <span class="health" data-testid="health">—</span></span>
    </footer>`;
  const link = box.querySelector('[data-testid="stream-name"]');
  link.textContent = name;
  link.href = dashboardUrl(name);
  link.setAttribute('aria-label', `stream ${name}: its full dashboard`);
  return box;
}

const views = names.map((name) => {
  const box = viewBox(name);
  grid.append(box);
  const state = new DashboardState();
  const scene = new Scene3D(box.querySelector('.sbs-3d'), { renderScale: 'auto',
    label: `3D view of stream ${name}: the board in its orientation, world axes East North Up` });
  const board = scene.content.board;
  const connection = new Connection(state, wsUrl(name));
  return {
    name, state, scene, board, connection, shownVersion: -1,
    readouts: new Readouts(box, state),
    health: new Health(box.querySelector('[data-testid="health"]'), state),
  };
});

if (!names.length) {
  const note = document.createElement('p');
  note.className = 'sbs-empty';
  note.dataset.testid = 'side-by-side-empty';
  note.textContent = requested.length
    ? `no valid stream names in ?streams=${requested.join(',')}: names are letters, digits, - and _`
    : 'no streams given: open this page as /side-by-side.html?streams=a,b (the gateway prints it, the dashboard links it)';
  grid.append(note);
}

const wireQ = { w: 1, x: 0, y: 0, z: 0 };
function updateView(v, nowMs) {
  const st = v.state;
  if (st.hasSample && st.sampleVersion !== v.shownVersion) {
    wireQ.w = st.q[0]; wireQ.x = st.q[1]; wireQ.y = st.q[2]; wireQ.z = st.q[3];
    setThreeQuaternionFromWire(v.board.quaternion, wireQ);
    v.shownVersion = st.sampleVersion;
  }
  st.updateRate(nowMs);
  v.scene.render();
  v.readouts.update(nowMs);
  v.health.update();
}
/** Every view, each on its own: one that throws on what it was sent is noted and the others go on. */
function frame(nowMs) {
  for (const v of views) {
    try {
      updateView(v, nowMs);
    } catch (err) {
      v.state.noteUnshown(`stream ${v.name}`, `stream ${v.name}: ${err && err.message}`, err);
    }
  }
}
function loop(nowMs) {
  requestAnimationFrame(loop); // first: nothing in this frame can stop the next one
  frame(nowMs);
}
if (views.length) requestAnimationFrame(loop);
for (const v of views) v.connection.start();

document.querySelector('[data-testid="reset-views"]').addEventListener('click', () => {
  for (const v of views) v.scene.resetView();
});

// Test hooks: per stream name.
window.imuscopeSideBySide = {
  streams: () => views.map((v) => v.name),
  samplesReceived: (name) => views.find((v) => v.name === name)?.state.samplesReceived ?? null,
  source: (name) => views.find((v) => v.name === name)?.state.link.hello?.source?.spec ?? null,
  boardQuaternion: (name) => {
    const v = views.find((x) => x.name === name);
    return v ? wireArrayFromThreeQuaternion(v.board.quaternion) : null;
  },
  _internals: { views },
};
