// Recording from the dashboard: the record button and the running recording's figures in the top bar
// (data-testid="record-toggle", "recording-status"), and the recordings panel ("recordings-panel":
// the /recordings list with download, replay and delete). Viewers see only that a recording runs:
// the buttons are .operator-only and their `recording` messages carry the state alone.
// The WebSocket handler writes state.recording (state.js); update() runs per frame and writes the DOM
// only when a version moved. The list is fetched when the panel opens, when a recording stops and
// after a delete.

import { PanelFocus } from './panel-focus.js';

/** `path` with the page's ?token=... (the operator's, when shared). */
export function withToken(path, loc = window.location) {
  const token = new URLSearchParams(loc.search).get('token');
  return token === null ? path : `${path}${path.includes('?') ? '&' : '?'}token=${encodeURIComponent(token)}`;
}

export function sizeText(bytes) {
  if (!Number.isFinite(bytes)) return '?';
  if (bytes < 1024) return `${bytes} B`;
  if (bytes < 1024 * 1024) return `${(bytes / 1024).toFixed(1)} KiB`;
  return `${(bytes / 1024 / 1024).toFixed(1)} MiB`;
}

export function durationText(s) {
  if (!Number.isFinite(s)) return '?';
  const m = Math.floor(s / 60);
  return m > 0 ? `${m} min ${(s - 60 * m).toFixed(0)} s` : `${s.toFixed(1)} s`;
}

function startText(unixS) {
  return Number.isFinite(unixS) ? new Date(unixS * 1000).toLocaleString() : '—';
}

/** The top bar's line: `● REC name · 12.3 s · 1234 rows · 245.0 KiB`, or `● recording` for a viewer. */
export function recordingStatusText(r) {
  if (r.state !== 'running') return r.error ? `recording stopped: ${r.error}` : '';
  if (!r.name) return '● recording';
  const rows = Number.isFinite(r.rows) ? `${r.rows} rows` : '? rows';
  const markers = r.markers > 0 ? ` · ${r.markers} marker${r.markers === 1 ? '' : 's'}` : '';
  return `● REC ${r.name} · ${durationText(r.durationS)} · ${rows} · ${sizeText(r.bytes)}${markers}`;
}

export class RecordingsPanel {
  /**
   * @param {ParentNode} root
   * @param {import('./state.js').DashboardState} state
   * @param {(msg: object) => boolean} send
   */
  constructor(root, state, send) {
    this.state = state;
    this.send = send;
    const el = (id) => root.querySelector(`[data-testid="${id}"]`);
    this.recordButton = el('record-toggle');
    this.formatSelect = el('record-format');
    this.status = el('recording-status');
    this.toggle = el('recordings-toggle');
    this.panel = el('recordings-panel');
    this.list = el('recordings-list');
    this.note = el('recordings-note');
    this.liveButton = el('recordings-live');
    this.open = false;
    this.entries = [];
    this.listVersion = 0;
    this.shownListVersion = -1;
    this.recordingVersion = -1;
    this.sourceVersion = -1;
    this.lastState = 'stopped';

    this.recordButton.addEventListener('click', () => this.toggleRecording());
    this.focus = new PanelFocus(this.panel, () => this.setOpen(false));
    this.toggle.addEventListener('click', () => this.setOpen(!this.open));
    el('recordings-close').addEventListener('click', () => this.setOpen(false));
    el('recordings-refresh').addEventListener('click', () => this.refresh());
    this.liveButton.addEventListener('click', () => this.send({ type: 'live' }));
  }

  toggleRecording() {
    const running = this.state.recording.state === 'running';
    return this.send(running ? { type: 'record', action: 'stop' }
      : { type: 'record', action: 'start', format: this.formatSelect.value || 'csv' });
  }

  setOpen(open) {
    this.open = Boolean(open);
    this.panel.hidden = !this.open;
    this.toggle.setAttribute('aria-expanded', String(this.open));
    this.toggle.classList.toggle('active', this.open);
    if (this.open) {
      this.focus.opened();
      this.refresh();
    } else this.focus.closed();
  }

  /** Fetches /recordings; the list is drawn by the next update(). */
  async refresh() {
    try {
      const response = await fetch(withToken('/recordings'), { cache: 'no-store' });
      if (!response.ok) throw new Error(`${response.status} ${(await response.text()).trim()}`);
      const body = await response.json();
      this.entries = Array.isArray(body.recordings) ? body.recordings : [];
      this.noteText = '';
    } catch (err) {
      this.noteText = `cannot list the recordings: ${err.message}`;
    }
    this.listVersion++;
    return this.entries;
  }

  /** Asks first; true if the file was deleted. */
  async remove(name, confirmed = window.confirm(`Delete the recording ${name}? This cannot be undone.`)) {
    if (!confirmed) return false;
    const response = await fetch(withToken(`/recordings/${encodeURIComponent(name)}`), { method: 'DELETE' });
    if (!response.ok) this.state.note('error', `delete ${name}: ${(await response.text()).trim()}`);
    await this.refresh();
    return response.ok;
  }

  /** Plays a recording; `topic`: which IMU topic of an MCAP (none: the gateway's pick). */
  replay(name, topic) {
    return this.send(topic ? { type: 'replay', name, topic } : { type: 'replay', name });
  }

  update() {
    const st = this.state;
    const r = st.recording;
    if (st.recording.version !== this.recordingVersion) {
      this.recordingVersion = st.recording.version;
      const running = r.state === 'running';
      const text = recordingStatusText(r);
      this.status.textContent = text;
      this.status.hidden = text === '';
      this.status.dataset.state = r.state;
      this.recordButton.textContent = running ? 'stop recording' : 'record';
      this.recordButton.setAttribute('aria-pressed', String(running));
      this.recordButton.classList.toggle('recording', running);
      this.formatSelect.disabled = running;
      if (this.lastState === 'running' && !running && this.open) this.refresh();
      this.lastState = r.state;
    }
    if (st.source.version !== this.sourceVersion) {
      this.sourceVersion = st.source.version;
      this.liveButton.hidden = st.source.kind !== 'replay';
    }
    if (this.open && this.listVersion !== this.shownListVersion) {
      this.shownListVersion = this.listVersion;
      this.note.textContent = this.noteText || (this.entries.length ? '' : 'no recordings yet');
      this.list.replaceChildren(...this.entries.map((e) => this._row(e)));
    }
  }

  _row(e) {
    const tr = document.createElement('tr');
    tr.dataset.name = e.name;
    const cell = (text, cls) => {
      const td = document.createElement('td');
      td.textContent = text;
      if (cls) td.className = cls;
      tr.append(td);
      return td;
    };
    cell(e.name, 'rec-name');
    cell(startText(e.start));
    cell(durationText(e.duration_s), 'num');
    cell(Number.isFinite(e.rows) ? String(e.rows) : '?', 'num rec-rows');
    cell(sizeText(e.bytes), 'num');
    cell(e.format || '?');
    const actions = cell('', 'rec-actions');
    const link = document.createElement('a');
    link.href = withToken(`/recordings/${encodeURIComponent(e.name)}`);
    link.download = e.name;
    link.textContent = 'download';
    link.setAttribute('aria-label', `download ${e.name}`);
    actions.append(link);
    if (Number.isInteger(e.markers) && e.markers > 0) { // its markers, as a file (the CSV's sidecar; an MCAP holds them)
      const markers = Object.assign(document.createElement('a'), { textContent: `markers (${e.markers})` });
      markers.href = withToken(`/recordings/${encodeURIComponent(e.name)}/markers`);
      markers.download = `${e.name.replace(/\.(csv|mcap)$/, '')}.markers.json`;
      markers.dataset.testid = 'recording-markers';
      markers.setAttribute('aria-label', `download the markers of ${e.name}`);
      actions.append(' ', markers);
    }
    if (e.running) {
      actions.append(' recording…');
      return tr;
    }
    const button = (label, testid, onClick) => {
      const b = document.createElement('button');
      b.type = 'button';
      b.textContent = label;
      b.dataset.testid = testid;
      b.setAttribute('aria-label', `${label} ${e.name}`);
      b.addEventListener('click', onClick);
      actions.append(' ', b);
    };
    const topics = Array.isArray(e.topics) ? e.topics.filter((t) => typeof t === 'string').slice(0, 50) : [];
    let pick = null;
    if (e.format === 'mcap' && topics.length > 1) {  // several IMU topics: the operator picks one
      pick = document.createElement('select');
      pick.dataset.testid = 'recording-topic';
      pick.setAttribute('aria-label', `IMU topic of ${e.name}`);
      for (const t of topics) {
        const option = document.createElement('option');
        option.value = t;
        option.textContent = t;
        pick.append(option);
      }
      actions.append(' ', pick);
    }
    const playable = e.format === 'csv' || (e.format === 'mcap' && (e.topics == null || topics.length > 0));
    if (playable) button('replay', 'recording-replay', () => this.replay(e.name, pick ? pick.value : undefined));
    const noise = Object.assign(document.createElement('a'), { textContent: 'noise', target: '_blank' });
    noise.href = withToken(`/noise.html?recording=${encodeURIComponent(e.name)}`); // the noise report page
    noise.setAttribute('aria-label', `noise report of ${e.name}`);
    actions.append(' ', noise);
    button('delete', 'recording-delete', () => this.remove(e.name));
    return tr;
  }
}
