// The top bar's controls: filter and comparison <select>s, reset view, charts on/off, tare, untare.
// The selects mirror the gateway's config (hello / config broadcasts): a choice is sent as
// set_filter / compare and the select shows the gateway's answer once the `config` arrives (an
// `error` resyncs it to the current config). Both are disabled when the source sends fused
// quaternions (hello.filter null) or the gateway offers no filters. A replay of a file with its own
// orientation (config `recorded_orientation`) offers "recorded orientation" (set_filter null) beside
// the filters, which re-filter its raw fields; a file whose raw fields are marked unknown offers it
// alone, and the line under the selects says why.
// Each filter has a one-line description (FILTER_DESCRIPTIONS: the options' text and title, and the
// line under the selects), and a switch says in the messages that the gateway restarts the filter.

import { defaultWsUrl } from './connection.js';

const NONE = 'none';

/** What each filter is, for a user choosing one: [short, one line]. */
export const FILTER_DESCRIPTIONS = {
  vqf: ['VQF, most accurate',
    'VQF (Laidig & Seel): the most accurate here; learns the magnetic field while the board turns'],
  complementary: ['thesis filter, tuned',
    'the thesis\'s complementary filter made right: gravity and the magnetometer correct the gyro'],
  fusion: ['x-io Fusion',
    'x-io Fusion (revised Madgwick): ignores accelerations and magnetic disturbances; 3 s start-up'],
  gyro: ['gyro only, drifts', 'gyro integration only: nothing corrects it, so it drifts (for comparison)'],
};

function describe(name) {
  return FILTER_DESCRIPTIONS[name] ?? [name, name];
}

export class Controls {
  /**
   * @param {ParentNode} root
   * @param {import('./state.js').DashboardState} state
   * @param {import('./connection.js').Connection} connection
   * @param {import('./scene.js').Scene3D} view
   */
  constructor(root, state, connection, view) {
    this.state = state;
    this.connection = connection;
    const el = (id) => root.querySelector(`[data-testid="${id}"]`);
    this.filterSelect = el('filter-select');
    this.compareSelect = el('compare-select');
    this.version = -1;
    this.optionsKey = null;
    this.shownFilter = undefined; // the filter the last config named (undefined: none seen yet)
    this.shownCompare = undefined;
    // the current filter's one-liner, after the selects
    this.description = document.createElement('span');
    this.description.className = 'field filter-blurb operator-only';
    this.description.dataset.testid = 'filter-description';
    this.compareSelect.closest('label').after(this.description);

    el('reset-view').addEventListener('click', () => view.resetView());
    this.chartsToggle = el('charts-toggle');
    this._showCharts(!new URLSearchParams(window.location.search).has('fields'));
    this.chartsToggle.addEventListener('click', () => this.toggleCharts());
    el('tare').addEventListener('click', () => connection.send({ type: 'tare' }));
    el('untare').addEventListener('click', () => connection.send({ type: 'untare' }));
    el('share-rotate')?.addEventListener('click', () => connection.send({ type: 'rotate_viewer_token' }));
    this.filterSelect.addEventListener('change', () => this.setFilter(this.filterSelect.value));
    this.compareSelect.addEventListener('change', () => {
      const v = this.compareSelect.value;
      this.setCompare(v === NONE ? null : v);
    });
  }

  /** The dashboard asks the gateway for what its open panels show: charts hidden, the orientation
   * alone (`?fields=q`, a third of the bytes); shown, every field. The choice stays in the page URL. */
  toggleCharts() {
    const show = document.body.classList.contains('charts-hidden');
    this._showCharts(show);
    const url = new URL(window.location.href);
    if (show) url.searchParams.delete('fields');
    else url.searchParams.set('fields', 'q');
    window.history.replaceState(null, '', url);
    if (typeof this.connection.reopen === 'function') this.connection.reopen(defaultWsUrl());
  }

  _showCharts(show) {
    document.body.classList.toggle('charts-hidden', !show);
    this.chartsToggle.setAttribute('aria-pressed', String(show));
  }

  /** name '' (the first option): a replay's recorded orientation (set_filter null). */
  setFilter(name) {
    return this.connection.send({ type: 'set_filter', name: name === '' ? null : name });
  }

  /** name null: stop comparing. */
  setCompare(name) {
    return this.connection.send({ type: 'compare', name });
  }

  _fillOptions(select, names, withNone) {
    const opts = [];
    if (withNone) opts.push(new Option('none', NONE));
    for (const n of names) {
      const [short, line] = describe(n);
      // the name alone reads whole in a narrow select; the description is its hover title and its
      // accessible name (screen readers)
      const o = new Option(n, n);
      o.title = line;
      o.setAttribute('aria-label', short === n ? n : `${n}: ${short}`);
      opts.push(o);
    }
    select.replaceChildren(...opts);
  }

  /** A switch (by anyone) restarts that filter on the gateway: say so, and why the board may jump. */
  _noteSwitches(current, compare) {
    if (this.shownFilter !== undefined && current !== null && current !== this.shownFilter) {
      this.state.note('info', `filter ${current}: the gateway restarts the filter with it, so the board may jump `
        + 'while the new filter settles (it starts from the accelerometer\'s tilt)');
    }
    if (this.shownCompare !== undefined && compare !== null && compare !== this.shownCompare) {
      this.state.note('info', `comparing with ${compare}: it starts afresh; `
        + 'the difference shows once it has warmed up');
    }
    this.shownFilter = current;
    this.shownCompare = compare;
  }

  /** Frame loop: only does something when the config changed. */
  update() {
    const st = this.state;
    if (st.config.version === this.version) return;
    this.version = st.config.version;
    const names = st.config.filters.map((f) => f.name);
    const current = st.config.filter ? st.config.filter.name : null;
    if (current !== null && !names.includes(current)) names.unshift(current);
    const key = names.join('\n');
    if (key !== this.optionsKey) {
      this.optionsKey = key;
      this._fillOptions(this.filterSelect, names, false);
      this._fillOptions(this.compareSelect, names, true);
    }
    // before the first hello the config is empty: the first real one is no switch
    if (current !== null || st.config.filters.length) this._noteSwitches(current, st.config.compare ? st.config.compare.name : null);
    const recorded = st.config.recorded;
    this.description.textContent = current !== null ? describe(current)[1]
      : recorded === null ? ''
        : recorded.refilter === null ? 'the orientation recorded in the file; pick a filter to re-filter its raw sensor values'
          : `the orientation recorded in the file: ${recorded.refilter}`;
    this.description.title = this.description.textContent;
    this.filterSelect.title = this.description.textContent;
    const fused = current === null;
    // the first option: the source's own orientation (a fused stream; a replay's recorded one)
    const own = recorded !== null ? 'recorded orientation' : fused ? 'fused upstream' : null;
    let first = this.filterSelect.querySelector('option[value=""]');
    if (own === null) first?.remove();
    else {
      if (!first) this.filterSelect.prepend(first = new Option(own, ''));
      first.textContent = own;
    }
    this.filterSelect.value = fused ? '' : current;
    // a recording whose raw fields are marked unknown: its orientation is all there is to pick
    const onlyOwn = fused && (recorded === null || recorded.refilter !== null);
    for (const o of this.filterSelect.options) o.disabled = o.value !== '' && onlyOwn;
    this.compareSelect.value = st.config.compare && names.includes(st.config.compare.name) ? st.config.compare.name : NONE;
    // comparing a filter with itself is pointless: that option is off
    for (const o of this.compareSelect.options) o.disabled = o.value !== NONE && o.value === current;
    const off = fused || st.config.filters.length === 0; // an older gateway's hello lists none: no switching
    this.filterSelect.disabled = onlyOwn || st.config.filters.length === 0;
    this.compareSelect.disabled = off;
  }
}
