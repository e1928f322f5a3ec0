// The replay's timeline bar: position / duration, play-pause, step, speed, loop, and a slider to seek
// (drag or click). Shown only while the stream is a replay (the gateway sends `timeline` messages);
// the operator controls it with `replay_control` messages, a viewer sees it move but cannot touch it.
// Every viewer follows the same position: the bar shows what the gateway's `timeline` says.

export const SPEEDS = [0.1, 0.25, 0.5, 1, 2, 4, 10];
const SEEK_EVERY_MS = 250; // while dragging: at most this often (the gateway allows 5 messages/s)

/** Recording time as mm:ss.mmm (hours first when there are any: h:mm:ss.mmm). */
export function clock(s) {
  if (!Number.isFinite(s) || s < 0) return '—';
  const ms = Math.round(s * 1000);
  const h = Math.floor(ms / 3_600_000);
  const m = Math.floor(ms / 60_000) % 60;
  const sec = (ms % 60_000) / 1000;
  const mmss = `${String(m).padStart(2, '0')}:${sec.toFixed(3).padStart(6, '0')}`;
  return h > 0 ? `${h}:${mmss}` : mmss;
}

/** When the recording started, local time, to the second ('' when the file does not tell). */
export function wallStartWhen(unixS) {
  if (!Number.isFinite(unixS)) return '';
  const d = new Date(unixS * 1000);
  if (Number.isNaN(d.getTime())) return '';
  const p = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}-${p(d.getMonth() + 1)}-${p(d.getDate())} ${p(d.getHours())}:${p(d.getMinutes())}:${p(d.getSeconds())}`;
}


export class Timeline {
  /**
   * @param {HTMLElement} bar  the (empty) timeline element
   * @param {import('./state.js').DashboardState} state
   * @param {import('./connection.js').Connection} connection
   */
  constructor(bar, state, connection) {
    this.bar = bar;
    this.state = state;
    this.connection = connection;
    this.version = -1;
    this.dragging = false;
    this._lastSeekMs = -Infinity;
    this._pendingSeek = null;
    bar.innerHTML = `
      <button type="button" data-testid="timeline-play" title="play / pause (at the end: play again)">play</button>
      <button type="button" data-testid="timeline-step" title="one sample forward (pauses)">step</button>
      <input type="range" data-testid="timeline-slider" min="0" max="1" step="0.001" value="0" aria-label="replay position">
      <span class="num" data-testid="timeline-position" title="recording time: 0 at its first sample">—</span>
      <span class="timeline-wall" data-testid="timeline-wall-start"><span class="wall-word">started </span><span class="wall-when"></span></span>
      <span class="timeline-state" data-testid="timeline-state">—</span>
      <label title="replay speed, times the recorded pace"><select data-testid="timeline-speed">
        ${SPEEDS.map((s) => `<option value="${s}">${s}×</option>`).join('')}</select></label>
      <label title="start again at the end"><input type="checkbox" data-testid="timeline-loop"> loop</label>`;
    const el = (id) => bar.querySelector(`[data-testid="${id}"]`);
    this.play = el('timeline-play');
    this.step = el('timeline-step');
    this.slider = el('timeline-slider');
    this.position = el('timeline-position');
    this.wallStart = el('timeline-wall-start');
    this.wallWhen = this.wallStart.querySelector('.wall-when');
    this.stateLabel = el('timeline-state');
    this.speed = el('timeline-speed');
    this.loop = el('timeline-loop');

    this.play.addEventListener('click', () => this.send({ action: state.replay.timeline?.state === 'playing' ? 'pause' : 'play' }));
    this.step.addEventListener('click', () => this.send({ action: 'step' }));
    this.speed.addEventListener('change', () => this.send({ action: 'speed', speed: Number(this.speed.value) }));
    this.loop.addEventListener('change', () => this.send({ action: 'loop', loop: this.loop.checked }));
    this.slider.addEventListener('input', () => { this.dragging = true; this._seekThrottled(Number(this.slider.value)); });
    this.slider.addEventListener('change', () => { this.dragging = false; this.seek(Number(this.slider.value)); });
  }

  send(fields) {
    return this.connection.send({ type: 'replay_control', ...fields });
  }

  seek(tS) {
    clearTimeout(this._pendingSeek);
    this._pendingSeek = null;
    this._lastSeekMs = performance.now();
    return this.send({ action: 'seek', t_s: tS });
  }

  _seekThrottled(tS) {
    const wait = this._lastSeekMs + SEEK_EVERY_MS - performance.now();
    clearTimeout(this._pendingSeek);
    if (wait <= 0) this.seek(tS);
    else this._pendingSeek = setTimeout(() => this.seek(tS), wait);
  }

  /** Frame loop: only when a timeline message (or the role) changed something. */
  update() {
    const st = this.state;
    const key = `${st.replay.version}:${st.link.role}`;
    if (key === this.version) return;
    this.version = key;
    const tl = st.replay.timeline;
    // a long recording plays its first rows while the rest loads: its end is not known yet, so the bar
    // says how much is read and the slider and step wait (the gateway refuses a seek until then)
    const loading = tl !== null && tl.loadProgress !== null && !Number.isFinite(tl.end_s);
    this.bar.hidden = tl === null || (!Number.isFinite(tl.end_s) && !loading);
    if (this.bar.hidden) return;
    const viewer = st.link.role === 'viewer';
    for (const c of [this.play, this.speed, this.loop]) c.disabled = viewer;
    for (const c of [this.step, this.slider]) c.disabled = viewer || loading;
    this.bar.dataset.state = loading ? 'loading' : tl.state;
    // while the gateway computes the filters over the recording (after a filter switch: the board
    // follows a straight run once it is done), say how far it is
    // (its title: the whole text, where a narrow bar cuts it short rather than wrap to a second row)
    this.stateLabel.textContent = loading ? `${tl.state} · loading the recording ${Math.round(100 * tl.loadProgress)} %`
      : tl.filtersProgress === null ? tl.state
        : `${tl.state} · computing filters ${Math.round(100 * tl.filtersProgress)} %`;
    this.stateLabel.title = this.stateLabel.textContent;
    this.play.textContent = tl.state === 'playing' ? 'pause' : tl.state === 'ended' ? 'play again' : 'play';
    const endS = loading ? tl.t_s : tl.end_s; // (not known while loading: the slider stays at its end)
    if (Number.isFinite(tl.start_s) && Number.isFinite(endS)) {
      this.slider.min = String(tl.start_s);
      this.slider.max = String(Math.max(endS, tl.start_s + 1e-3));
      if (!this.dragging) this.slider.value = String(tl.t_s);
    }
    // recording time: 0 at the first sample, the duration as the recordings list gives it
    this.position.textContent = `${clock(tl.t_s - tl.start_s)} / ${loading ? '…' : clock(tl.end_s - tl.start_s)}`;
    // (a narrow bar drops the word "started"; the title keeps it)
    const when = wallStartWhen(tl.wallStartUnixS);
    this.wallWhen.textContent = when;
    this.wallStart.title = when ? `the recording started ${when} (this computer's local time)` : '';
    this.wallStart.hidden = when === '';
    this.position.dataset.tS = String(tl.t_s);
    const speed = SPEEDS.includes(tl.speed) ? String(tl.speed) : null;
    if (speed !== null) this.speed.value = speed;
    this.loop.checked = tl.loop;
  }
}
