// The board's configuration (the operator's): a "device" button in the top bar opens a panel with
// what the board's INFO says (firmware, chip ids, rate, full scales, baud and how much of the link
// the samples use), selects for the rate and the full scales, start / stop, and the board's answer
// in words. Viewers never see it (.operator-only, and hidden for them). Its DOM is built here, inside
// the page's existing top bar and 3D view. Messages: hello / config carry `device` (null for a source
// without a board), `device` broadcasts and the `ack` / `error` answering this panel's own requests
// (gateway/device_config.py, docs/protocol.md "Wire protocol v1 (WebSocket)"). Drawing happens on the next animation
// frame, never in the message handler.

import { PanelFocus } from './panel-focus.js';
import { h } from './dom.js';
import { deviceLabel } from './device-name.js';

const SENSOR_NAME = { accel: 'accelerometer', gyro: 'gyro', mag: 'magnetometer' };

const hex = (v) => `0x${Number(v).toString(16).padStart(2, '0')}`;
const thousands = (v) => Number(v).toLocaleString('en-US');

/** Words for one sensor line of the INFO: `0x6b (WHO_AM_I 0xd7) ±245 °/s` or `NOT FOUND`. */
export function sensorText(name, s) {
  if (!s) return 'NOT FOUND';
  if (name === 'accel') return `${hex(s.addr)} (id ${hex(s.id)}) ±${s.fs_g} g, ${s.odr_hz} Hz`;
  if (name === 'gyro') return `${hex(s.addr)} (WHO_AM_I ${hex(s.whoami)}) ±${s.fs_dps} °/s, ${s.odr_hz} Hz`;
  return `${hex(s.addr)} (id ${hex(s.id)}) ±${s.fs_gauss} gauss, ${s.odr_hz} Hz`;
}

/** `52 % of 115,200 bit/s (at most 307 Hz)` */
export function linkText(device) {
  const info = device.info;
  const use = info ? `${Math.round(info.link_use * 100)} % of ` : '';
  return `${use}${thousands(device.baud)} bit/s (at most ${device.max_rate_hz} Hz)`;
}

export class DevicePanel {
  /**
   * @param {ParentNode} root the page (document.body)
   * @param {import('./state.js').DashboardState} state
   * @param {{send: (msg: object) => boolean, handleMessage: (msg: object) => void}} connection
   */
  constructor(root, state, connection) {
    this.state = state;
    this.connection = connection;
    this.device = null;
    this.role = 'operator';
    this.open = false;
    this.pending = null; // the action this panel asked for, until its ack / error
    this.result = { text: '', ok: true };
    this.version = 0;
    this.shownVersion = -1;
    this.drawScheduled = false;
    this._build(root);
    // Every message passes here first, then on to the state (connection.js knows nothing of devices).
    const handle = connection.handleMessage.bind(connection);
    connection.handleMessage = (msg) => {
      this.observe(msg);
      handle(msg);
    };
  }

  _build(root) {
    const bar = root.querySelector('.bar-controls');
    this.toggle = h('button', {
      type: 'button', class: 'operator-only', 'data-testid': 'device-toggle', 'aria-expanded': 'false',
      'aria-controls': 'device-panel', title: "the board's rate and full scales", hidden: true, text: 'device',
    });
    bar.insertBefore(this.toggle, root.querySelector('[data-testid="calibration-toggle"]'));

    const select = (id, label) => h('select', { 'data-testid': id, 'aria-label': label });
    this.rateSelect = select('device-rate-select', 'sample rate in Hz');
    this.accelSelect = select('device-accel-select', 'accelerometer full scale in g');
    this.gyroSelect = select('device-gyro-select', 'gyro full scale in degrees per second');
    this.magSelect = select('device-mag-select', 'magnetometer full scale in gauss');
    this.applyButton = h('button', { type: 'button', 'data-testid': 'device-apply', text: 'apply',
      title: 'send the rate and full scales to the board' });
    this.startButton = h('button', { type: 'button', 'data-testid': 'device-start', text: 'start',
      'aria-label': 'start the sample stream' });
    this.stopButton = h('button', { type: 'button', 'data-testid': 'device-stop', text: 'stop',
      'aria-label': 'stop the sample stream' });
    this.closeButton = h('button', { type: 'button', 'data-testid': 'device-close', text: '×',
      'aria-label': 'close the device panel', title: 'close' });
    this.fields = {};
    const row = (key, label) => {
      this.fields[key] = h('dd', { 'data-testid': `device-${key}`, text: '—' });
      return [h('dt', { text: label }), this.fields[key]];
    };
    const labelled = (text, control) => h('label', {}, h('span', { class: 'k', text }), ' ', control);
    this.resultLine = h('div', { class: 'dev-result', 'data-testid': 'device-result', role: 'status', 'aria-live': 'polite' });
    this.boardRow = row('board', 'board'); // (what the OS calls it: shown only where it names one)
    this.panel = h('section', { id: 'device-panel', class: 'devpanel operator-only', 'data-testid': 'device-panel',
      'aria-label': 'board configuration', hidden: true },
    h('header', {}, h('b', { text: 'device' }), h('span', { class: 'spacer' }), this.closeButton),
    h('dl', { class: 'dev-info' }, ...this.boardRow, ...row('firmware', 'firmware'), ...row('streaming', 'streaming'),
      ...row('rate', 'rate'), ...row('accel', 'accelerometer'), ...row('gyro', 'gyro'),
      ...row('mag', 'magnetometer'), ...row('link', 'link')),
    h('div', { class: 'dev-set' }, labelled('rate Hz', this.rateSelect), labelled('accel', this.accelSelect),
      labelled('gyro', this.gyroSelect), labelled('mag', this.magSelect)),
    h('div', { class: 'dev-buttons' }, this.applyButton, h('span', { class: 'spacer' }), this.startButton, this.stopButton),
    this.resultLine);
    root.querySelector('#view3d').append(this.panel);

    this.focus = new PanelFocus(this.panel, () => this.setOpen(false));
    this.toggle.addEventListener('click', () => this.setOpen(!this.open));
    this.closeButton.addEventListener('click', () => this.setOpen(false));
    this.applyButton.addEventListener('click', () => this.apply());
    this.startButton.addEventListener('click', () => this.request({ type: 'device', action: 'start' }));
    this.stopButton.addEventListener('click', () => this.request({ type: 'device', action: 'stop' }));
  }

  setOpen(open) {
    this.open = Boolean(open);
    this.toggle.setAttribute('aria-expanded', String(this.open));
    this.toggle.classList.toggle('active', this.open);
    this._changed();
  }

  /** Sends the selected rate and full scales (those that differ from the board's). */
  apply() {
    const info = this.device && this.device.info;
    const msg = { type: 'device', action: 'set' };
    const pick = (select, key, now) => {
      const v = Number(select.value);
      if (Number.isFinite(v) && select.value !== '' && v !== now) msg[key] = v;
    };
    pick(this.rateSelect, 'rate_hz', info && info.rate_hz);
    pick(this.accelSelect, 'accel_fs_g', info && info.accel && info.accel.fs_g);
    pick(this.gyroSelect, 'gyro_fs_dps', info && info.gyro && info.gyro.fs_dps);
    pick(this.magSelect, 'mag_fs_gauss', info && info.mag && info.mag.fs_gauss);
    if (Object.keys(msg).length === 2) {
      this.result = { text: 'nothing to change: the board has these settings', ok: true };
      this._changed();
      return false;
    }
    return this.request(msg);
  }

  request(msg) {
    if (!this.connection.send(msg)) {
      this.result = { text: 'not connected', ok: false };
      this._changed();
      return false;
    }
    this.pending = msg.action;
    this.result = { text: `${msg.action}: waiting for the board…`, ok: true };
    this._changed();
    return true;
  }

  /** One message from the gateway (before the state sees it). */
  observe(msg) {
    if (!msg || typeof msg !== 'object') return;
    if (msg.type === 'hello') {
      this.role = msg.role === 'operator' ? 'operator' : 'viewer'; // a broker's hello names no role: read-only
      this.device = msg.device && typeof msg.device === 'object' ? msg.device : null;
      this.pending = null;
      this._changed(true);
    } else if (msg.type === 'config' && 'device' in msg) {
      this.device = msg.device && typeof msg.device === 'object' ? msg.device : null;
      this._changed(true);
    } else if (msg.type === 'source') {
      this.device = null; // a replay swapped in: no board until a config says so
      this._changed(true);
    } else if (msg.type === 'ack' && msg.request === 'device') {
      if (msg.device) this.device = msg.device;
      const words = Array.isArray(msg.results) && msg.results.length
        ? msg.results.map((r) => r.detail).join('; ') : `${msg.action}: done`;
      this.result = { text: words, ok: true };
      this.pending = null;
      this._changed(true);
    } else if (msg.type === 'error' && this.pending !== null) {
      this.result = { text: `${this.pending} refused: ${msg.detail || msg.error}`, ok: false };
      this.pending = null;
      this._changed();
    }
  }

  _changed(resetSelects = false) {
    this.version++;
    if (resetSelects) this.selectsFromBoard = true;
    if (this.drawScheduled) return;
    this.drawScheduled = true;
    requestAnimationFrame(() => {
      this.drawScheduled = false;
      this.update();
    });
  }

  update() {
    if (this.version === this.shownVersion) return;
    this.shownVersion = this.version;
    const operator = this.role !== 'viewer';
    const device = this.device;
    this.toggle.hidden = !operator || device === null;
    const wasHidden = this.panel.hidden;
    this.panel.hidden = !operator || device === null || !this.open;
    if (!wasHidden && this.panel.hidden) this.focus.closed();
    if (!operator || device === null) return;
    const info = device.info;
    const f = this.fields;
    const board = this.state.config.board;
    for (const el of this.boardRow) el.hidden = board === null;
    f.board.textContent = board ? deviceLabel(board.id, board) : '—';
    f.board.title = board ? `${board.name}: device ${board.id} (its calibration is kept under this id)` : '';
    f.firmware.textContent = info ? `${info.firmware}` : 'no INFO yet';
    f.streaming.textContent = info ? (info.streaming ? 'on' : 'stopped') : '—';
    f.rate.textContent = info ? `${info.rate_hz} Hz` : '—';
    for (const name of ['accel', 'gyro', 'mag']) {
      f[name].textContent = info ? sensorText(name, info[name]) : '—';
      f[name].title = `${SENSOR_NAME[name]} as the board's INFO reports it`;
    }
    f.link.textContent = linkText(device);
    if (this.selectsFromBoard) {
      this.selectsFromBoard = false;
      const c = device.choices || {};
      const rates = [...(c.rate_hz || [])];
      if (info && !rates.includes(info.rate_hz)) rates.push(info.rate_hz);
      rates.sort((a, b) => a - b);
      this._fill(this.rateSelect, rates, info && info.rate_hz,
        (r) => (r > device.max_rate_hz ? `${r} (over the link's ${device.max_rate_hz} Hz)` : `${r}`));
      // full scales written as everywhere on the page: ±8 g, ±245 °/s, ±4 gauss
      this._fill(this.accelSelect, c.accel_fs_g || [], info && info.accel && info.accel.fs_g, (v) => `±${v} g`);
      this._fill(this.gyroSelect, c.gyro_fs_dps || [], info && info.gyro && info.gyro.fs_dps, (v) => `±${v} °/s`);
      this._fill(this.magSelect, c.mag_fs_gauss || [], info && info.mag && info.mag.fs_gauss, (v) => `±${v} gauss`);
      this.accelSelect.disabled = !(info && info.accel);
      this.gyroSelect.disabled = !(info && info.gyro);
      this.magSelect.disabled = !(info && info.mag);
    }
    const busy = this.pending !== null;
    this.applyButton.disabled = busy || !info;
    this.startButton.disabled = busy || !info || info.streaming;
    this.stopButton.disabled = busy || !info || !info.streaming;
    this.resultLine.textContent = this.result.text;
    this.resultLine.dataset.ok = String(this.result.ok);
    if (wasHidden && !this.panel.hidden) this.focus.opened(); // (its controls are filled and enabled now)
  }

  _fill(select, values, current, label = (v) => `${v}`) {
    const list = [...values];
    if (current != null && !list.includes(current)) list.push(current); // 250 dps on an L3GD20
    select.replaceChildren(...list.map((v) => h('option', { value: String(v), text: label(v) })));
    if (current != null) select.value = String(current);
  }
}
