// Filter health chips (data-testid="health"): mode (9D / 6D), "accel rejected" and "mag disturbed"
// (warn colour), "at rest", and the gyro bias in deg/s. Only the chips that apply are in the element,
// separated by " · ", so its text reads e.g. "9D · at rest · bias 0.25 -0.73 2.40 °/s".
// update() runs per frame but touches the DOM only when the state's healthVersion moved.

function fmt2(v) {
  if (!Number.isFinite(v)) return '—';
  const s = v.toFixed(2);
  return s === '-0.00' ? '0.00' : s;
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
    const chip = (cls, text) => {
      const s = document.createElement('span');
      s.className = `chip ${cls}`;
      s.textContent = text;
      return s;
    };
    this.chips = {
      mode: chip('chip-mode', ''),
      accel: chip('chip-warn', 'accel rejected'),
      mag: chip('chip-warn', 'mag disturbed'),
      rest: chip('chip-ok', 'at rest'),
      bias: chip('chip-bias', ''),
    };
    this.seps = Array.from({ length: 4 }, () => {
      const s = document.createElement('span');
      s.className = 'chip-sep';
      s.textContent = ' · ';
      return s;
    });
  }

  update() {
    const st = this.state;
    if (st.healthVersion === this.version) return;
    this.version = st.healthVersion;
    const c = this.chips;
    const shown = [];
    if (st.hasHealth && st.healthMode) {
      c.mode.textContent = st.healthMode;
      shown.push(c.mode);
    }
    if (st.hasHealth && st.accelRejected) shown.push(c.accel);
    if (st.hasHealth && st.magDisturbed) shown.push(c.mag);
    if (st.hasHealth && st.atRest) shown.push(c.rest);
    const b = st.gyroBiasDps;
    if (Number.isFinite(b[0]) || Number.isFinite(b[1]) || Number.isFinite(b[2])) {
      c.bias.textContent = `bias ${fmt2(b[0])} ${fmt2(b[1])} ${fmt2(b[2])} °/s`;
      shown.push(c.bias);
    }
    const text = shown.length ? shown.map((s) => s.textContent).join(' · ') : '—';
    if (text === this.text) return;
    this.text = text;
    if (!shown.length) {
      this.el.replaceChildren('—');
      return;
    }
    const nodes = [];
    shown.forEach((s, i) => {
      if (i) nodes.push(this.seps[i - 1]);
      nodes.push(s);
    });
    this.el.replaceChildren(...nodes);
    this.el.dataset.accelRejected = String(st.accelRejected);
    this.el.dataset.magDisturbed = String(st.magDisturbed);
  }
}
