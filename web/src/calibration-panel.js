// Calibration panel (toggle: data-testid="calibration-toggle", panel: "calibration-panel"; Escape or
// the close button closes it): the saved calibration's summary (hello / config / stats), buttons that
// start a step (or all three) / finish the sweep / cancel / save / discard, the running step's
// progress and message, the six faces of the accelerometer step, each a small drawing of the board in
// that pose (board-pose.js; done ticked, the next one marked, the one the board is on outlined),
// the magnetometer sweep's four live figures and point cloud, every finished (unsaved) result in
// numbers with units, the file the last save wrote, and the steps this source cannot do.
// update() runs per frame; it writes the DOM only when the state's versions moved, and renders the
// point cloud only while the panel is open.

import { RAD2DEG } from './frames.js';
import { PointCloudView } from './point-cloud.js';
import { poseSvg } from './board-pose.js';
import { PanelFocus } from './panel-focus.js';
import { utcMinuteText } from './wording.js';
import { deviceLabel } from './device-name.js';

const STEPS = ['gyro', 'accel', 'mag'];
const STEP_WORDS = { gyro: 'gyro', accel: 'accelerometer', mag: 'magnetometer' };
const FACES = ['+z', '-z', '+x', '-x', '+y', '-y']; // the order the gateway asks for them
const FACE_WORDS = { // (the gateway's hints, for the drawings' names before any message)
  '+z': 'board flat, components up', '-z': 'board flat, upside down', '+x': 'standing on its USB-jack end',
  '-x': 'standing on the end opposite the USB jack', '+y': 'standing on its right edge', '-y': 'standing on its left edge',
};
function fmt(v, d) {
  return Number.isFinite(v) ? v.toFixed(d) : '?';
}

/** The one-line summary: `uncalibrated` or `gyro ✓ accel ✓ mag ✓ (gaps 3 %, fit 1.2 %)`. */
export function calibrationStateText(c) {
  if (!c) return 'uncalibrated';
  const parts = STEPS.map((s) => `${s} ${c[s] ? '✓' : '✗'}`).join(' ');
  const q = c.mag_quality;
  const qs = c.mag && q && typeof q === 'object'
    ? ` (gaps ${fmt(q.gaps_pct, 0)} %, fit ${fmt(q.fit_error_pct, 1)} %)` : '';
  return parts + qs;
}

const asIs = (id) => id;

/** name: a device id -> its words (device-name.js: `Arduino Uno (usb-2341-0043-…A0B1)`). */
export function detailsText(c, name = asIs) {
  if (!c) return 'raw sensor values are used (no calibration applied)';
  const out = [];
  if (c.device) out.push(`device ${name(c.device)}`);
  const created = utcMinuteText(c.created_unix_s);
  if (created) out.push(`created ${created}`);
  if (c.mounting) out.push(`mounting ${c.mounting}`);
  if (Number.isFinite(c.heading_offset_deg)) out.push(`heading offset ${c.heading_offset_deg.toFixed(1)}°`);
  const q = c.mag_quality;
  if (q && typeof q === 'object') {
    const dip = Number.isFinite(c.dip_deg) ? `, dip ${c.dip_deg.toFixed(1)}° (the filters start from this field)` : '';
    out.push(`mag: spread ${fmt(q.spread_pct, 1)} %, field ${fmt(q.field_uT, 1)} µT${dip}`);
  }
  return out.join(' · ');
}

const when = (c) => utcMinuteText(c.created_unix_s) ?? 'an unknown date';
const covers = (c) => STEPS.filter((s) => c[s]).map((s) => STEP_WORDS[s]).join(', ') || 'nothing';

/** Which calibration this run applies, in one line: whose, from when, what it covers (or none, and
 * whether a saved one is kept). applied: config.calibration; stored: the `calibration` message's
 * (undefined until the panel asked); unsaved: the finished steps not saved yet (applied at once). */
export function appliedText(applied, stored, unsaved = [], name = asIs) {
  if (applied && unsaved.length) {
    return `applied to this run: device ${name(applied.device)}, made ${when(applied)}: ${covers(applied)} (not saved yet: ${unsaved.map((s) => STEP_WORDS[s]).join(', ')})`;
  }
  if (applied) return `applied to this run: device ${name(applied.device)}, saved ${when(applied)}: ${covers(applied)}`;
  if (stored) return `applied to this run: none (the saved calibration of device ${name(stored.device)} from ${when(stored)} is kept)`;
  return 'applied to this run: none (no saved calibration of this device)';
}

/** The sweep's live figures, MotionCal's four numbers and the field. */
export function figuresText(q) {
  if (!q) return '';
  const parts = [];
  if ('gaps_pct' in q) parts.push(`gaps ${fmt(q.gaps_pct, 0)} %`);
  if ('spread_pct' in q) parts.push(`variance ${fmt(q.spread_pct, 1)} %`);
  if ('wobble_pct' in q) parts.push(`wobble ${fmt(q.wobble_pct, 1)} %`);
  if ('fit_error_pct' in q) parts.push(`fit error ${fmt(q.fit_error_pct, 1)} %`);
  if ('field_uT' in q) parts.push(`field ${fmt(q.field_uT, 1)} µT`);
  return parts.join(' · ');
}

const vec = (v, d, unit) => (Array.isArray(v) ? `${v.map((x) => fmt(x, d)).join(' ')} ${unit}` : '?');

/** A finished step's result, in words and numbers with units: [[label, text], ...]. */
export function resultRows(step, r) {
  if (!r) return [];
  if (step === 'gyro') {
    const dps = Array.isArray(r.offset_radps) ? r.offset_radps.map((x) => x * RAD2DEG) : null;
    return [['gyro offsets (x y z)', vec(dps, 3, '°/s')]];
  }
  if (step === 'accel') {
    const q = r.quality || {};
    const rows = [['accel offsets (x y z)', vec(r.offset_mps2, 3, 'm/s²')]];
    if (Array.isArray(r.scale)) rows.push(['accel scales (x y z)', vec(r.scale, 4, '')]);
    if (Array.isArray(r.matrix)) rows.push(['accel matrix', r.matrix.map((row) => vec(row, 4, '')).join(' / ')]);
    rows.push(['accel fit', `residual ${fmt(q.residual_rms_mg, 1)} mg rms, face tilt up to ${fmt(q.max_face_tilt_deg, 1)}°, ${fmt(q.poses, 0)} poses`]);
    return rows;
  }
  const q = r.quality || {};
  return [
    ['hard iron (x y z)', vec(r.hard_iron_uT, 2, 'µT')],
    ['soft iron', Array.isArray(r.soft_iron) ? r.soft_iron.map((row) => vec(row, 3, '')).join(' / ') : '?'],
    ['field strength', `${fmt(r.field_uT, 1)} µT`],
    ['mag quality', `gaps ${fmt(q.gaps_pct, 0)} % · variance ${fmt(q.spread_pct, 1)} % · wobble ${fmt(q.wobble_pct, 1)} % · fit error ${fmt(q.fit_error_pct, 1)} %`],
  ];
}

function runText(c) {
  if (c.state === 'running') return `${STEP_WORDS[c.step] || c.step || ''} step running`;
  if (c.state === 'done') return 'finished: save or discard';
  if (c.state === 'failed') return 'failed';
  return 'idle';
}

export class CalibrationPanel {
  /**
   * @param {ParentNode} root
   * @param {import('./state.js').DashboardState} state
   * @param {(msg: object) => boolean} send
   */
  constructor(root, state, send) {
    this.state = state;
    this.send = send;
    const el = (id) => root.querySelector(`[data-testid="${id}"]`);
    this.toggle = el('calibration-toggle');
    this.panel = el('calibration-panel');
    this.el = {
      state: el('calibration-state'),
      details: el('calibration-details'),
      run: el('calibration-run'),
      progress: el('calibration-progress'),
      message: el('calibration-message'),
      result: el('calibration-result'),
      cloudBox: el('calibration-cloud-box'),
      cancel: el('calibrate-cancel'),
      save: el('calibrate-save'),
      finish: el('calibrate-finish'),
      discard: el('calibrate-discard'),
      unavailable: el('calibration-unavailable'),
      faces: el('calibration-faces'),
      results: el('calibration-results'),
      saved: el('calibration-saved'),
      applied: el('calibration-applied'),
      use: el('calibration-use'),
    };
    this.startButtons = [...STEPS, 'all'].map((s) => el(`calibrate-${s}`));
    this.faceCells = {};
    for (const f of FACES) {
      const cell = document.createElement('div');
      cell.className = 'cal-face';
      cell.setAttribute('data-testid', `calibration-face-${f}`);
      cell.dataset.up = f[0];
      const label = document.createElement('span');
      label.className = 'face-label';
      cell.append(poseSvg(f, `${f} up: ${FACE_WORDS[f]}`), label);
      this.el.faces.append(cell);
      this.faceCells[f] = { cell, label };
    }
    this.open = false;
    this.cloud = null;
    this.configVersion = -1;
    this.calVersion = -1;
    this.appliedCalVersion = -1;
    this.appliedDirty = true;

    this.panel.setAttribute('role', 'dialog');
    this.panel.setAttribute('aria-label', 'calibration');
    this.focus = new PanelFocus(this.panel, () => this.setOpen(false));
    this.toggle.addEventListener('click', () => this.setOpen(!this.open));
    el('calibration-close').addEventListener('click', () => this.setOpen(false));
    [...STEPS, 'all'].forEach((s, i) => this.startButtons[i].addEventListener('click', () => this.start(s)));
    this.el.cancel.addEventListener('click', () => this.action('cancel'));
    this.el.save.addEventListener('click', () => this.action('save'));
    this.el.finish.addEventListener('click', () => this.action('finish'));
    this.el.discard.addEventListener('click', () => this.action('discard'));
    this.el.use.addEventListener('click', () => this.send({ type: 'calibrate', action: 'use', calibration: this.el.use.dataset.use }));
    document.addEventListener('keydown', (e) => { // (Escape inside the panel: PanelFocus's)
      if (e.key === 'Escape' && this.open) this.setOpen(false);
    });
  }

  start(step) { return this.send({ type: 'calibrate', action: 'start', step }); }
  action(action) { return this.send({ type: 'calibrate', action }); }
  cancel() { return this.action('cancel'); }
  save() { return this.action('save'); }

  /**
   * Opening moves the focus into the panel, to what is left to do (save when there are unsaved
   * results, cancel while a step runs, else the first step's button); closing (Escape, ×, the
   * toggle) gives it back to the toggle.
   */
  setOpen(open) {
    const was = this.open;
    this.open = Boolean(open);
    this.panel.hidden = !this.open;
    this.toggle.setAttribute('aria-expanded', String(this.open));
    this.toggle.classList.toggle('active', this.open);
    this.calVersion = -1; // refresh the run section on opening
    if (this.open) this.action('status'); // the gateway's state now (unsaved results, what this source cannot do)
    if (this.cloud) this.cloud.dirty = true;
    if (this.open && !was) {
      this.update(); // (the buttons' states as they are now, before one takes the focus)
      this.focus.opened();
      const c = this.state.cal;
      const target = STEPS.some((s) => c.results[s]) ? this.el.save
        : c.state === 'running' ? this.el.cancel : this.startButtons.find((b) => !b.disabled);
      if (target && !target.disabled) target.focus();
    } else if (!this.open && was) {
      this.focus.closed();
      const active = document.activeElement;
      if (!active || active === document.body || this.panel.contains(active)) this.toggle.focus();
    }
  }

  /** Points drawn in the sweep view now (0 while the panel or the view is hidden). */
  pointsShown() {
    return this.cloud && this.open && !this.el.cloudBox.hidden ? this.cloud.shown : 0;
  }

  _renderUnavailable(c) {
    const lines = STEPS.filter((s) => typeof c.unavailable[s] === 'string')
      .map((s) => `${STEP_WORDS[s]} ${c.unavailable[s]}`);
    this.el.unavailable.hidden = lines.length === 0;
    this.el.unavailable.textContent = lines.join('. ');
    STEPS.forEach((s, i) => this.startButtons[i].classList.toggle('warn', s in c.unavailable));
  }

  _renderFaces(c) {
    const f = c.faces;
    this.el.faces.hidden = !(c.state === 'running' && c.step === 'accel' && f);
    if (this.el.faces.hidden) return;
    for (const face of FACES) {
      const { cell, label } = this.faceCells[face];
      const done = f.done.includes(face);
      const state = done ? 'done' : face === f.next ? 'next' : 'todo';
      cell.dataset.state = state;
      cell.dataset.on = String(face === f.on); // the board is on this face now
      label.textContent = `${face} up${done ? ' ✓' : state === 'next' ? ' ←' : ''}`;
      const now = face === f.on ? ' (the board is on it now)' : '';
      cell.title = (state === 'next' ? `${face} up next: ${FACE_WORDS[face]}` : done ? `${face} up: done`
        : `${face} up: still to do`) + now;
    }
  }

  _renderResults(c) {
    const dl = this.el.results;
    dl.replaceChildren();
    for (const s of STEPS) {
      for (const [k, v] of resultRows(s, c.results[s])) {
        const dt = document.createElement('dt');
        dt.textContent = k;
        const dd = document.createElement('dd');
        dd.textContent = v;
        dd.dataset.step = s;
        dl.append(dt, dd);
      }
    }
    dl.hidden = dl.childElementCount === 0;
    dl.setAttribute('aria-label', 'finished steps, not saved yet');
  }

  /**
   * The top bar's calibration button says what runs even with the panel closed (Escape): while a step
   * runs it fills with the step's progress and its name and share are its title and accessible name;
   * finished with results not saved, it says so the same way. A finished step is applied at once, so
   * the header reads "calibrated (not saved yet): gyro ✓ ..." until save or discard (or, with none
   * for this run, "not saved yet: ... (now: uncalibrated)"). (Its text stays: the bar does not move.)
   */
  /** The device's words for the panel (short id) and for titles (the whole id). */
  _names(st) {
    const board = st.config.board;
    return { name: (id) => deviceLabel(id, board), whole: (id) => deviceLabel(id, board, true) };
  }

  /** `el` shows `text(name)`; its title the same with the whole id (when that differs). */
  _named(el, st, text) {
    const { name, whole } = this._names(st);
    el.textContent = text(name);
    const full = text(whole);
    el.title = full === el.textContent ? '' : full;
  }

  _renderBar(st) {
    this.barCalVersion = st.calVersion;
    const c = st.cal;
    const running = c.state === 'running';
    const unsaved = STEPS.filter((s) => c.results[s]);
    const t = this.toggle;
    t.dataset.calibration = running ? 'running' : unsaved.length ? 'unsaved' : 'idle';
    t.style.setProperty('--cal-progress', `${Math.round(100 * (running ? c.progress : 0))}%`);
    const what = running ? `${STEP_WORDS[c.step] || c.step || ''} step running, ${Math.round(100 * c.progress)} %`
      : unsaved.length ? `finished, not saved: ${unsaved.join(', ')}` : null;
    t.setAttribute('aria-label', what ? `calibration: ${what}` : 'calibration');
    const applied = st.config.calibration;
    const now = calibrationStateText(applied);
    t.title = what ? `calibration: ${what}` : `calibration: ${now}. ${appliedText(applied, undefined, [], this._names(st).whole)}`;
    this.el.state.textContent = !unsaved.length ? now
      : applied ? `calibrated (not saved yet): ${now}` : `not saved yet: ${unsaved.map((s) => `${s} ✓`).join(' ')} (now: ${now})`;
    this.el.state.dataset.unsaved = String(unsaved.length > 0);
    this._named(this.el.applied, st, (name) => appliedText(applied, st.cal.stored, unsaved, name));
  }

  update() {
    const st = this.state;
    if (st.config.version !== this.configVersion) {
      this.configVersion = st.config.version;
      const text = calibrationStateText(st.config.calibration);
      this.el.state.textContent = text;
      this.el.state.dataset.calibrated = String(st.config.calibration !== null);
      this.toggle.classList.toggle('warn', st.config.calibration === null);
      this.toggle.title = `calibration: ${text}. ${appliedText(st.config.calibration, undefined, [], this._names(st).whole)}`;
      this._named(this.el.details, st, (name) => detailsText(st.config.calibration, name));
      this.appliedDirty = true;
      this.barCalVersion = -1; // (the header may say "not saved yet" over it)
    }
    if (st.calVersion !== this.appliedCalVersion || this.appliedDirty) {
      this.appliedCalVersion = st.calVersion;
      this.appliedDirty = false;
      const applied = st.config.calibration;
      const stored = st.cal.stored;
      this._named(this.el.applied, st, (name) => appliedText(applied, stored, STEPS.filter((s) => st.cal.results[s]), name));
      const use = this.el.use;
      use.hidden = !applied && !stored;
      use.textContent = applied ? 'none for this run' : 'use the saved one';
      use.dataset.use = applied ? 'none' : 'saved';
      use.title = applied ? 'run uncalibrated until the gateway restarts (the saved file is kept)'
        : 'apply the saved calibration again';
    }
    if (st.calVersion !== this.barCalVersion) this._renderBar(st);
    if (!this.open) return;

    const c = st.cal;
    if (st.calVersion !== this.calVersion) {
      this.calVersion = st.calVersion;
      const running = c.state === 'running';
      this.el.run.textContent = runText(c);
      this.el.run.dataset.state = c.state;
      this.el.run.dataset.step = c.step || '';
      this.el.progress.value = c.progress;
      this.el.progress.setAttribute('value', String(c.progress));
      this.el.progress.dataset.value = c.progress.toFixed(3);
      this.el.message.textContent = c.message || (c.state === 'idle' ? 'start a step' : '');
      const q = c.step === 'mag' ? figuresText(c.quality) : '';
      this.el.result.textContent = q;
      this.el.result.hidden = q === '';
      for (const b of this.startButtons) b.disabled = running;
      this.el.cancel.disabled = !running;
      this.el.finish.hidden = !(running && c.step === 'mag');
      const anyResult = STEPS.some((s) => c.results[s]);
      this.el.save.disabled = !anyResult;
      this.el.save.classList.toggle('primary', anyResult); // finished: saving is what is left to do
      this.el.discard.disabled = !anyResult;
      this._renderUnavailable(c);
      this._renderFaces(c);
      this._renderResults(c);
      this.el.saved.hidden = !c.savedPath;
      this.el.saved.textContent = c.savedPath ? `saved to ${c.savedPath}` : '';
      const magShown = c.step === 'mag' && (running || c.state === 'done' || st.calPointCount > 0);
      this.el.cloudBox.hidden = !magShown;
    }
    if (!this.el.cloudBox.hidden) {
      // lazily: the first time the sweep view is needed, it gets its WebGL context
      this.cloud ??= new PointCloudView(this.el.cloudBox.querySelector('.cloud-canvas'), st);
      this.cloud.render();
    }
  }
}
