// Text readouts. Called once per animation frame; writes the DOM only when a string changed. While the
// gateway is out of reach (state.stale) the orientation, rate and source state show "—", not old values.

import { applyAxisColourVars } from './axis-colours.js';
import { displayQuaternion, eulerDeg } from './display-frame.js';

const shownQ = [1, 0, 0, 0];
const shownEuler = { roll: 0, pitch: 0, yaw: 0 };

const RATE_EVERY_MS = 250; // the rate readout: steadier than per frame, still fresh

function fmt(v, digits) {
  if (!Number.isFinite(v)) return '—';
  const s = v.toFixed(digits);
  return s === `-${(0).toFixed(digits)}` ? s.slice(1) : s; // no "-0.0000"
}

/** The source line: the gateway's description of the source (after the board's name where the OS
 * names one: "Arduino Uno on serial port /dev/ttyACM0 ..."); a replay's with its speed now, from the
 * timeline ("replay of run.csv at 10×"): the description carries no speed, it changes while it plays. */
export function sourceText(st) {
  const board = st.config.board; // (the OS's name for a USB board, first: the port's name tells little)
  const text = board && st.source.description ? `${board.name} on ${st.source.description}` : st.source.description || '—';
  const tl = st.replay.timeline;
  const replaying = st.source.kind === 'replay' && tl !== null && Number.isFinite(tl.end_s) && Number.isFinite(tl.speed);
  return replaying ? `${text} at ${tl.speed}×` : text;
}

/** Link health in a few words: frames decoded, CRC errors, resyncs, sequence gaps (serial), then what
 * the gateway refused at its boundary (values out of range, rows rejected), the broker's state and the
 * lab outlets' (LSL, OSC). */
export function linkText(link) {
  if (!link) return '—';
  let text = '—';
  if ('frames_ok' in link) {
    text = `${link.format || '?'}: frames ${link.frames_ok} · crc errors ${link.crc_errors} · `
      + `resyncs ${link.bad_blocks} · gaps ${link.seq_gaps} (${link.frames_lost} lost)`;
  } else if ('lines_ok' in link) {
    text = `${link.format}: lines ${link.lines_ok} · rejected ${link.lines_rejected}`;
    if (link.lines_unknown > 0) text += ` · unknown ${link.lines_unknown}`; // a sketch's chatter, counted
  } else if (link.format) {
    text = `${link.format}`;
  } else if ('bytes_read' in link) {
    text = `waiting for data (${link.bytes_read} bytes)`;
  }
  const extra = [];
  if (link.out_of_range > 0) extra.push(`${link.out_of_range} out of range`);
  if (link.rejected > 0) extra.push(`${link.rejected} rows rejected`);
  if (link.sample_errors > 0) extra.push(`${link.sample_errors} failed`);
  if (typeof link.broker === 'string') extra.push(`broker ${link.broker}`);
  if (typeof link.lsl === 'string') extra.push(`LSL ${link.lsl}`);
  if (typeof link.osc === 'string') extra.push(`OSC ${link.osc}`);
  return extra.length ? `${text} · ${extra.join(' · ')}` : text;
}

export class Readouts {
  /** @param {import('./state.js').DashboardState} state */
  constructor(root, state) {
    this.state = state;
    applyAxisColourVars(); // the legend's and the page's axis colours (style.css: var(--x) ...)
    const el = (id) => root.querySelector(`[data-testid="${id}"]`);
    this.el = {
      connection: el('connection'),
      source: el('source'),
      filter: el('filter'),
      rate: el('rate'),
      dropped: el('dropped'),
      received: el('received'),
      quaternion: el('quaternion'),
      euler: el('euler'),
      tare: el('tare-yaw'),
      sourceState: el('source-state'),
      link: el('link'),
      sharedBadge: el('shared-badge'),
      streamPicker: el('stream-picker'),
      streamSelect: el('stream-select'),
      sideBySide: el('side-by-side'),
      compareAngle: el('compare-angle'),
      viewers: el('viewers'),
    };
    this.last = new Map();
    this.lastUiVersion = -1;
    this.lastRateMs = 0;
    this.lastComparing = null;
  }

  _set(key, text) {
    if (this.last.get(key) === text) return;
    this.last.set(key, text);
    const e = this.el[key];
    if (e) e.textContent = text;
  }

  update(nowMs) {
    const st = this.state;
    const stale = st.stale; // the gateway is out of reach (or refused the link): nothing here is current
    // in the display frame (display-frame.js; ENU: as the wire has them)
    const enu = st.displayFrame === 'ENU';
    const q = enu ? st.q : displayQuaternion(st.displayFrame, st.q[0], st.q[1], st.q[2], st.q[3], shownQ);
    this._set('quaternion', stale ? '—' : `${fmt(q[0], 4)} ${fmt(q[1], 4)} ${fmt(q[2], 4)} ${fmt(q[3], 4)}`);
    const e = enu ? st.euler : eulerDeg(q[0], q[1], q[2], q[3], shownEuler);
    this._set('euler', stale ? '—' : `${fmt(e.roll, 1)} ${fmt(e.pitch, 1)} ${fmt(e.yaw, 1)}`);
    this._set('dropped', String(st.dropped));
    this._set('received', String(st.samplesReceived));
    const comparing = st.config.compare !== null;
    if (comparing !== this.lastComparing && this.el.compareAngle) {
      this.lastComparing = comparing;
      this.el.compareAngle.closest('.field').hidden = !comparing;
    }
    this._set('compareAngle', comparing ? `${fmt(st.compared.angleDeg, 1)}` : '—');
    if (nowMs - this.lastRateMs > RATE_EVERY_MS || stale) {
      this.lastRateMs = nowMs;
      this._set('rate', stale ? '—' : fmt(st.rateHz, 1));
    }
    // the source line names a replay a replay, with its file and its speed now (the one place the speed
    // is shown besides the timeline's select; the rate stays the recording's sample rate)
    const source = sourceText(st);
    this._set('source', source);
    if (this.el.source && this.el.source.title !== source) this.el.source.title = source;

    if (st.uiVersion !== this.lastUiVersion) {
      this.lastUiVersion = st.uiVersion;
      this._set('connection', st.link.connection);
      if (this.el.connection) this.el.connection.dataset.state = st.link.connection;
      this._set('filter', st.config.filterName || '—');
      this._set('tare', `${fmt(st.config.tareYawDeg, 1)}°`);
      this._set('sourceState', st.source.state && !stale ? `${st.source.state}${st.source.detail ? ` (${st.source.detail})` : ''}` : '—');
      this._set('viewers', Number.isFinite(st.link.viewers) && !stale ? String(Math.max(0, st.link.viewers - 1)) : '—'); // others than this page
      this._set('link', linkText(st.source.counters));
      if (document.body.dataset.role !== (st.link.role || 'operator')) document.body.dataset.role = st.link.role || 'operator';
      if (this.el.sharedBadge) this.el.sharedBadge.hidden = st.link.role !== 'viewer';
      // the operator of a shared gateway can replace the viewer link (controls.js sends it)
      const rotate = document.querySelector('[data-testid="share-rotate"]');
      if (rotate) rotate.hidden = !(st.link.shared && st.link.role === 'operator');
      this._renderStreams(st);
    }
  }

  /** Several streams on this gateway: a picker (reloads the page on the chosen one) and a link to
   *  see them side by side; both keep the page's token. */
  _renderStreams(st) {
    const streams = (st.link.hello && Array.isArray(st.link.hello.streams)) ? st.link.hello.streams : [];
    const picker = this.el.streamPicker;
    if (!picker) return;
    picker.hidden = streams.length < 2;
    if (streams.length < 2) return;
    const select = this.el.streamSelect;
    const names = streams.map((s) => String(s.name));
    if (select.dataset.names !== names.join(',')) {
      select.dataset.names = names.join(',');
      select.replaceChildren(...streams.map((s) => {
        const o = document.createElement('option');
        o.value = String(s.name);
        o.textContent = `${s.name}: ${s.description || s.kind || ''}`;
        return o;
      }));
      select.onchange = () => {
        const params = new URLSearchParams(window.location.search);
        params.set('stream', select.value);
        window.location.search = params.toString();
      };
    }
    select.value = String(st.link.hello.stream);
    const token = new URLSearchParams(window.location.search).get('token');
    const query = new URLSearchParams({ streams: names.join(',') });
    if (token !== null) query.set('token', token);
    this.el.sideBySide.href = `/side-by-side.html?${query}`;
  }
}
