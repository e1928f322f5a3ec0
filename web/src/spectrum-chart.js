// The live spectrum as one of the dashboard's charts (optional: off until its "spectrum" toggle at the
// top of the chart column, or ?spectrum=gyro|accel|mag): the Welch PSD (spectrum.js: Hann window, half
// overlap) of the picked sensor's axis, or all three, over the last 2, 5 or 10 s, on a log density axis
// over linear frequency, redrawn twice a second; the highest peak well above the noise floor (a
// vibration, mains interference) is marked and named in the header.
//
// Computed in the page, not the gateway: the samples are already here (a gateway-side PSD would be one
// more message per viewer twice a second, encoded, sent and checked). Measured on this 2-core machine
// (load ~17): the PSD of 5 s at 400 Hz, three axes, 1.8 ms here in Node (scipy.signal.welch: 1.1 ms),
// 10 s 2.8 ms, 10 s at 1 kHz 8.6 ms, twice a second; in the dashboard 0.1-0.4 ms of JavaScript per
// frame at 400 Hz (python -m benchmarks.bench_dashboard --spectrum, beside the page with it off). It keeps every sample of the picked sensor itself (the charts' ring is
// subsampled to 200 points a second, which would alias), only while it is shown. Its draw time goes to
// the page's frame profile as "spectrum".

import uPlot from 'uplot';

import { AXIS_COLOURS } from './axis-colours.js';
import { welch } from './spectrum.js';
import { h } from './dom.js';

// per sensor: the sample's field (SI, as on the wire), the unit the page shows it in, and the factor from one to
// the other (the gyro in °/s like every other chart and readout of the page)
export const SPECTRUM_SENSORS = {
  gyro: ['gyro_radps', '°/s', 180 / Math.PI], accel: ['accel_mps2', 'm/s²', 1], mag: ['mag_uT', 'µT', 1],
};
export const SPECTRUM_SECONDS = [2, 5, 10];
const REDRAW_MS = 500;
const MAX_RATE_HZ = 1000;
const CAPACITY = Math.max(...SPECTRUM_SECONDS) * MAX_RATE_HZ;
const MIN_SAMPLES = 64;
const PEAK_OVER_FLOOR = 4; // a peak: its density this many times the median density (16 in power)
const PEAK_SKIP_BINS = 3; // the lowest bins (drift, motion) are not peaks

/** The newest samples of one sensor: t (s) and its three axes, in fixed arrays. */
export class SampleRing {
  constructor(capacity = CAPACITY) {
    this.capacity = capacity;
    this.t = new Float64Array(capacity);
    this.v = [new Float64Array(capacity), new Float64Array(capacity), new Float64Array(capacity)];
    this.clear();
  }

  clear() {
    this.head = 0;
    this.count = 0;
  }

  push(t, x, y, z) {
    const last = this.count ? this.t[(this.head + this.capacity - 1) % this.capacity] : -Infinity;
    if (!(t > last)) this.clear(); // time went back (a replay looped, a seek, a new source)
    const i = this.head;
    this.t[i] = t;
    this.v[0][i] = x;
    this.v[1][i] = y;
    this.v[2][i] = z;
    this.head = (i + 1) % this.capacity;
    if (this.count < this.capacity) this.count++;
  }

  /** The samples of the last `seconds` in time order: { t: Float64Array, axes: [Float64Array x3] }. */
  last(seconds) {
    const n = this.count;
    const at = (k) => (this.head - n + k + this.capacity) % this.capacity; // k-th oldest
    if (!n) return { t: new Float64Array(0), axes: [] };
    const tEnd = this.t[at(n - 1)];
    let first = n - 1;
    while (first > 0 && this.t[at(first - 1)] > tEnd - seconds) first--;
    const m = n - first;
    const t = new Float64Array(m);
    const axes = [new Float64Array(m), new Float64Array(m), new Float64Array(m)];
    for (let k = 0; k < m; k++) {
      const i = at(first + k);
      t[k] = this.t[i];
      for (let j = 0; j < 3; j++) axes[j][k] = this.v[j][i];
    }
    return { t, axes };
  }
}

/** The sample rate of evenly spaced time stamps: 1 / their median step (NaN for fewer than two). */
export function rateOf(t) {
  if (t.length < 2) return NaN;
  const steps = Float64Array.from({ length: t.length - 1 }, (_, i) => t[i + 1] - t[i]).sort();
  return 1 / steps[Math.floor(steps.length / 2)];
}

/** The highest peak of a density curve well above its median floor: { hz, density, overFloor } or null. */
export function peakOf(f, density) {
  const values = Array.from(density.slice(PEAK_SKIP_BINS)).filter(Number.isFinite);
  if (values.length < 8) return null;
  const floor = [...values].sort((a, b) => a - b)[Math.floor(values.length / 2)];
  let best = -1;
  for (let k = PEAK_SKIP_BINS; k < density.length; k++) if (best < 0 || density[k] > density[best]) best = k;
  if (!(floor > 0) || !(density[best] >= PEAK_OVER_FLOOR * floor)) return null;
  return { hz: f[best], density: density[best], overFloor: density[best] / floor };
}

/** The spectrum of the last `seconds` of the ring: { fs, samples, f, density: [per axis] } or null. */
export function spectrumOf(ring, seconds, axes = [0, 1, 2]) {
  const { t, axes: values } = ring.last(seconds);
  if (t.length < MIN_SAMPLES) return null;
  const fs = rateOf(t);
  if (!(fs > 0 && fs < 10 * MAX_RATE_HZ)) return null;
  const f = [];
  const density = axes.map((j) => {
    const { f: freq, psd } = welch(values[j], fs);
    if (!f.length) for (let k = 1; k < freq.length; k++) f.push(freq[k]);
    return Array.from(psd.subarray(1), Math.sqrt);
  });
  return { fs, samples: t.length, f, density };
}

const select = (testid, label, options, value) => {
  const el = h('select', { 'data-testid': testid, 'aria-label': label },
    ...options.map(([v, text]) => h('option', { value: String(v), text })));
  el.value = String(value);
  return el;
};

const AXIS = { stroke: '#8b96a8', font: '11px system-ui, sans-serif', grid: { stroke: '#1f2733', width: 1 },
  ticks: { stroke: '#2a3340', width: 1, size: 4 } };
const logTick = (v) => (v > 0 ? v.toExponential(0).replace('e+', 'e') : '');

export class SpectrumChart {
  /**
   * @param {HTMLElement} container the chart column
   * @param {{handleMessage: (msg: object) => void}} connection
   * @param {(ms: number) => void} onTimed the JavaScript ms of each computation and drawing
   */
  constructor(container, connection, onTimed = () => {}) {
    this.ring = new SampleRing();
    this.onTimed = onTimed;
    this.on = false;
    this.latest = null; // the newest spectrum (tests, the console)
    this.timing = { ms: 0, runs: 0 };
    this.plot = null;
    this.timer = null;
    const params = new URLSearchParams(window.location.search);
    const asked = params.get('spectrum');
    this._build(container, SPECTRUM_SENSORS[asked] ? asked : 'gyro');
    const handle = connection.handleMessage.bind(connection);
    connection.handleMessage = (msg) => {
      this.observe(msg);
      handle(msg);
    };
    if (SPECTRUM_SENSORS[asked]) this.setOn(true);
  }

  _build(container, sensor) {
    this.toggle = h('button', { type: 'button', class: 'spectrum-toggle', 'data-testid': 'spectrum-toggle',
      'aria-pressed': 'false', 'aria-controls': 'chart-spectrum',
      title: "show the live power spectrum of a sensor (its peaks: a vibration, mains interference)", text: 'spectrum' });
    this.sensorSelect = select('spectrum-chart-sensor', 'spectrum: sensor',
      Object.keys(SPECTRUM_SENSORS).map((k) => [k, k]), sensor);
    this.axisSelect = select('spectrum-chart-axis', 'spectrum: axis', [['all', 'x y z'], [0, 'x'], [1, 'y'], [2, 'z']], 'all');
    this.secondsSelect = select('spectrum-chart-seconds', 'spectrum: seconds of samples',
      SPECTRUM_SECONDS.map((s) => [s, `${s} s`]), 5);
    // the same spectrum larger, on its own page (spectrum.html: its own /ws, this page's ?token= and ?stream=)
    this.pageLink = h('a', { 'data-testid': 'spectrum-link', target: '_blank', href: '/spectrum.html',
      title: 'the live spectrum on its own page, larger', text: 'own page' });
    this.peakText = h('div', { class: 'spectrum-peak', 'data-testid': 'spectrum-peak', role: 'status' });
    this.plotEl = h('div', { class: 'chart-plot', role: 'img', 'aria-label': 'power spectral density of the picked sensor' });
    this.box = h('section', { class: 'chart chart-spectrum', id: 'chart-spectrum', 'data-testid': 'chart-spectrum', hidden: true },
      h('header', {}, h('span', { class: 'chart-title', text: 'spectrum' }),
        h('span', { class: 'chart-unit', text: 'PSD, Welch' })),
      h('div', { class: 'spectrum-controls' }, this.sensorSelect, this.axisSelect, this.secondsSelect, this.pageLink),
      this.peakText, this.plotEl);
    const tools = h('div', { class: 'chart-tools' }, this.toggle);
    const resetZoom = container.querySelector('.chart-reset-zoom');
    if (resetZoom) tools.append(resetZoom); // one row for the column's buttons
    container.prepend(tools, this.box);
    this.toggle.addEventListener('click', () => this.setOn(!this.on));
    const link = () => {
      const params = new URLSearchParams(window.location.search);
      const passOn = new URLSearchParams({ sensor: this.sensorSelect.value });
      for (const key of ['token', 'stream']) if (params.get(key)) passOn.set(key, params.get(key));
      this.pageLink.href = `/spectrum.html?${passOn}`;
    };
    link();
    this.sensorSelect.addEventListener('change', () => { this.ring.clear(); link(); this._remake(); });
    this.axisSelect.addEventListener('change', () => this._remake());
    this.secondsSelect.addEventListener('change', () => this.redraw());
    new ResizeObserver(() => this._fit()).observe(this.plotEl);
  }

  setOn(on) {
    this.on = Boolean(on);
    this.toggle.setAttribute('aria-pressed', String(this.on));
    this.toggle.classList.toggle('active', this.on);
    this.box.hidden = !this.on;
    clearInterval(this.timer);
    this.timer = null;
    if (!this.on) {
      this.ring.clear();
      return;
    }
    this.timer = setInterval(() => this.redraw(), REDRAW_MS);
    this.peakText.textContent = 'collecting samples…';
    this.box.scrollIntoView?.({ block: 'nearest' });
  }

  observe(msg) {
    if (!this.on || !msg || typeof msg !== 'object') return;
    if (msg.type === 'sample') this._take(msg);
    else if ((msg.type === 'samples' || msg.type === 'history') && Array.isArray(msg.samples)) {
      for (const s of msg.samples) this._take(s);
    } else if (msg.type === 'source') this.ring.clear();
  }

  _take(s) {
    const [field, , scale] = SPECTRUM_SENSORS[this.sensorSelect.value];
    const v = s && s[field];
    if (!Array.isArray(v) || v.length !== 3 || !Number.isFinite(s.t)) return;
    if (!(Number.isFinite(v[0]) && Number.isFinite(v[1]) && Number.isFinite(v[2]))) return;
    this.ring.push(s.t, v[0] * scale, v[1] * scale, v[2] * scale);
  }

  _axes() {
    return this.axisSelect.value === 'all' ? [0, 1, 2] : [Number(this.axisSelect.value)];
  }

  _remake() {
    if (this.plot !== null) this.plot.destroy();
    this.plot = null;
    this.redraw();
  }

  _fit() {
    if (this.plot === null) return;
    this.plot.setSize({ width: Math.max(50, Math.floor(this.plotEl.clientWidth)),
      height: Math.max(40, Math.floor(this.plotEl.clientHeight)) });
  }

  redraw() {
    if (!this.on) return;
    const t0 = performance.now();
    const axes = this._axes();
    const spectrum = spectrumOf(this.ring, Number(this.secondsSelect.value), axes);
    if (spectrum === null) {
      this.peakText.textContent = this.ring.count ? 'collecting samples…' : 'no samples of this sensor';
      this._timed(t0);
      return;
    }
    // the peak of the axes' summed power (any axis's tone shows)
    const total = spectrum.f.map((_, k) => Math.sqrt(spectrum.density.reduce((a, d) => a + d[k] * d[k], 0)));
    const peak = peakOf(spectrum.f, total);
    this.latest = { sensor: this.sensorSelect.value, axes, ...spectrum, peak };
    this.box.dataset.peakHz = peak ? String(peak.hz) : '';
    this.box.dataset.binHz = String(spectrum.f[0]);
    this.peakText.textContent = (peak ? `peak ${peak.hz.toFixed(1)} Hz (${peak.overFloor.toFixed(0)}× the floor)` : 'no peak')
      + ` · ${spectrum.samples} samples at ${spectrum.fs.toFixed(0)} Hz, bins ${spectrum.f[0].toFixed(2)} Hz`;
    const data = [spectrum.f, ...spectrum.density];
    this.plotEl.setAttribute('aria-label', `spectrum chart of the ${this.sensorSelect.value} in `
      + `${SPECTRUM_SENSORS[this.sensorSelect.value][1]}/√Hz: ${axes.map((j) => 'xyz'[j]).join(', ')}, the last `
      + `${this.secondsSelect.value} s${peak ? `; peak at ${peak.hz.toFixed(1)} Hz` : ''}`);
    if (this.plot === null) this.plot = this._make(axes, data);
    else this.plot.setData(data);
    this._timed(t0);
  }

  _timed(t0) {
    const ms = performance.now() - t0;
    this.timing.ms += ms;
    this.timing.runs++;
    this.onTimed(ms);
  }

  _make(axes, data) {
    const unit = SPECTRUM_SENSORS[this.sensorSelect.value][1];
    const names = ['x', 'y', 'z'];
    const chart = this;
    let drawStart = 0;
    const opts = {
      width: Math.max(50, Math.floor(this.plotEl.clientWidth) || 300),
      height: Math.max(40, Math.floor(this.plotEl.clientHeight) || 100),
      legend: { show: false },
      cursor: { show: false },
      scales: { x: { time: false }, y: { distr: 3 } },
      axes: [{ ...AXIS, size: 22, space: 50, values: (_u, vals) => vals.map((v) => `${v}Hz`) },
        { ...AXIS, size: 44, space: 20, values: (_u, vals) => vals.map(logTick), label: `${unit}/√Hz`, labelSize: 12 }],
      series: [{}, ...axes.map((j) => ({ label: names[j], stroke: AXIS_COLOURS[names[j]], width: 1.1, points: { show: false } }))],
      hooks: {
        drawClear: [() => { drawStart = performance.now(); }],
        draw: [(u) => {
          const peak = chart.latest && chart.latest.peak;
          if (peak) { // the peak: a dashed line at its frequency
            const x = u.valToPos(peak.hz, 'x', true);
            const { ctx } = u;
            ctx.save();
            ctx.strokeStyle = '#e3b341';
            ctx.setLineDash([4, 3]);
            ctx.beginPath();
            ctx.moveTo(x, u.bbox.top);
            ctx.lineTo(x, u.bbox.top + u.bbox.height);
            ctx.stroke();
            ctx.restore();
          }
          const ms = performance.now() - drawStart;
          chart.timing.ms += ms;
          chart.onTimed(ms);
        }],
      },
    };
    return new uPlot(opts, data, this.plotEl);
  }
}
