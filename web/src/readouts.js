// Text readouts (the test hooks live here). Called once per animation frame; writes the DOM only when
// a string changed.

const MESSAGE_SHOW_MS = 6000;

function fmt(v, digits) {
  if (!Number.isFinite(v)) return '—';
  const s = v.toFixed(digits);
  return s === `-${(0).toFixed(digits)}` ? s.slice(1) : s; // no "-0.0000"
}

/** Link health in a few words: frames decoded, CRC errors, resyncs, sequence gaps (serial), then what
 * the gateway refused at its boundary (values out of range, rows rejected) and the broker's state. */
function linkText(link) {
  if (!link) return '—';
  let text = '—';
  if ('frames_ok' in link) {
    text = `${link.format || '?'}: frames ${link.frames_ok} · crc errors ${link.crc_errors} · `
      + `resyncs ${link.bad_blocks} · gaps ${link.seq_gaps} (${link.frames_lost} lost)`;
  } else if ('lines_ok' in link) {
    text = `${link.format}: lines ${link.lines_ok} · rejected ${link.lines_rejected}`;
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
  return extra.length ? `${text} · ${extra.join(' · ')}` : text;
}

export class Readouts {
  /** @param {import('./state.js').DashboardState} state */
  constructor(root, state) {
    this.state = state;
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
      messages: el('messages'),
    };
    this.last = new Map();
    this.lastUiVersion = -1;
    this.lastRateMs = 0;
    this.shownMessages = 0;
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
    const q = st.q;
    this._set('quaternion', `${fmt(q[0], 4)} ${fmt(q[1], 4)} ${fmt(q[2], 4)} ${fmt(q[3], 4)}`);
    const e = st.euler;
    this._set('euler', `${fmt(e.roll, 1)} ${fmt(e.pitch, 1)} ${fmt(e.yaw, 1)}`);
    this._set('dropped', String(st.dropped));
    this._set('received', String(st.samplesReceived));
    const comparing = st.compare !== null;
    if (comparing !== this.lastComparing && this.el.compareAngle) {
      this.lastComparing = comparing;
      this.el.compareAngle.closest('.field').hidden = !comparing;
    }
    this._set('compareAngle', comparing ? `${fmt(st.angleDeg, 1)}` : '—');
    if (nowMs - this.lastRateMs > 250) {
      // a steadier number than per-frame, still fresh
      this.lastRateMs = nowMs;
      this._set('rate', fmt(st.rateHz, 1));
    }

    if (st.uiVersion !== this.lastUiVersion) {
      this.lastUiVersion = st.uiVersion;
      this._set('connection', st.connection);
      if (this.el.connection) this.el.connection.dataset.state = st.connection;
      this._set('source', st.sourceDescription || '—');
      if (this.el.source) this.el.source.title = st.sourceDescription || '';
      this._set('filter', st.filterName || '—');
      this._set('tare', `${fmt(st.tareYawDeg, 1)}°`);
      this._set('sourceState', st.sourceState ? `${st.sourceState}${st.sourceDetail ? ` (${st.sourceDetail})` : ''}` : '—');
      this._set('link', linkText(st.link));
      if (document.body.dataset.role !== (st.role || 'operator')) document.body.dataset.role = st.role || 'operator';
      if (this.el.sharedBadge) this.el.sharedBadge.hidden = st.role !== 'viewer';
      this._renderStreams(st);
      this._renderMessages(nowMs);
    } else if (this.shownMessages > 0 && nowMs - this._newestShownMs > MESSAGE_SHOW_MS) {
      this._renderMessages(nowMs);
    }
  }

  /** Several streams on this gateway: a picker (reloads the page on the chosen one) and a link to
   *  see them side by side; both keep the page's token. */
  _renderStreams(st) {
    const streams = (st.hello && Array.isArray(st.hello.streams)) ? st.hello.streams : [];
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
    select.value = String(st.hello.stream);
    const token = new URLSearchParams(window.location.search).get('token');
    const query = new URLSearchParams({ streams: names.join(',') });
    if (token !== null) query.set('token', token);
    this.el.sideBySide.href = `/side-by-side.html?${query}`;
  }

  _renderMessages(nowMs) {
    const box = this.el.messages;
    if (!box) return;
    const recent = this.state.messages.filter((m) => nowMs - m.atMs < MESSAGE_SHOW_MS).slice(-3);
    box.replaceChildren(...recent.map((m) => {
      const d = document.createElement('div');
      d.className = `msg msg-${m.kind}`;
      d.textContent = m.text;
      return d;
    }));
    this.shownMessages = recent.length;
    this._newestShownMs = recent.length ? recent[recent.length - 1].atMs : 0;
  }
}
