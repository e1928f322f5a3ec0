// Live uPlot charts of the last CHART_WINDOW_S seconds (five always, the filter difference while comparing). Data comes from the state's ColumnRing as
// zero-copy views; update() makes at most ONE setData per chart per animation frame, and only when
// new samples arrived. Y ranges are fixed (gyro: stepped auto range) so axes don't jitter.
//
// Each chart redraws every CHART_FRAME_DIVIDER-th frame, staggered (charts 0, 3 on one frame, 1, 4
// on the next, 2 on the third): at 60 fps that is 20 redraws/s per chart, where a redraw scrolls a
// 10 s window by about two pixels. The charts are most of the page's canvas work: at 3 instead of 2
// the dashboard ran ~15 % more frames in headless Chromium with software compositing (a loaded
// machine, python -m benchmarks dashboard). A chart scrolled out of sight is not redrawn at all.
const CHART_FRAME_DIVIDER = 3;

import uPlot from 'uplot';
import { CHART_COLUMNS, CHART_WINDOW_S } from './state.js';
import { AXIS_COLOURS as C } from './axis-colours.js';
import { displayEulerFromEnuEuler, displayQuaternion } from './display-frame.js';
import { RAD2DEG } from './frames.js';

// °/s (the page's unit of every angular rate; the wire's is rad/s): up to the chips' largest full scale
const GYRO_STEPS = [30, 60, 125, 250, 500, 1000, 2000, 2500];
function gyroRange(_u, min, max) {
  let m = Math.max(Math.abs(min ?? 0), Math.abs(max ?? 0));
  if (!Number.isFinite(m)) m = 0; // no data (NaN from a source without gyro)
  const s = GYRO_STEPS.find((v) => v >= m * 1.05) ?? GYRO_STEPS[GYRO_STEPS.length - 1];
  return [-s, s];
}

// Filter difference: 0..20 deg, growing in 10 deg steps only while the window holds more.
function compareRange(_u, _min, max) {
  const m = Number.isFinite(max) ? max : 0;
  return [0, m <= 20 ? 20 : Math.ceil((m * 1.05) / 10) * 10];
}

export const CHART_SPECS = [
  { id: 'quat', title: 'quaternion', unit: '', range: [-1, 1], series: [['w', 'qw', C.w], ['x', 'qx', C.x], ['y', 'qy', C.y], ['z', 'qz', C.z]] },
  { id: 'euler', title: 'euler', unit: '°', range: [-180, 180], series: [['roll', 'roll', C.x], ['pitch', 'pitch', C.y], ['yaw', 'yaw', C.z]] },
  { id: 'accel', title: 'accel', unit: 'm/s²', range: [-20, 20], series: [['x', 'ax', C.x], ['y', 'ay', C.y], ['z', 'az', C.z]] },
  { id: 'gyro', title: 'gyro', unit: '°/s', range: gyroRange, series: [['x', 'gx', C.x], ['y', 'gy', C.y], ['z', 'gz', C.z]] },
  { id: 'mag', title: 'mag', unit: 'µT', range: [-100, 100], series: [['x', 'mx', C.x], ['y', 'my', C.y], ['z', 'mz', C.z]] },
  // shown only while the gateway compares two filters (state.config.compare)
  // while either filter warms up its samples are gaps (state.js) and the header says so (warmupNote)
  { id: 'compare', title: 'filter difference', unit: '°', range: compareRange, series: [['angle', 'cmp', '#e3b341']], onlyWhileComparing: true },
];

const CURSOR_SYNC_KEY = 'imuscope-charts';
const MIN_ZOOM_PX = 4; // a drag narrower than this is a click, not a range

// The whole recording (a replay, from the gateway's `replay_curves`): the quantity the user picks, as
// its live chart shows it (series, unit, range); the comparison filter's (dashed, "roll₂") only while
// one runs. columns(curves): its series' values, one array each; compare(curves): the comparison's.
const xyz = (v) => v && [v.x, v.y, v.z];
const wxyz = (q) => q && [q.w, q.x, q.y, q.z];
const rpy = (e) => e && [e.roll, e.pitch, e.yaw];
export const RECORDING_QUANTITIES = [
  { id: 'euler', label: 'Euler angles', columns: (c, frame) => rpy(inDisplayFrame(c.euler_deg, frame)),
    compare: (c, frame) => rpy(inDisplayFrame(c.compare_euler_deg, frame)) },
  { id: 'quat', label: 'quaternion', columns: (c, frame) => wxyz(quaternionsInDisplayFrame(c.q, frame)),
    compare: (c, frame) => wxyz(quaternionsInDisplayFrame(c.compare_q, frame)) },
  { id: 'gyro', label: 'gyro', columns: (c) => xyz(c.gyro_radps)?.map((a) => (Array.isArray(a) ? a.map((v) => (Number.isFinite(v) ? v * RAD2DEG : NaN)) : a)) },
  { id: 'accel', label: 'accel', columns: (c) => xyz(c.accel_mps2) },
  { id: 'mag', label: 'mag', columns: (c) => xyz(c.mag_uT) },
  { id: 'compare', label: 'filter difference', columns: (c) => c.angle_deg && [c.angle_deg], onlyWhileComparing: true },
];
const DASH = [4, 3];

/** The whole-recording chart's spec for a quantity, with the comparison's series or without. */
export function recordingSpec(quantityId, comparing) {
  const live = CHART_SPECS.find((s) => s.id === quantityId);
  const q = RECORDING_QUANTITIES.find((r) => r.id === quantityId);
  const compared = comparing && q.compare ? live.series.map(([label, col, color]) => [`${label}₂`, `${col}2`, color, DASH]) : [];
  return { id: 'recording', title: 'whole recording', unit: live.unit, range: live.range, quantity: quantityId,
    series: [...live.series, ...compared] };
}

/** The difference chart's note while a filter starts up (its estimate is still converging), or ''. */
export function warmupNote(state) {
  const names = [];
  if (state.health.warmingUp && state.config.filter) names.push(state.config.filter.name);
  if (state.health.compare && state.health.compare.warmingUp && state.config.compare) names.push(state.config.compare.name);
  if (!names.length) return '';
  return `${names.join(' and ')} warming up: difference not shown yet`;
}

function formatValue(v, unit) {
  if (!Number.isFinite(v)) return '—';
  const digits = Math.abs(v) >= 100 ? 1 : Math.abs(v) >= 10 ? 2 : 3;
  return `${v.toFixed(digits)}${unit ? ` ${unit}` : ''}`;
}

/** A recording's Euler curves ({roll, pitch, yaw} arrays, ENU) in display frame `frame` (or null). */
function inDisplayFrame(curves, frame) {
  if (!curves || frame === 'ENU') return curves;
  const n = Math.min(curves.roll?.length ?? 0, curves.pitch?.length ?? 0, curves.yaw?.length ?? 0);
  const out = { roll: new Array(n), pitch: new Array(n), yaw: new Array(n) };
  const e = { roll: 0, pitch: 0, yaw: 0 };
  for (let i = 0; i < n; i++) {
    displayEulerFromEnuEuler(frame, curves.roll[i], curves.pitch[i], curves.yaw[i], e);
    out.roll[i] = e.roll; out.pitch[i] = e.pitch; out.yaw[i] = e.yaw;
  }
  return out;
}

/** A recording's quaternion curves ({w, x, y, z} arrays, ENU) in display frame `frame` (or null). */
function quaternionsInDisplayFrame(curves, frame) {
  if (!curves || frame === 'ENU') return curves;
  const n = Math.min(...['w', 'x', 'y', 'z'].map((k) => curves[k]?.length ?? 0));
  const out = { w: new Array(n), x: new Array(n), y: new Array(n), z: new Array(n) };
  const q = [1, 0, 0, 0];
  for (let i = 0; i < n; i++) {
    displayQuaternion(frame, curves.w[i], curves.x[i], curves.y[i], curves.z[i], q);
    out.w[i] = q[0]; out.x[i] = q[1]; out.y[i] = q[2]; out.z[i] = q[3];
  }
  return out;
}

/** The index of the value in the ascending `ts` nearest to t. */
function nearestIndex(ts, t) {
  let a = 0;
  let b = ts.length - 1;
  while (b - a > 1) {
    const m = (a + b) >> 1;
    if (ts[m] <= t) a = m;
    else b = m;
  }
  return Math.abs(ts[b] - t) < Math.abs(ts[a] - t) ? b : a;
}

// Fixed-width window: fills from the left, then scrolls with the newest sample at the right edge.
function xRange(_u, min, max) {
  if (max == null || !Number.isFinite(max)) return [0, CHART_WINDOW_S];
  if (Number.isFinite(min) && max - min < CHART_WINDOW_S) return [min, min + CHART_WINDOW_S];
  return [max - CHART_WINDOW_S, max];
}

const AXIS = {
  stroke: '#8b96a8',
  font: '11px system-ui, sans-serif',
  grid: { stroke: '#1f2733', width: 1 },
  ticks: { stroke: '#2a3340', width: 1, size: 4 },
};

/** The time axis' labels: seconds from `origin`, with as many decimals as the ticks' spacing needs
 * (ticks half a second apart read 0.5s 1.0s, not 1s 1s). */
export function secondsLabels(vals, origin) {
  const step = vals.length > 1 ? Math.abs(vals[1] - vals[0]) : 1;
  let digits = 0;
  while (digits < 3 && Math.abs(step * 10 ** digits - Math.round(step * 10 ** digits)) > 1e-6) digits++;
  return vals.map((v) => `${(v - origin).toFixed(digits)}s`);
}

export class Charts {
  /**
   * @param {HTMLElement} container  the chart column
   * @param {import('./state.js').DashboardState} state
   */
  constructor(container, state) {
    this.state = state;
    this.ring = state.ring;
    this.charts = [];
    this.frame = 0;
    this.setDataCalls = 0;
    this._byPlot = new Map();
    this.recording = null; // the whole-recording chart (made with the first replay_curves, again for another quantity)
    this.recordingKey = null; // its quantity and whether it shows a comparison
    this.curvesVersion = -1;
    this.recordingVersion = -1; // the timeline's version its position line was drawn for
    this.quantity = document.createElement('select'); // what it shows (the user picks)
    this.quantity.dataset.testid = 'recording-quantity';
    this.quantity.setAttribute('aria-label', 'what the whole-recording chart shows');
    this.quantity.innerHTML = RECORDING_QUANTITIES.map((q) => `<option value="${q.id}">${q.label}</option>`).join('');
    this.quantity.addEventListener('change', () => { this.recordingKey = null; });
    this.zoom = null; // [min, max] s of a dragged range, or null (the live window)
    this.zoomVersion = 0;

    this.resetZoomButton = document.createElement('button');
    this.resetZoomButton.type = 'button';
    this.resetZoomButton.className = 'chart-reset-zoom';
    this.resetZoomButton.dataset.testid = 'charts-reset-zoom';
    this.resetZoomButton.textContent = 'reset zoom';
    this.resetZoomButton.title = 'back to the whole window (or double-click a chart); drag across a chart to zoom';
    this.resetZoomButton.hidden = true;
    this.resetZoomButton.addEventListener('click', () => this.resetZoom());
    container.appendChild(this.resetZoomButton);

    for (const spec of CHART_SPECS) {
      const chart = this._makeChart(spec, container);
      if (spec.onlyWhileComparing) chart.box.hidden = true;
      this.charts.push(chart);
    }
  }

  _makeChart(spec, container) {
    const box = document.createElement('section');
    box.className = 'chart';
    box.dataset.testid = `chart-${spec.id}`;
    const head = document.createElement('header');
    head.innerHTML = `<span class="chart-title">${spec.title}</span>${spec.unit ? `<span class="chart-unit">${spec.unit}</span>` : ''}`
      + spec.series.map(([label, col, color]) => `<span class="chart-key" style="--c:${color}">${label}`
        + `<span class="chart-value num" data-testid="cursor-${spec.id}-${col}"></span></span>`).join('')
      + `<span class="chart-cursor-t num" data-testid="cursor-${spec.id}-t"></span>`;
    if (spec.onlyWhileComparing) {
      const note = document.createElement('span');
      note.className = 'chart-note';
      note.dataset.testid = `chart-${spec.id}-note`;
      head.appendChild(note);
    }
    const plotEl = document.createElement('div');
    plotEl.className = 'chart-plot';
    // for a screen reader: a picture, named by what it plots (the values are in the readouts)
    plotEl.setAttribute('role', 'img');
    plotEl.setAttribute('aria-label', `${spec.title} chart${spec.unit ? ` in ${spec.unit}` : ''}: `
      + `${spec.series.map(([label]) => label).join(', ')}, ${spec.id === 'recording' ? 'the whole recording' : `the last ${CHART_WINDOW_S} s`}`);
    plotEl.setAttribute('aria-description', 'the arrow keys move the cursor and read out its values');
    // the keyboard reaches the chart (Tab) and moves its cursor: arrows by a hundredth of the window
    // (with Shift a tenth), Home / End to the oldest / newest sample, Escape hides it; what the cursor
    // reads is said in the live region below (time, each series' value and unit)
    plotEl.tabIndex = 0;
    plotEl.setAttribute('aria-keyshortcuts', 'ArrowLeft ArrowRight Home End Escape');
    const said = document.createElement('div');
    said.className = 'sr-only';
    said.dataset.testid = `chart-${spec.id}-said`;
    said.setAttribute('aria-live', 'polite');
    box.append(head, plotEl, said);
    container.appendChild(box);

    const cols = spec.series.map(([, col]) => 1 + CHART_COLUMNS.indexOf(col));
    // time spent drawing (uPlot draws in a microtask after setData, between drawClear and draw)
    const timing = { t0: 0, ms: 0, draws: 0 };
    const opts = {
      width: 300,
      height: 100,
      legend: { show: false }, // the values under the cursor go into the header (showCursorValues)
      // hover / scrub: one cursor on every chart (sync); drag across a range: zoom all charts into it
      cursor: { show: true, sync: { key: CURSOR_SYNC_KEY }, points: { show: false }, drag: { x: true, y: false, setScale: false } },
      select: { show: true },
      hooks: {
        setCursor: [(u) => this._showCursorValues(u)],
        setSelect: [(u) => this._zoomToSelection(u)],
        drawClear: [() => { timing.t0 = performance.now(); }],
        draw: [() => { timing.ms += performance.now() - timing.t0; timing.draws++; }],
      },
      scales: {
        x: { time: false, range: (u, min, max) => this._xRange(u, min, max) },
        y: { range: spec.range },
      },
      axes: [
        { ...AXIS, size: 22, space: 50, values: (_u, vals) => secondsLabels(vals, this.timeOrigin()) },
        { ...AXIS, size: 38, space: 20 },
      ],
      series: [{}, ...spec.series.map(([label, , color, dash]) => ({ label, stroke: color, width: 1.25, dash, points: { show: false } }))],
    };
    const data = [new Float64Array(0), ...cols.map(() => new Float64Array(0))];
    const plot = new uPlot(opts, data, plotEl);
    const chart = { spec, cols, plot, data, el: plotEl, box, version: -1, head, timing, said, ...this._cursorEls(box, spec) };
    this._byPlot.set(plot, chart);
    plotEl.addEventListener('dblclick', () => this.resetZoom());
    plotEl.addEventListener('keydown', (e) => this._onKey(chart, e));
    // focused (Tab scrolled it into sight, perhaps from off screen): its data now, not in a frame or two
    plotEl.addEventListener('focus', () => { if (spec.id !== 'recording') this._setData(chart, this.ring.views()); });
    // off screen (the chart column scrolled, a phone's page): no redraws until it comes back
    chart.onScreen = true;
    chart.observers = [new IntersectionObserver(([entry]) => {
      chart.onScreen = entry.isIntersecting;
      if (entry.isIntersecting) chart.version = -1;
    }), new ResizeObserver(() => this._fit(chart))];
    chart.observers[0].observe(box);
    chart.observers[1].observe(plotEl);
    return chart;
  }

  _xRange(u, min, max) {
    if (this.zoom !== null) return this.zoom;
    return u === this.recording?.plot ? [min ?? 0, max > min ? max : (min ?? 0) + 1] : xRange(u, min, max);
  }

  /** A dragged range zooms every chart into it (double-click or resetZoom() goes back). */
  _zoomToSelection(u) {
    const sel = u.select;
    if (sel.width < MIN_ZOOM_PX) return;
    const lo = u.posToVal(sel.left, 'x');
    const hi = u.posToVal(sel.left + sel.width, 'x');
    u.setSelect({ left: 0, top: 0, width: 0, height: 0 }, false);
    if (!(hi > lo)) return;
    this.zoom = [lo, hi];
    this.zoomVersion++;
  }

  resetZoom() {
    if (this.zoom === null) return;
    this.zoom = null;
    this.zoomVersion++;
  }

  /** Hover or scrub: every series' value at the cursor's time, with its unit, in the chart's header. */
  _showCursorValues(u) {
    const chart = this._byPlot.get(u);
    if (!chart) return;
    const idx = u.cursor.idx;
    const shown = idx !== null && idx !== undefined && u.data[0] && idx < u.data[0].length;
    const unit = chart.spec.unit;
    chart.spec.series.forEach(([, col], i) => {
      const el = chart.values[col];
      if (el) el.textContent = shown ? ` ${formatValue(u.data[i + 1][idx], unit)}` : '';
    });
    chart.cursorT.textContent = shown ? `t ${(u.data[0][idx] - this.timeOrigin()).toFixed(3)} s` : '';
    chart.cursorT.dataset.tS = shown ? String(u.data[0][idx]) : '';
  }

  /** A key on a focused chart: moves its cursor (and every chart's, synced) and says what it reads. */
  _onKey(chart, e) {
    if (e.altKey || e.ctrlKey || e.metaKey) return;
    const u = chart.plot;
    const ts = u.data[0];
    if (e.key === 'Escape') {
      if (u.cursor.idx === null || u.cursor.idx === undefined) return;
      u.setCursor({ left: -10, top: -10 }, true, true);
      chart.said.textContent = '';
      e.preventDefault();
      return;
    }
    const moves = { ArrowLeft: -1, ArrowRight: 1, Home: 0, End: 0 };
    if (!(e.key in moves)) return;
    e.preventDefault(); // (the page does not scroll while a chart has the keys)
    if (!ts || !ts.length) {
      chart.said.textContent = `${chart.spec.title}: no samples yet`;
      return;
    }
    const n = ts.length;
    const { min, max } = u.scales.x; // the window shown (a step is a share of it)
    const lo = Math.max(ts[0], Number.isFinite(min) ? min : ts[0]);
    const hi = Math.min(ts[n - 1], Number.isFinite(max) ? max : ts[n - 1]);
    const span = Number.isFinite(min) && Number.isFinite(max) && max > min ? max - min : hi - lo;
    const idx = u.cursor.idx;
    const has = idx !== null && idx !== undefined && idx < n;
    const dir = moves[e.key];
    let t;
    if (e.key === 'Home') t = lo;
    else if (e.key === 'End' || !has) t = hi;
    else t = ts[idx] + (dir * span) / (e.shiftKey ? 10 : 100);
    t = Math.min(hi, Math.max(lo, t));
    let i = nearestIndex(ts, t);
    if (has && dir !== 0 && i === idx) i = Math.min(n - 1, Math.max(0, idx + dir)); // at least one sample on
    u.setCursor({ left: u.valToPos(ts[i], 'x'), top: u.over.clientHeight / 2 }, true, true);
    chart.said.textContent = this.cursorWords(chart.spec.id) ?? '';
  }

  /** The cursor's reading in words: "gyro at 12.340 s: x 1.20 °/s, y -0.50 °/s, z 0.00 °/s", or null. */
  cursorWords(id) {
    const chart = this.charts.find((c) => c.spec.id === id) ?? (id === 'recording' ? this.recording : null);
    const at = this.cursorValues(id);
    if (!chart || !at) return null;
    const parts = chart.spec.series.map(([label, col]) => `${label} ${formatValue(at.values[col], chart.spec.unit)}`);
    return `${chart.spec.title} at ${(at.t_s - this.timeOrigin()).toFixed(3)} s: ${parts.join(', ')}`;
  }

  /** What the time labels count from: a replay's first sample (recording time, as its timeline bar;
   * a robot's clock reads 1700000000 s), else 0 (the source's own sensor time). */
  timeOrigin() {
    const tl = this.state.replay.timeline;
    return tl && Number.isFinite(tl.start_s) ? tl.start_s : 0;
  }

  /** What the cursor shows on a chart now: {t_s, values: {column: number}} (NaN: none). */
  cursorValues(id) {
    const chart = this.charts.find((c) => c.spec.id === id) ?? (id === 'recording' ? this.recording : null);
    if (!chart) return null;
    const idx = chart.plot.cursor.idx;
    if (idx === null || idx === undefined || !chart.plot.data[0] || idx >= chart.plot.data[0].length) return null;
    const values = {};
    chart.spec.series.forEach(([, col], i) => { values[col] = chart.plot.data[i + 1][idx]; });
    return { t_s: chart.plot.data[0][idx], values };
  }

  /** What a chart plots now (for tests): {t_s: [...], values: {column: [...]}}, or null. */
  shownData(id) {
    const chart = this.charts.find((c) => c.spec.id === id) ?? (id === 'recording' ? this.recording : null);
    if (!chart || !chart.plot.data[0]) return null;
    const values = {};
    chart.spec.series.forEach(([, col], i) => { values[col] = Array.from(chart.plot.data[i + 1] ?? []); });
    return { t_s: Array.from(chart.plot.data[0]), values };
  }

  /** Client coordinates of time t on a chart (for tests: hover there). */
  pointAt(id, tS) {
    const chart = this.charts.find((c) => c.spec.id === id) ?? (id === 'recording' ? this.recording : null);
    if (!chart) return null;
    const r = chart.plot.over.getBoundingClientRect();
    return { x: r.left + chart.plot.valToPos(tS, 'x'), y: r.top + r.height / 2 };
  }

  _fit(chart) {
    const w = Math.max(50, Math.floor(chart.el.clientWidth));
    const h = Math.max(40, Math.floor(chart.el.clientHeight));
    chart.plot.setSize({ width: w, height: h });
  }

  _cursorEls(box, spec) {
    const values = {};
    for (const [, col] of spec.series) values[col] = box.querySelector(`[data-testid="cursor-${spec.id}-${col}"]`);
    return { values, cursorT: box.querySelector(`[data-testid="cursor-${spec.id}-t"]`) };
  }

  /** The whole-recording chart: shown during a replay once its curves are known, in its own strip
   * under the 3D view (the live charts keep their column), with a line at the replay's position. */
  _updateRecording() {
    const st = this.state;
    const curves = st.replay.curves;
    const tl = st.replay.timeline;
    const show = curves !== null && tl !== null && Number.isFinite(tl.end_s);
    const strip = this.recordingContainer();
    if (!strip) return;
    if (strip.hidden === show) strip.hidden = !show;
    if (!show) return;
    // the comparison only while one runs (and the curves have it: a new pass follows a switch)
    const comparing = st.config.compare !== null && Array.isArray(curves.angle_deg);
    const differenceOption = this.quantity.querySelector('option[value="compare"]');
    if (differenceOption.disabled === comparing) differenceOption.disabled = !comparing;
    if (this.quantity.value === 'compare' && !comparing) this.quantity.value = 'euler';
    const key = `${this.quantity.value}:${comparing}`;
    if (this.recordingKey !== key) {
      this.recordingKey = key;
      this._dropRecording();
      this.recording = this._makeChart(recordingSpec(this.quantity.value, comparing), strip);
      this.recording.head.querySelector('.chart-title').after(this.quantity);
      this.recording.position = document.createElement('div');
      this.recording.position.className = 'recording-position';
      this.recording.position.dataset.testid = 'recording-position';
      this.recording.plot.over.appendChild(this.recording.position);
      this.curvesVersion = -1;
      this.recordingVersion = -1;
    }
    const chart = this.recording;
    if (chart.zoomVersion !== this.zoomVersion && this.curvesVersion === st.replay.curvesVersion) {
      chart.zoomVersion = this.zoomVersion;
      chart.plot.setData(chart.plot.data);
      this.recordingVersion = -1;
    }
    if (this.curvesVersion !== st.replay.curvesVersion || this.curvesFrame !== st.displayFrame) {
      this.curvesVersion = st.replay.curvesVersion;
      this.curvesFrame = st.displayFrame;
      const n = curves.t_s.length;
      const col = (a) => (Array.isArray(a) && a.length === n ? Float64Array.from(a, (v) => (Number.isFinite(v) ? v : NaN))
        : new Float64Array(n).fill(NaN));
      const q = RECORDING_QUANTITIES.find((r) => r.id === chart.spec.quantity);
      const frame = st.displayFrame;
      const columns = [...(q.columns(curves, frame) ?? []), ...(comparing && q.compare ? q.compare(curves, frame) ?? [] : [])];
      chart.plot.setData([col(curves.t_s), ...chart.spec.series.map((_, i) => col(columns[i]))]);
      this.recordingVersion = -1;
    }
    // where the replay is: a line at its position (moved when the timeline or the plot's size changed)
    const w = chart.plot.over.clientWidth;
    const version = `${st.replay.version}:${w}`;
    if (this.recordingVersion !== version) {
      this.recordingVersion = version;
      const x = Number.isFinite(tl.t_s) ? chart.plot.valToPos(tl.t_s, 'x') : NaN;
      chart.position.hidden = !(x >= 0 && x <= w);
      if (!chart.position.hidden) chart.position.style.left = `${x}px`;
      chart.position.dataset.tS = String(tl.t_s);
    }
  }

  _dropRecording() {
    const chart = this.recording;
    if (!chart) return;
    for (const o of chart.observers) o.disconnect();
    this._byPlot.delete(chart.plot);
    chart.plot.destroy();
    chart.box.remove();
    this.recording = null;
  }

  recordingContainer() {
    return document.querySelector('[data-testid="recording-strip"]');
  }

  /** Frame loop: at most one setData per chart, only for charts whose data changed. */
  update() {
    this._updateRecording();
    this.resetZoomButton.hidden = this.zoom === null;
    const frame = this.frame++;
    const version = this.ring.version;
    let views = null;
    const comparing = this.state.config.compare !== null;
    for (let k = 0; k < this.charts.length; k++) {
      const c = this.charts[k];
      if (c.spec.onlyWhileComparing) {
        if (c.box.hidden === comparing) {
          c.box.hidden = !comparing;
          c.version = -1;
        }
        if (!comparing) continue;
        const note = warmupNote(this.state);
        if (c.note !== note) {
          c.note = note;
          c.head.querySelector('.chart-note').textContent = note;
        }
      }
      const zoomChanged = c.zoomVersion !== this.zoomVersion;
      if (!c.onScreen || (c.version === version && !zoomChanged) || (frame + k) % CHART_FRAME_DIVIDER !== 0) continue;
      views ??= this.ring.views();
      this._setData(c, views);
    }
    return views !== null;
  }

  /** The ring's newest rows into one chart (its version and zoom now current). */
  _setData(c, views) {
    c.version = this.ring.version;
    c.zoomVersion = this.zoomVersion;
    c.data[0] = views[0];
    for (let i = 0; i < c.cols.length; i++) c.data[i + 1] = views[c.cols[i]];
    const t0 = performance.now();
    c.plot.setData(c.data);
    c.timing.ms += performance.now() - t0; // its scales; the drawing is timed by the draw hooks
    this.setDataCalls++;
  }
}
