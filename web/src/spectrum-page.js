// The live spectrum page (web/spectrum.html): its own /ws connection (the page's ?token= and ?stream=),
// the last N seconds of one sensor's three axes, and twice a second their Welch PSD (spectrum.js) on a
// uPlot chart (log density over linear frequency: a vibration peak or mains interference shows as a
// spike). `window.imuscopeSpectrum` holds the newest spectrum for tests and the console.

import uPlot from 'uplot';

import { AXIS_COLOURS } from './axis-colours.js';
import { SPECTRUM_SENSORS as FIELDS } from './spectrum-chart.js';
import { welch } from './spectrum.js';

const REDRAW_MS = 500;
const MAX_SAMPLES = 30 * 1000; // 30 s at 1 kHz

const params = new URLSearchParams(window.location.search);
const sensorSelect = document.querySelector('[data-testid="spectrum-sensor"]');
const secondsSelect = document.querySelector('[data-testid="spectrum-seconds"]');
const status = document.querySelector('[data-testid="spectrum-status"]');
const chartEl = document.querySelector('[data-testid="spectrum-chart"]');
if (FIELDS[params.get('sensor')]) sensorSelect.value = params.get('sensor');
if (['5', '10', '30'].includes(params.get('seconds'))) secondsSelect.value = params.get('seconds');

const passOn = new URLSearchParams();
for (const key of ['token', 'stream']) if (params.get(key)) passOn.set(key, params.get(key));
document.querySelector('[data-testid="dashboard-link"]').href = `/${passOn.size ? `?${passOn}` : ''}`;

const ring = { t: [], values: [] }; // the newest samples of the chosen sensor: t (s), [x, y, z]
let plot = null;

function take(sample) {
  const [field, , scale] = FIELDS[sensorSelect.value];
  const raw = sample[field];
  if (!Array.isArray(raw) || raw.length !== 3 || !raw.every(Number.isFinite) || !Number.isFinite(sample.t)) return;
  const v = raw.map((x) => x * scale);
  const last = ring.t.length ? ring.t[ring.t.length - 1] : -Infinity;
  if (sample.t <= last) { // time went back (a replay looped, a new source): start again
    ring.t.length = 0;
    ring.values.length = 0;
  }
  ring.t.push(sample.t);
  ring.values.push(v);
  if (ring.t.length > MAX_SAMPLES) {
    ring.t.splice(0, ring.t.length - MAX_SAMPLES);
    ring.values.splice(0, ring.values.length - MAX_SAMPLES);
  }
}

function redraw() {
  const seconds = Number(secondsSelect.value);
  const n = ring.t.length;
  if (n < 64) return;
  const t0 = ring.t[n - 1] - seconds;
  let first = n - 1;
  while (first > 0 && ring.t[first - 1] > t0) first -= 1;
  const m = n - first;
  if (m < 64) return;
  const dts = [];
  for (let i = first + 1; i < n; i++) dts.push(ring.t[i] - ring.t[i - 1]);
  dts.sort((a, b) => a - b);
  const fs = 1 / dts[Math.floor(dts.length / 2)];
  const axes = [0, 1, 2].map((j) => welch(ring.values.slice(first).map((v) => v[j]), fs));
  const f = Array.from(axes[0].f).slice(1);
  const density = axes.map((a) => Array.from(a.psd).slice(1).map(Math.sqrt));
  window.imuscopeSpectrum = { sensor: sensorSelect.value, fs, samples: m, f, density };
  const unit = FIELDS[sensorSelect.value][1];
  if (plot === null || plot.imuscopeUnit !== unit) {
    if (plot !== null) plot.destroy();
    plot = new uPlot({
      title: `${sensorSelect.value}: PSD of the last ${seconds} s (Welch)`, width: Math.min(1000, chartEl.clientWidth || 900), height: 420,
      scales: { x: { time: false }, y: { distr: 3 } },
      axes: [{ label: 'frequency (Hz)', stroke: '#ccc', grid: { stroke: '#333' } },
        { label: `${unit}/√Hz`, stroke: '#ccc', grid: { stroke: '#333' }, size: 70,
          values: (u, splits) => splits.map((v) => (v > 0 ? v.toExponential(0).replace('e+', 'e') : '')) }],
      series: [{}, ...['x', 'y', 'z'].map((axis) => ({ label: axis, stroke: AXIS_COLOURS[axis], width: 1.2, points: { show: false } }))],
    }, [f, ...density], chartEl);
    plot.imuscopeUnit = unit;
  } else {
    plot.setData([f, ...density]);
  }
  status.textContent = `${m} samples at ${fs.toFixed(1)} Hz; resolution ${(f[0] || 0).toFixed(2)} Hz`;
  document.body.dataset.ready = 'true';
}

function connect() {
  const scheme = window.location.protocol === 'https:' ? 'wss' : 'ws';
  const ws = new WebSocket(`${scheme}://${window.location.host}/ws${passOn.size ? `?${passOn}` : ''}`);
  ws.onopen = () => { status.textContent = 'connected: collecting samples…'; };
  ws.onmessage = (event) => {
    let message;
    try {
      message = JSON.parse(event.data);
    } catch {
      return;
    }
    if (message.type === 'sample') take(message);
    else if (message.type === 'samples' && Array.isArray(message.samples)) message.samples.forEach(take);
  };
  ws.onclose = () => {
    status.textContent = 'not connected to the gateway: retrying…';
    setTimeout(connect, 2000);
  };
}

sensorSelect.addEventListener('change', () => {
  ring.t.length = 0;
  ring.values.length = 0;
  if (plot !== null) plot.imuscopeUnit = null;
});
secondsSelect.addEventListener('change', () => { if (plot !== null) plot.imuscopeUnit = null; });
setInterval(redraw, REDRAW_MS);
connect();
