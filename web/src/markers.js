// Markers: the operator drops a named marker into the running recording (the "marker" button beside
// "stop recording", or the M key), and a replay's markers are drawn on its timeline, with the previous /
// next buttons and a list to jump to one (a seek to its time).
//
// Dropping: M (or the button) notes the newest sample's sensor time at once and opens a small name field
// under the button ("marker N" selected: type over it or keep it); Enter drops the marker at the noted
// time, Escape (or leaving the field) drops nothing. The gateway checks the name (markers.py); its ack is a
// toast and the top bar counts the markers. Viewers have neither the button nor the key.
//
// The timeline: MarkerTimeline adds its ticks over the timeline's slider and its own buttons after the
// timeline's (timeline.js is not changed); it seeks through Timeline.seek.

import { clock } from './timeline.js';

const NAME_MAX = 64;

/** The name offered for the next marker of a recording that holds `count`. */
export function defaultMarkerName(count) {
  return `marker ${(Number.isInteger(count) && count >= 0 ? count : 0) + 1}`;
}

/** The t_s to seek to for marker `m` on timeline `tl`: its own t_s where the timeline runs on the same
 * clock (start_s + recording_s agrees with it), else start_s + recording_s. */
export function markerSeekTime(tl, m) {
  const byOffset = tl.start_s + m.recording_s;
  return Math.abs(byOffset - m.t_s) < 1e-3 ? m.t_s : byOffset;
}

/** The marker after (dir 1) or before (dir -1) time t, or null; a marker within 1 ms of t is "here". */
export function neighbourMarker(list, tl, t, dir) {
  const eps = 1e-3;
  if (dir > 0) return list.find((m) => markerSeekTime(tl, m) > t + eps) ?? null;
  for (let i = list.length - 1; i >= 0; i--) if (markerSeekTime(tl, list[i]) < t - eps) return list[i];
  return null;
}

function editable(target) {
  if (!target || !(target instanceof Element)) return false;
  return target.isContentEditable || ['INPUT', 'SELECT', 'TEXTAREA'].includes(target.tagName);
}

/** The "marker" button, the M key and the name field (the top bar, beside the record button). */
export class MarkerDrop {
  /**
   * @param {ParentNode} root
   * @param {import('./state.js').DashboardState} state
   * @param {(msg: object) => boolean} send
   */
  constructor(root, state, send) {
    this.state = state;
    this.send = send;
    this.pendingT = null;
    this.version = -1;
    this.button = Object.assign(document.createElement('button'), {
      type: 'button', className: 'operator-only marker-drop', textContent: 'marker', hidden: true,
      title: 'drop a named marker into the recording here (key M)' });
    this.button.dataset.testid = 'marker-drop';
    this.button.setAttribute('aria-keyshortcuts', 'M');
    this.prompt = document.createElement('span');
    this.prompt.className = 'marker-prompt operator-only';
    this.prompt.dataset.testid = 'marker-prompt';
    this.prompt.hidden = true;
    this.input = Object.assign(document.createElement('input'), { type: 'text', maxLength: NAME_MAX, spellcheck: false });
    this.input.dataset.testid = 'marker-name';
    this.input.setAttribute('aria-label', 'marker name (Enter: drop it, Escape: cancel)');
    const hint = Object.assign(document.createElement('span'), { className: 'marker-hint', textContent: 'Enter ↵ · Esc' });
    this.prompt.append(this.input, hint);
    // (its place, beside the record button, is in index.html: the bar does not move when this comes)
    root.querySelector('.bar-controls .marker-wrap').append(this.button, this.prompt);

    this.button.addEventListener('click', () => (this.prompt.hidden ? this.open() : this.confirm()));
    this.input.addEventListener('keydown', (e) => {
      if (e.key === 'Enter') { e.preventDefault(); this.confirm(); }
      if (e.key === 'Escape') { e.preventDefault(); e.stopPropagation(); this.cancel(); }
    });
    this.input.addEventListener('blur', () => {
      // (a click on the button confirms: it comes after this blur)
      setTimeout(() => { if (document.activeElement !== this.input && document.activeElement !== this.button) this.cancel(); }, 0);
    });
    document.addEventListener('keydown', (e) => {
      if ((e.key !== 'm' && e.key !== 'M') || e.ctrlKey || e.metaKey || e.altKey || e.repeat || editable(e.target)) return;
      if (!this.available()) return;
      e.preventDefault();
      this.open();
    });
  }

  /** A recording runs and this page is the operator's. */
  available() {
    return this.state.recording.state === 'running' && this.state.link.role !== 'viewer';
  }

  /** Notes the moment (the newest sample's sensor time) and asks for the name. */
  open() {
    if (!this.available()) return false;
    this.pendingT = Number.isFinite(this.state.t) ? this.state.t : null;
    this.input.value = defaultMarkerName(this.state.recording.markers);
    this.prompt.hidden = false;
    this.input.focus();
    this.input.select();
    return true;
  }

  confirm() {
    if (this.prompt.hidden) return false;
    const name = this.input.value.trim() || defaultMarkerName(this.state.recording.markers);
    const msg = { type: 'marker', name };
    if (this.pendingT !== null) msg.t_s = this.pendingT;
    this.close();
    return this.send(msg);
  }

  cancel() {
    this.close();
  }

  close() {
    const had = document.activeElement === this.input;
    this.prompt.hidden = true;
    this.pendingT = null;
    if (had) this.button.focus({ preventScroll: true });
  }

  update() {
    const key = `${this.state.recording.version}:${this.state.link.role}`;
    if (key === this.version) return;
    this.version = key;
    const on = this.available();
    this.button.hidden = !on;
    if (!on && !this.prompt.hidden) this.close();
  }
}

/** A replay's markers on the timeline: ticks over the slider, previous / next, and a list. */
export class MarkerTimeline {
  /**
   * @param {HTMLElement} bar  the timeline element (after Timeline has filled it)
   * @param {import('./state.js').DashboardState} state
   * @param {import('./timeline.js').Timeline} timeline
   */
  constructor(bar, state, timeline) {
    this.bar = bar;
    this.state = state;
    this.timeline = timeline;
    this.version = -1;
    this.slider = bar.querySelector('[data-testid="timeline-slider"]');
    this.ticks = Object.assign(document.createElement('div'), { className: 'timeline-markers' });
    this.ticks.dataset.testid = 'timeline-markers';
    this.tools = Object.assign(document.createElement('span'), { className: 'marker-tools', hidden: true });
    const button = (text, testid, label) => {
      const b = Object.assign(document.createElement('button'), { type: 'button', textContent: text, title: label });
      b.dataset.testid = testid;
      b.setAttribute('aria-label', label);
      return b;
    };
    this.prev = button('◀', 'marker-prev', 'jump to the previous marker');
    this.next = button('▶', 'marker-next', 'jump to the next marker');
    this.list = document.createElement('select');
    this.list.dataset.testid = 'marker-list';
    this.list.setAttribute('aria-label', 'jump to a marker');
    this.tools.append(this.prev, this.list, this.next);
    bar.append(this.ticks, this.tools);

    this.prev.addEventListener('click', () => this.step(-1));
    this.next.addEventListener('click', () => this.step(1));
    this.list.addEventListener('change', () => {
      const m = this.state.markers.list[Number(this.list.value)];
      this.list.value = '';
      if (m) this.jump(m);
    });
    this.ticks.addEventListener('click', (e) => {
      const tick = e.target.closest('[data-marker]');
      const m = tick && this.state.markers.list[Number(tick.dataset.marker)];
      if (m) this.jump(m);
    });
    if (typeof ResizeObserver !== 'undefined') new ResizeObserver(() => this.place()).observe(this.slider);
  }

  /** Seeks to marker `m` (the operator's page only: a viewer follows). */
  jump(m) {
    const tl = this.state.replay.timeline;
    if (!tl || this.state.link.role === 'viewer') return false;
    return this.timeline.seek(markerSeekTime(tl, m));
  }

  step(dir) {
    const tl = this.state.replay.timeline;
    if (!tl) return false;
    const m = neighbourMarker(this.state.markers.list, tl, tl.t_s, dir);
    return m ? this.jump(m) : false;
  }

  /** The ticks' strip over the slider's track. */
  place() {
    const s = this.slider;
    if (!s || this.bar.hidden) return;
    Object.assign(this.ticks.style, { left: `${s.offsetLeft}px`, top: `${s.offsetTop}px`, width: `${s.offsetWidth}px`,
      height: `${s.offsetHeight}px` });
  }

  update() {
    const st = this.state;
    const tl = st.replay.timeline;
    const key = `${st.markers.version}:${tl ? `${tl.start_s}:${tl.end_s}` : '-'}:${st.link.role}:${this.bar.hidden}`;
    if (key === this.version) return;
    this.version = key;
    const list = tl && Number.isFinite(tl.end_s) ? st.markers.list : [];
    this.tools.hidden = list.length === 0;
    this.ticks.hidden = list.length === 0;
    const viewer = st.link.role === 'viewer';
    for (const c of [this.prev, this.next, this.list]) c.disabled = viewer;
    const span = tl ? Math.max(tl.end_s - tl.start_s, 1e-3) : 1;
    this.ticks.replaceChildren(...list.map((m, i) => {
      // (a mark to point at; the list and the buttons are the keyboard's and the screen reader's way)
      const tick = document.createElement('span');
      tick.className = 'marker-tick';
      tick.dataset.marker = String(i);
      tick.dataset.testid = 'marker-tick';
      tick.setAttribute('aria-hidden', 'true');
      tick.title = `${m.name} · ${clock(markerSeekTime(tl, m) - tl.start_s)}`;
      const f = Math.min(Math.max((markerSeekTime(tl, m) - tl.start_s) / span, 0), 1);
      // the thumb's centre runs from half a thumb (8 px) in from each end of the track
      tick.style.left = `calc(8px + (100% - 16px) * ${f.toFixed(5)})`;
      return tick;
    }));
    const head = Object.assign(document.createElement('option'), { value: '', textContent: `markers (${list.length})` });
    this.list.replaceChildren(head, ...list.map((m, i) => Object.assign(document.createElement('option'), {
      value: String(i), textContent: `${clock(markerSeekTime(tl, m) - tl.start_s)} ${m.name}` })));
    this.list.value = '';
    this.place();
  }
}
