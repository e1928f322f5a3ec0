// Live uPlot charts of the last CHART_WINDOW_S seconds (five always, the filter difference while comparing). Data comes from the state's ColumnRing as
// zero-copy views; update() makes at most ONE setData per chart per animation frame, and only when
// new samples arrived. Y ranges are fixed (gyro: stepped auto range) so axes don't jitter.
//
// Each chart redraws every CHART_FRAME_DIVIDER-th frame, staggered (charts 0, 2, 4 on one frame,
// 1, 3 on the next): at 60 fps that is 30 redraws/s per chart, where one frame scrolls a 10 s window
// by about a pixel, and it halves the per-frame canvas work (measured: 57 -> 60 fps in headless
// Chromium with software compositing).
const CHART_FRAME_DIVIDER = 2;

import uPlot from 'uplot';
import { CHART_COLUMNS, CHART_WINDOW_S } from './state.js';

const C = { w: '#e6e6e6', x: '#ff5c5c', y: '#5cd65c', z: '#5c9dff' };

const GYRO_STEPS = [0.5, 1, 2, 5, 10, 20, 40];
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
  { id: 'gyro', title: 'gyro', unit: 'rad/s', range: gyroRange, series: [['x', 'gx', C.x], ['y', 'gy', C.y], ['z', 'gz', C.z]] },
  { id: 'mag', title: 'mag', unit: 'µT', range: [-100, 100], series: [['x', 'mx', C.x], ['y', 'my', C.y], ['z', 'mz', C.z]] },
  // shown only while the gateway compares two filters (state.compare)
  { id: 'compare', title: 'filter difference (deg)', unit: '', range: compareRange, series: [['angle', 'cmp', '#e3b341']], onlyWhileComparing: true },
];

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

    for (const spec of CHART_SPECS) {
      const box = document.createElement('section');
      box.className = 'chart';
      box.dataset.testid = `chart-${spec.id}`;
      const head = document.createElement('header');
      head.innerHTML = `<span class="chart-title">${spec.title}</span>${spec.unit ? `<span class="chart-unit">${spec.unit}</span>` : ''}`
        + spec.series.map(([label, , color]) => `<span class="chart-key" style="--c:${color}">${label}</span>`).join('');
      const plotEl = document.createElement('div');
      plotEl.className = 'chart-plot';
      box.append(head, plotEl);
      container.appendChild(box);

      const cols = spec.series.map(([, col]) => 1 + CHART_COLUMNS.indexOf(col));
      const opts = {
        width: 300,
        height: 100,
        legend: { show: false },
        cursor: { show: false, drag: { x: false, y: false, setScale: false } },
        select: { show: false },
        scales: {
          x: { time: false, range: xRange },
          y: { range: spec.range },
        },
        axes: [
          { ...AXIS, size: 22, space: 50, values: (_u, vals) => vals.map((v) => `${v.toFixed(0)}s`) },
          { ...AXIS, size: 38, space: 20 },
        ],
        series: [{}, ...spec.series.map(([label, , color]) => ({ label, stroke: color, width: 1.25, points: { show: false } }))],
      };
      const data = [new Float64Array(0), ...cols.map(() => new Float64Array(0))];
      const plot = new uPlot(opts, data, plotEl);
      const chart = { spec, cols, plot, data, el: plotEl, box, version: -1 };
      if (spec.onlyWhileComparing) box.hidden = true;
      this.charts.push(chart);
      new ResizeObserver(() => this._fit(chart)).observe(plotEl);
    }
  }

  _fit(chart) {
    const w = Math.max(50, Math.floor(chart.el.clientWidth));
    const h = Math.max(40, Math.floor(chart.el.clientHeight));
    chart.plot.setSize({ width: w, height: h });
  }

  /** Frame loop: at most one setData per chart, only for charts whose data changed. */
  update() {
    const frame = this.frame++;
    const version = this.ring.version;
    let views = null;
    const comparing = this.state.compare !== null;
    for (let k = 0; k < this.charts.length; k++) {
      const c = this.charts[k];
      if (c.spec.onlyWhileComparing) {
        if (c.box.hidden === comparing) {
          c.box.hidden = !comparing;
          c.version = -1;
        }
        if (!comparing) continue;
      }
      if (c.version === version || (frame + k) % CHART_FRAME_DIVIDER !== 0) continue;
      c.version = version;
      views ??= this.ring.views();
      c.data[0] = views[0];
      for (let i = 0; i < c.cols.length; i++) c.data[i + 1] = views[c.cols[i]];
      c.plot.setData(c.data);
      this.setDataCalls++;
    }
    return views !== null;
  }
}
