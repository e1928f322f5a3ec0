// The noise report page (web/noise.html): fetches /recordings/NAME/noise and draws, per sensor, the
// figures (with their units and the Allan minimum's confidence from its clusters), a log-log uPlot
// chart of the overlapping Allan deviation per axis with the fitted read-off lines (white noise
// N/sqrt(tau), bias instability 0.664 B, random walk K sqrt(tau/3)) and the Welch PSD.

import uPlot from 'uplot';

import { AXIS_COLOURS } from './axis-colours.js';

const BIAS_FACTOR = 0.664;
const TITLES = { gyro: 'Gyroscope', accel: 'Accelerometer', mag: 'Magnetometer' };

/** `path` with the page's ?token= (the recordings are the operator's). */
export function withPageToken(path, loc = window.location) {
  const token = new URLSearchParams(loc.search).get('token');
  return token ? `${path}${path.includes('?') ? '&' : '?'}token=${encodeURIComponent(token)}` : path;
}

function fmt(v, unit = '') {
  if (v === null || v === undefined || !Number.isFinite(v)) return '—';
  return `${Number(v.toPrecision(3))} ${unit}`.trim();
}

/** The read-off lines over the curve's taus: [white, bias, walk] (null where the term is 0). */
export function readOffLines(tau, summary) {
  const line = (k, f) => (k > 0 ? tau.map(f) : tau.map(() => null));
  return [
    line(summary.white, (t) => summary.white / Math.sqrt(t)),
    line(summary.bias_instability, () => BIAS_FACTOR * summary.bias_instability),
    line(summary.random_walk, (t) => summary.random_walk * Math.sqrt(t / 3)),
  ];
}

/** The lines of figures for one sensor: [label, value text]. */
export function figureRows(name, s) {
  const rows = [];
  if (name === 'gyro') {
    rows.push(['angle random walk', `${fmt(s.arw_deg_rth, 'deg/√h')} (noise density ${fmt(s.density_dps_rthz, 'dps/√Hz')})`]);
    rows.push(['bias instability', `${fmt(s.bias_instability_deg_h, 'deg/h')} at τ = ${fmt(s.bias_instability_tau_s, 's')}`]);
    rows.push(['rate random walk', fmt(s.rrw_deg_h_rth, 'deg/h/√h')]);
  } else if (name === 'accel') {
    rows.push(['velocity random walk', `${fmt(s.vrw_mps_rth, 'm/s/√h')} (noise density ${fmt(s.density_ug_rthz, 'µg/√Hz')})`]);
    rows.push(['bias instability', `${fmt(s.bias_instability_ug, 'µg')} at τ = ${fmt(s.bias_instability_tau_s, 's')}`]);
    rows.push(['acceleration random walk', fmt(s.random_walk, 'm/s²/√s')]);
  } else {
    rows.push(['white noise', fmt(s.density_one_sided, 'µT/√Hz')]);
    rows.push(['bias instability', `${fmt(s.bias_instability, 'µT')} at τ = ${fmt(s.bias_instability_tau_s, 's')}`]);
  }
  const d = s.datasheet;
  rows.push([`datasheet (${d.part})`, d.board_over_datasheet === null ? d.says
    : `${d.says}; this board ${d.board_over_datasheet.toFixed(2)} × the datasheet`]);
  return rows;
}

/** The filter parameters the noise implies, beside the current ones: [parameter, current, implied, taken]
 * (taken: what `imuscope noise RECORDING --apply --device NAME` makes the filters take, or "advice"). */
export function parameterRows(parameters) {
  return (parameters || []).map((p) => [p.parameter, fmt(p.current), fmt(p.implied),
    p.applies ? 'with noise --apply' : 'advice only']);
}

/** A tick label for a log axis: 1e-4, 0.01, 1, 100 (uPlot's default rounds small ones to 0). */
export function logTick(v) {
  if (v === null || !Number.isFinite(v) || v <= 0) return '';
  return v >= 0.01 && v < 1e4 ? String(Number(v.toPrecision(2))) : v.toExponential(0).replace('e+', 'e');
}

/** The y range of a log chart: the measured curves' span with some room (the read-off lines may
 * run beyond it; they are clipped, not allowed to squeeze the curves). */
export function logRange(curves) {
  const values = curves.flat().filter((v) => Number.isFinite(v) && v > 0);
  if (!values.length) return [1e-6, 1];
  return [Math.min(...values) / 2, Math.max(...values) * 2];
}

function logChart(el, title, x, series, yLabel, xLabel, yRange) {
  const ticks = (u, splits) => splits.map(logTick);
  const opts = {
    title, width: Math.min(560, el.clientWidth || 560), height: 300,
    scales: { x: { time: false, distr: 3 }, y: { distr: 3, range: () => yRange } },
    axes: [{ label: xLabel, stroke: '#ccc', grid: { stroke: '#333' }, values: ticks },
      { label: yLabel, stroke: '#ccc', grid: { stroke: '#333' }, size: 70, values: ticks }],
    series: [{}, ...series.map((s) => ({ label: s.label, stroke: s.colour, dash: s.dash, width: s.width || 1.5,
      points: { show: false }, spanGaps: true }))],
    legend: { live: false },
  };
  return new uPlot(opts, [x, ...series.map((s) => s.data)], el);
}

function sensorSection(name, sensor) {
  const section = document.createElement('section');
  section.className = 'noise-sensor';
  section.dataset.testid = `noise-${name}`;
  const h = document.createElement('h2');
  h.textContent = `${TITLES[name] || name} (${sensor.unit})`;
  const table = document.createElement('table');
  table.className = 'noise-figures';
  for (const [label, value] of figureRows(name, sensor.summary)) {
    const tr = table.insertRow();
    tr.insertCell().textContent = label;
    tr.insertCell().textContent = value;
  }
  const axesTable = document.createElement('table');
  axesTable.className = 'noise-axes';
  axesTable.createTHead().insertRow().append(...['axis', 'N', 'B', 'K', 'Allan minimum (±, clusters)']
    .map((t) => Object.assign(document.createElement('th'), { textContent: t })));
  for (const [axis, a] of Object.entries(sensor.axes)) {
    const tr = axesTable.insertRow();
    const i = a.allan.tau_s.indexOf(a.minimum.tau_s);
    const clusters = i >= 0 ? a.allan.clusters[i] : null;
    for (const text of [axis, fmt(a.white), fmt(a.bias_instability), fmt(a.random_walk),
      `${fmt(a.minimum.adev)} at ${fmt(a.minimum.tau_s, 's')} (±${Math.round(100 * a.minimum.rel_error)} %, ${fmt(clusters)})`]) {
      tr.insertCell().textContent = text;
    }
  }
  const charts = document.createElement('div');
  charts.className = 'noise-charts';
  const adevEl = document.createElement('div');
  adevEl.dataset.testid = `noise-${name}-adev`;
  const psdEl = document.createElement('div');
  psdEl.dataset.testid = `noise-${name}-psd`;
  charts.append(adevEl, psdEl);
  section.append(h, table, axesTable, charts);
  const needs = sensor.summary.needs_s;
  const enough = sensor.summary.enough;
  const note = document.createElement('p');
  note.className = 'noise-needs';
  note.textContent = 'still recording needed: ' + Object.entries(needs).map(([k, v]) =>
    `${k.replace('_', ' ')} ${v >= 60 ? `${(v / 60).toFixed(1)} min` : `${Math.round(v)} s`} (${enough[k] ? 'have it' : 'not reached'})`).join('; ');
  section.append(note);
  return { section, draw: () => {
    const tau = sensor.axes.x.allan.tau_s;
    const axisSeries = Object.entries(sensor.axes).map(([axis, a]) => ({ label: axis, colour: AXIS_COLOURS[axis], data: a.allan.adev }));
    const [white, bias, walk] = readOffLines(tau, sensor.summary);
    logChart(adevEl, 'overlapping Allan deviation', tau, [...axisSeries,
      { label: 'N/√τ', colour: '#e6e6e6', dash: [6, 4], width: 1, data: white },
      { label: '0.664 B', colour: '#ffb347', dash: [6, 4], width: 1, data: bias },
      { label: 'K√(τ/3)', colour: '#c080ff', dash: [6, 4], width: 1, data: walk }], sensor.unit, 'τ (s)',
    logRange(axisSeries.map((a) => a.data)));
    const f = sensor.axes.x.psd.f_hz;
    const psd = Object.entries(sensor.axes).map(([axis, a]) => ({ label: axis, colour: AXIS_COLOURS[axis], data: a.psd.density }));
    logChart(psdEl, 'PSD (Welch, one-sided)', f, psd, `${sensor.unit}/√Hz`, 'frequency (Hz)', logRange(psd.map((a) => a.data)));
  } };
}

async function main() {
  const name = new URLSearchParams(window.location.search).get('recording') || '';
  document.querySelector('[data-testid="noise-recording"]').textContent = name || '—';
  document.querySelector('[data-testid="dashboard-link"]').href = withPageToken('/');
  const status = document.querySelector('[data-testid="noise-status"]');
  if (!name) {
    status.textContent = 'no recording named: open this page from the recordings list';
    return;
  }
  let response;
  for (;;) { // 202 while the gateway computes it (an hour of samples takes seconds)
    try {
      response = await fetch(withPageToken(`/recordings/${encodeURIComponent(name)}/noise`), { cache: 'no-store' });
    } catch (err) {
      status.textContent = `the gateway is out of reach: ${err.message}`;
      return;
    }
    if (response.status !== 202) break;
    status.textContent = 'computing the report…';
    await new Promise((resolve) => { setTimeout(resolve, 1000); });
  }
  if (!response.ok) {
    status.textContent = (await response.text()).trim() || `the gateway answered ${response.status}`;
    return;
  }
  const report = await response.json();
  status.textContent = `${report.samples.toLocaleString('en')} samples at ${report.rate_hz} Hz, `
    + `${(report.duration_s / 60).toFixed(1)} min`;
  const warnings = document.querySelector('[data-testid="noise-warnings"]');
  for (const w of report.warnings) warnings.append(Object.assign(document.createElement('li'), { textContent: w }));
  const holder = document.querySelector('[data-testid="noise-sensors"]');
  for (const [sensorName, sensor] of Object.entries(report.sensors)) {
    const { section, draw } = sensorSection(sensorName, sensor);
    holder.append(section);
    draw();
  }
  const rows = parameterRows(report.filter_parameters);
  if (rows.length) {
    const section = document.createElement('section');
    section.className = 'noise-sensor';
    section.dataset.testid = 'noise-parameters';
    const h = document.createElement('h2');
    h.textContent = 'Filter parameters the noise implies';
    const table = document.createElement('table');
    table.className = 'noise-axes';
    table.createTHead().insertRow().append(...['parameter', 'current', 'implied', 'taken']
      .map((t) => Object.assign(document.createElement('th'), { textContent: t })));
    for (const [i, cells] of rows.entries()) {
      const tr = table.insertRow();
      tr.title = report.filter_parameters[i].why;
      for (const text of cells) tr.insertCell().textContent = text;
    }
    section.append(h, table);
    holder.append(section);
  }
  document.body.dataset.ready = 'true';
}

if (typeof window !== 'undefined' && typeof document !== 'undefined') main();
