// Filter health chips (data-testid="health"), in words a user acts on, from the filter's own flags
// (the sample's `health`, see gateway/filters/base.py FilterStatus) and the gateway's reading of the
// accelerometer (`pushed`, gateway/accel_norm.py), then the comparison filter's (`health2`) after
// "vs NAME:". Only the chips that change what the user should believe are shown, separated by " · ",
// e.g. "compass heading · at rest · gyro bias 1.19 -1.95 0.87 °/s". Each chip's title says more.
// - heading: "compass heading" (9D: the magnetometer corrects the heading), "compass heading, not yet
//   trusted" (the filter has no reference field yet: VQF learns one only while the board turns, and
//   meanwhile corrects at reduced weight; a magnetometer calibration or the simulator gives it one, so
//   this shows only where neither could), "magnetic disturbance: heading from gyro", "no compass:
//   heading drifts slowly" (6D), "gyro only: drifts";
// - "pushed: accel ≠ g" / "pushed: tilt from gyro" (the filter also set the reading aside): held
//   HOLD_S of sensor time after the last sample that had it, a 20 ms push would otherwise show for one
//   frame; "at rest"; "starting up";
// - the gyro bias the filter removes, in °/s (the unit of every angular rate a person reads here).
// No chip asks for what the user cannot do (a simulator cannot be turned): the titles explain instead.
// update() runs per frame but touches the DOM only when the shown text changed.

const HOLD_S = 1.0; // a push stays shown this long (sensor time) after the last flagged sample

const TITLES = {
  ok: '9D: gyro, accelerometer and magnetometer fused; the magnetometer corrects the heading',
  settling: 'The filter corrects the heading by the magnetometer at reduced weight: it has no reference field yet. '
    + 'VQF takes one once the field stayed the same while the board turned (about 5 s faster than 20 °/s); '
    + 'a magnetometer calibration (its field strength and dip) gives it one at once.',
  disturbed: 'The field differs from the reference in strength or dip (iron, a magnet or a motor nearby): '
    + 'the gyro holds the heading until the field agrees again',
  none: '6D: gyro and accelerometer only (no recent magnetometer reading): the heading drifts slowly',
  gyro: 'the gyro alone: tilt and heading drift',
  startup: 'the filter\'s first seconds: its estimate is still converging',
  pushed: 'the accelerometer reads more (or less) than gravity: the board is being pushed, so the tilt it '
    + 'gives is off while this lasts',
  rejected: 'the accelerometer reads more than gravity (a push): the filter set it aside and holds the tilt by the gyro',
  rest: 'the board is still: the filter refines its gyro bias estimate',
  bias: 'the gyro offset the filter estimated and removes from every reading',
};

/** A chip's short name, for a health row too narrow for the whole texts (style.css container query). */
export const SHORT = Object.freeze({
  'gyro only: drifts': 'gyro only',
  'compass heading': 'compass',
  'compass heading, not yet trusted': 'compass settling',
  'magnetic disturbance: heading from gyro': 'mag. disturbance',
  'no compass: heading drifts slowly': 'no compass',
  'starting up': 'starting up',
  'pushed: tilt from gyro': 'pushed',
  'pushed: accel ≠ g': 'pushed',
  'at rest': 'at rest',
});

function fmtBias(v) {
  if (!Number.isFinite(v)) return '—';
  const s = v.toFixed(2);
  return s === '-0.00' ? '0.00' : s;
}

function fmtBias1(v) {
  if (!Number.isFinite(v)) return '—';
  const s = v.toFixed(1);
  return s === '-0.0' ? '0.0' : s;
}

/** The chips for one filter's health (readFilterHealth in state.js), as [{cls, text, title}].
 * pushed: the accelerometer was off g recently (the gateway's reading, held); rejected: and this
 * filter set such a reading aside recently. */
export function healthChips(h, rejectedRecently, pushedRecently = false) {
  const chips = [];
  if (!h) return chips;
  // each chip's short name (SHORT) is what a narrow health row shows, whole; its text stays in its title
  const add = (cls, text, title) => chips.push({ cls, text, title, short: SHORT[text] });
  if (h.mode === 'gyro') add('chip-mode', 'gyro only: drifts', TITLES.gyro);
  else if (h.heading === 'ok') add('chip-mode', 'compass heading', TITLES.ok);
  else if (h.heading === 'settling' || (h.heading === 'disturbed' && h.warmingUp)) {
    // during the start-up its own start-up explains it (the tilt, so the field's dip, still settles)
    if (h.warmingUp) add('chip-mode', 'compass heading', TITLES.ok);
    else add('chip-info', 'compass heading, not yet trusted', TITLES.settling);
  } else if (h.heading === 'disturbed') add('chip-warn', 'magnetic disturbance: heading from gyro', TITLES.disturbed);
  else if (h.heading === 'none') add('chip-mode', 'no compass: heading drifts slowly', TITLES.none);
  if (h.warmingUp) add('chip-info', 'starting up', TITLES.startup);
  if (rejectedRecently) add('chip-warn', 'pushed: tilt from gyro', TITLES.rejected);
  else if (pushedRecently) add('chip-warn', 'pushed: accel ≠ g', TITLES.pushed);
  if (h.atRest === true) add('chip-ok', 'at rest', TITLES.rest);
  return chips;
}

export class Health {
  /**
   * @param {HTMLElement} el  the data-testid="health" element
   * @param {import('./state.js').DashboardState} state
   */
  constructor(el, state) {
    this.el = el;
    this.state = state;
    this.version = -1;
    this.text = null;
    this.rejectedInPush = false;
    this.el.setAttribute('role', 'note');
    // the row's width changes (a resize, the readouts beside it): fit the chips again
    this.width = -1;
    new ResizeObserver(() => {
      if (this.el.clientWidth !== this.width) this.fit();
    }).observe(this.el.parentElement ?? this.el);
  }

  /** The chips as whole as the row allows: their texts, else their short names, else those with the
   * bias and the comparison folded into titles ('vs NAME …', at the tightest 'vs …'; data-fit; style.css). A layout read per try, only when
   * the text or the row's width changed. */
  fit() {
    const el = this.el;
    // (the chips shrink before the row overflows: a chip cut is one whose text is wider than its box)
    const cut = () => el.scrollWidth > el.clientWidth + 1
      || [...el.children].some((c) => c.classList.contains('chip') && c.scrollWidth > c.clientWidth + 1);
    for (const level of ['whole', 'short', 'fold', 'tight']) {
      el.dataset.fit = level;
      if (!cut()) break;
    }
    this.width = el.clientWidth;
  }

  /** Chips of the main filter, then "vs NAME:" and the comparison filter's. */
  _chips() {
    const st = this.state;
    const chips = [];
    if (st.health.has) {
      const main = {
        mode: st.health.mode, heading: st.health.heading, atRest: st.health.atRest, warmingUp: st.health.warmingUp,
      };
      const rejected = st.health.accelRejected === true || st.t - st.health.accelRejectedAtT <= HOLD_S;
      const pushed = rejected || st.t - st.health.pushedAtT <= HOLD_S;
      // one push, one wording: "tilt from gyro" from the moment the filter set a reading aside until it ends
      this.rejectedInPush = pushed && (rejected || this.rejectedInPush);
      chips.push(...healthChips(main, this.rejectedInPush, pushed));
    }
    const b = st.health.gyroBiasDps; // deg/s
    if (Number.isFinite(b[0]) || Number.isFinite(b[1]) || Number.isFinite(b[2])) {
      chips.push({ cls: 'chip-bias', text: `gyro bias ${fmtBias(b[0])} ${fmtBias(b[1])} ${fmtBias(b[2])} °/s`,
        title: TITLES.bias, short: `bias ${fmtBias1(b[0])} ${fmtBias1(b[1])} ${fmtBias1(b[2])}` });
    }
    const c = st.health.compare;
    if (st.config.compare !== null && c) {
      chips.push({ cls: 'chip-cmp', text: `vs ${st.config.compare.name}:`, short: `vs ${st.config.compare.name}:`, cmp: true });
      const recent = c.accelRejected === true || st.t - st.health.compareAccelRejectedAtT <= HOLD_S;
      // (a push is the sample's, not a filter's: shown once, with the main filter)
      for (const chip of healthChips(c, recent)) chips.push({ ...chip, cmp: true });
    }
    return chips;
  }

  update() {
    const st = this.state;
    const chips = st.stale ? [] : this._chips(); // the gateway out of reach: no stale chips
    // separators: " · " between chips, " | " before the comparison's "vs NAME:", " " after it
    const seps = chips.map((c, i) => (i === 0 ? '' : c.cmp && !chips[i - 1].cmp ? ' | '
      : chips[i - 1].text.startsWith('vs ') && chips[i - 1].cmp ? ' ' : ' · '));
    const text = chips.length ? chips.map((c, i) => seps[i] + c.text).join('') : '—';
    if (text === this.text) return;
    this.text = text;
    this.version = st.health.version;
    if (!chips.length) {
      this.el.replaceChildren('—');
      this.el.removeAttribute('aria-label');
      this.el.dataset.fit = 'whole';
      return;
    }
    const nodes = [];
    const compared = chips.filter((c) => c.cmp && !c.text.startsWith('vs ')).map((c) => c.text);
    chips.forEach((c, i) => {
      // folded away where even the short names do not fit (fit()): the bias, the comparison's chips
      const folds = c.cls === 'chip-bias' || (c.cmp && !c.text.startsWith('vs '));
      if (i) {
        const sep = document.createElement('span');
        sep.className = 'chip-sep';
        sep.textContent = seps[i];
        if (folds) sep.dataset.fold = 'hide';
        nodes.push(sep);
      }
      const s = document.createElement('span');
      s.className = `chip ${c.cls}`;
      if (folds) s.dataset.fold = 'hide';
      if (c.cmp && c.text.startsWith('vs ') && compared.length) {
        s.dataset.folded = `${c.text.replace(/:$/, '')} …`;
        s.dataset.tight = 'vs …';
        s.title = `${c.text} ${compared.join(' · ')}`;
      }
      if (c.cmp) s.dataset.compare = 'true';
      // the title: the whole text, then what it means (a short name may be all the row shows)
      if (!s.title) s.title = c.title ? `${c.text}: ${c.title}` : c.text;
      if (c.short) s.dataset.short = c.short;
      s.textContent = c.text;
      nodes.push(s);
    });
    this.el.replaceChildren(...nodes);
    this.el.title = text; // whole, where the row cuts a long one
    this.el.setAttribute('aria-label', `health: ${text}`);
    this.fit();
    this.el.dataset.accelRejected = String(text.includes('pushed: tilt from gyro'));
    this.el.dataset.pushed = String(text.includes('pushed'));
    this.el.dataset.magDisturbed = String(st.health.magDisturbed);
  }
}
