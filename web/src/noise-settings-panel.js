// The device's noise settings (`imuscope noise --apply`): while the gateway's filters run with them, a
// "noise" button in the top bar opens a panel that says which device, when, from which recording, and
// the values the filters took; the operator's "undo" sends `noise_settings` / `undo` (the gateway sets
// the file aside as DEVICE.noise.json.undone and the filters go back to their defaults). Viewers see the
// values, not the button. Messages: hello / config / source carry `noise_settings` (null: none applied);
// the ack / error answer the undo. Its DOM is built here, inside the page's top bar and 3D view; drawing
// happens on the next animation frame, never in the message handler.

import { h } from './dom.js';
import { utcMinuteText } from './wording.js';
import { PanelFocus } from './panel-focus.js';

// the settings the filters take (gateway/filters/noise_params.py), in words: [filter, what, unit shown, factor
// from the setting's own unit to it] (angular rates in °/s, like the rest of the page)
const LABELS = {
  'complementary.gain_per_s': ['complementary', 'tilt gain', '1/s'],
  'complementary.rest.gyro_std_radps': ['complementary', 'rest: gyro spread', '°/s', 180 / Math.PI],
  'complementary.rest.accel_std_mps2': ['complementary', 'rest: accel spread', 'm/s²'],
  'vqf.rest_th_gyro_dps': ['vqf', 'rest: gyro threshold', '°/s'],
  'vqf.rest_th_accel_mps2': ['vqf', 'rest: accel threshold', 'm/s²'],
  'vqf.bias_sigma_rest_dps': ['vqf', 'bias σ at rest', '°/s'],
};

/** `2026-12-24 15:30 UTC` for a Unix time in seconds; `unknown date` for null. */
export function dateText(unixS) {
  return utcMinuteText(unixS) ?? 'unknown date';
}

/** [[filter, what, "value unit"]] of the applied settings, in LABELS' order (unknown ones last). */
export function appliedRows(applied) {
  const keys = Object.keys(applied || {});
  const known = Object.keys(LABELS).filter((k) => keys.includes(k));
  return [...known, ...keys.filter((k) => !(k in LABELS))].map((k) => {
    const [filter, what, unit, factor = 1] = LABELS[k] || [k.split('.')[0], k, ''];
    return [filter, what, `${(Number(applied[k]) * factor).toPrecision(3)} ${unit}`.trim()];
  });
}

export class NoiseSettingsPanel {
  constructor(root, connection) {
    this.connection = connection;
    this.settings = null; // the config's noise_settings
    this.role = 'operator';
    this.open = false;
    this.pending = false;
    this.result = { text: '', ok: true };
    this.drawScheduled = false;
    this._build(root);
    const handle = connection.handleMessage.bind(connection);
    connection.handleMessage = (msg) => {
      this.observe(msg);
      handle(msg);
    };
  }

  _build(root) {
    const bar = root.querySelector('.bar-controls');
    this.toggle = h('button', {
      type: 'button', 'data-testid': 'noise-settings-toggle', 'aria-expanded': 'false',
      'aria-controls': 'noise-settings-panel', title: "the filters run with this device's noise settings",
      hidden: true, text: 'noise',
    });
    bar.append(this.toggle);
    this.summary = h('div', { class: 'dev-result', 'data-testid': 'noise-settings-summary' });
    this.table = h('table', { class: 'noise-settings-values', 'data-testid': 'noise-settings-values' });
    this.undoButton = h('button', { type: 'button', class: 'operator-only', 'data-testid': 'noise-settings-undo',
      text: 'undo', title: 'back to the defaults (the file is kept as DEVICE.noise.json.undone)' });
    this.closeButton = h('button', { type: 'button', text: '×', 'aria-label': 'close the noise settings', title: 'close' });
    this.resultLine = h('div', { class: 'dev-result', 'data-testid': 'noise-settings-result', role: 'status',
      'aria-live': 'polite' });
    this.panel = h('section', { id: 'noise-settings-panel', class: 'devpanel', 'data-testid': 'noise-settings-panel',
      'aria-label': 'noise settings', hidden: true },
    h('header', {}, h('b', { text: 'noise settings' }), h('span', { class: 'spacer' }), this.closeButton),
    this.summary, this.table, h('div', { class: 'dev-buttons' }, this.undoButton), this.resultLine);
    root.querySelector('#view3d').append(this.panel);
    this.toggle.addEventListener('click', () => this.setOpen(!this.open));
    this.closeButton.addEventListener('click', () => this.setOpen(false));
    this.undoButton.addEventListener('click', () => this.undo());
    this.focus = new PanelFocus(this.panel, () => this.setOpen(false));
  }

  setOpen(open) {
    this.open = Boolean(open);
    this.toggle.setAttribute('aria-expanded', String(this.open));
    this.toggle.classList.toggle('active', this.open);
    this._changed();
  }

  undo() {
    if (!this.connection.send({ type: 'noise_settings', action: 'undo' })) {
      this.result = { text: 'not connected', ok: false };
    } else {
      this.pending = true;
      this.result = { text: 'undo: waiting for the gateway…', ok: true };
    }
    this._changed();
  }

  /** One message from the gateway (before the state sees it). */
  observe(msg) {
    if (!msg || typeof msg !== 'object') return;
    if (msg.type === 'hello' || ((msg.type === 'config' || msg.type === 'source') && 'noise_settings' in msg)) {
      if (msg.type === 'hello') this.role = msg.role === 'operator' ? 'operator' : 'viewer';
      const s = msg.noise_settings;
      this.settings = s && typeof s === 'object' && typeof s.device === 'string' ? s : null;
      this._changed();
    } else if (msg.type === 'ack' && msg.request === 'noise_settings') {
      this.pending = false;
      this.result = { text: `undone: device ${msg.device}'s filters run with their defaults`, ok: true };
      this._changed();
    } else if (msg.type === 'error' && this.pending) {
      this.pending = false;
      this.result = { text: `undo refused: ${msg.detail || msg.error}`, ok: false };
      this._changed();
    }
  }

  _changed() {
    if (this.drawScheduled) return;
    this.drawScheduled = true;
    requestAnimationFrame(() => {
      this.drawScheduled = false;
      this.update();
    });
  }

  update() {
    const s = this.settings;
    const undone = s === null && this.result.text.startsWith('undone');
    this.toggle.hidden = s === null && !undone;
    const wasHidden = this.panel.hidden;
    this.panel.hidden = this.toggle.hidden || !this.open;
    if (!wasHidden && this.panel.hidden) this.focus.closed();
    this._fill(s);
    if (wasHidden && !this.panel.hidden) this.focus.opened(); // (its controls are filled now)
  }

  _fill(s) {
    this.undoButton.hidden = this.role === 'viewer' || s === null;
    this.undoButton.disabled = this.pending;
    this.resultLine.textContent = this.result.text;
    this.resultLine.dataset.ok = String(this.result.ok);
    if (s === null) {
      this.summary.textContent = 'none: the filters run with their defaults';
      this.table.replaceChildren();
      return;
    }
    const from = s.recording ? ` from ${s.recording}` : '';
    this.summary.textContent = `device ${s.device}, ${dateText(s.created_unix_s)}${from}`;
    const rows = appliedRows(s.applied);
    this.table.replaceChildren(...(rows.length ? rows : [['', 'no value the filters take', '']])
      .map((cells) => h('tr', {}, ...cells.map((c) => h('td', { text: c })))));
  }
}
