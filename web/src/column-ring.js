// The charts' columnar ring buffer (uPlot reads its columns without a copy).

/**
 * Columnar ring buffer for uPlot: column 0 is time, the others are series. Every value is written
 * twice (at i and i + capacity), so the window in time order is always ONE contiguous subarray:
 * views() hands uPlot zero-copy Float64Array views, oldest first.
 */
export class ColumnRing {
  constructor(capacity, nColumns) {
    this.capacity = capacity;
    this.columns = Array.from({ length: nColumns }, () => new Float64Array(2 * capacity));
    this.head = 0; // next write position, in [0, capacity)
    this.count = 0;
    this.version = 0; // bumps on every change; charts redraw only when it moved
    this._views = new Array(nColumns);
  }

  clear() {
    this.head = 0;
    this.count = 0;
    this.version++;
  }

  /** Write one row; `row` is an array-like of nColumns numbers (NaN for "no value"). */
  push(row) {
    const i = this.head;
    const j = i + this.capacity;
    const cols = this.columns;
    for (let c = 0; c < cols.length; c++) {
      const v = row[c];
      cols[c][i] = v;
      cols[c][j] = v;
    }
    this.head = (i + 1) % this.capacity;
    if (this.count < this.capacity) this.count++;
    this.version++;
  }

  /** Zero-copy views of all columns, oldest first. The returned array is reused. */
  views() {
    const start = this.count < this.capacity ? 0 : this.head;
    const end = start + this.count;
    for (let c = 0; c < this.columns.length; c++) this._views[c] = this.columns[c].subarray(start, end);
    return this._views;
  }

  lastTime() {
    if (this.count === 0) return NaN;
    const i = (this.head + this.capacity - 1) % this.capacity;
    return this.columns[0][i];
  }
}
