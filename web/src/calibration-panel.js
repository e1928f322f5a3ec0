// Calibration panel (toggle: data-testid="calibration-toggle", panel: "calibration-panel"): the saved
// calibration's summary (hello / config / stats), buttons that start a step / cancel / save, and the
// running step's progress, message and (magnetometer step) live point cloud of the sweep.
// update() runs per frame; it writes the DOM only when the state's versions moved, and renders the
// point cloud only while the panel is open.

import { PointCloudView } from './point-cloud.js';

const STEPS = ['gyro', 'accel', 'mag'];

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

function detailsText(c) {
  if (!c) return 'no calibration file for this device: raw sensor values are used';
  const out = [];
  if (c.device) out.push(`device ${c.device}`);
  if (Number.isFinite(c.created_unix_s)) out.push(`created ${new Date(c.created_unix_s * 1000).toISOString().slice(0, 16).replace('T', ' ')} UTC`);
  if (c.mounting) out.push(`mounting ${c.mounting}`);
  if (Number.isFinite(c.heading_offset_deg)) out.push(`heading offset ${c.heading_offset_deg.toFixed(1)}°`);
  const q = c.mag_quality;
  if (q && typeof q === 'object') {
    out.push(`mag: spread ${fmt(q.spread_pct, 1)} %, field ${fmt(q.field_uT, 1)} µT`);
  }
  return out.join(' · ');
}

function qualityText(q) {
  if (!q) return '';
  const parts = [];
  if ('gaps_pct' in q) parts.push(`gaps ${fmt(q.gaps_pct, 0)} %`);
  if ('fit_error_pct' in q) parts.push(`fit ${fmt(q.fit_error_pct, 1)} %`);
  if ('spread_pct' in q) parts.push(`spread ${fmt(q.spread_pct, 1)} %`);
  if ('field_uT' in q) parts.push(`field ${fmt(q.field_uT, 1)} µT`);
  if (Array.isArray(q.problems) && q.problems.length) parts.push(q.problems.join('; '));
  return parts.join(' · ');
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
    };
    this.startButtons = STEPS.map((s) => el(`calibrate-${s}`));
    this.open = false;
    this.cloud = null;
    this.configVersion = -1;
    this.calVersion = -1;

    this.toggle.addEventListener('click', () => this.setOpen(!this.open));
    el('calibration-close').addEventListener('click', () => this.setOpen(false));
    STEPS.forEach((s, i) => this.startButtons[i].addEventListener('click', () => this.start(s)));
    this.el.cancel.addEventListener('click', () => this.cancel());
    this.el.save.addEventListener('click', () => this.save());
  }

  start(step) { return this.send({ type: 'calibrate', action: 'start', step }); }
  cancel() { return this.send({ type: 'calibrate', action: 'cancel' }); }
  save() { return this.send({ type: 'calibrate', action: 'save' }); }

  setOpen(open) {
    this.open = Boolean(open);
    this.panel.hidden = !this.open;
    this.toggle.setAttribute('aria-expanded', String(this.open));
    this.toggle.classList.toggle('active', this.open);
    this.calVersion = -1; // refresh the run section on opening
    if (this.cloud) this.cloud.dirty = true;
  }

  /** Points drawn in the sweep view now (0 while the panel or the view is hidden). */
  pointsShown() {
    return this.cloud && this.open && !this.el.cloudBox.hidden ? this.cloud.shown : 0;
  }

  update() {
    const st = this.state;
    if (st.configVersion !== this.configVersion) {
      this.configVersion = st.configVersion;
      const text = calibrationStateText(st.calibration);
      this.el.state.textContent = text;
      this.el.state.dataset.calibrated = String(st.calibration !== null);
      this.toggle.classList.toggle('warn', st.calibration === null);
      this.toggle.title = `calibration: ${text}`;
      this.el.details.textContent = detailsText(st.calibration);
    }
    if (!this.open) return;

    const c = st.cal;
    if (st.calVersion !== this.calVersion) {
      this.calVersion = st.calVersion;
      const running = c.state === 'running';
      this.el.run.textContent = `${c.state}${c.step ? `: ${c.step}` : ''}`;
      this.el.run.dataset.state = c.state;
      this.el.progress.value = c.progress;
      this.el.progress.setAttribute('value', String(c.progress));
      this.el.progress.dataset.value = c.progress.toFixed(3);
      this.el.message.textContent = c.message || (c.state === 'idle' ? 'start a step' : '');
      const q = qualityText(c.quality);
      this.el.result.textContent = q;
      this.el.result.hidden = q === '';
      for (const b of this.startButtons) b.disabled = running;
      this.el.cancel.disabled = !running;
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
