// "your object": a model file (glTF / GLB, STL, OBJ) picked here or dropped on the 3D view becomes the
// board (custom-object.js, drawn in the page's model and the render worker alike), turned by "this way
// is forward" / "this way is up" (the file's own axes); kept in the browser for the next visit
// (model-file.js). "the board" goes back to the UNO. A file that is no such model says why in one line.

import { MODEL_AXES, validOrientation } from './custom-object.js';
import { defaultOrientation, formatOf, keepModel, keptModel, MODEL_EXTENSIONS, readModelFile } from './model-file.js';
import { PanelFocus } from './panel-focus.js';

// a touch screen (no mouse): there is no file to drag onto the view, so the words offer the picker alone
const COARSE_POINTER = typeof matchMedia === 'function' && matchMedia('(pointer: coarse)').matches;

export class ObjectPanel {
  /** @param {HTMLElement} viewBox  the 3D view's box (#view3d: drop target, holds the panel); view: Scene3D */
  constructor(viewBox, view) {
    this.view = view;
    this.current = null; // {name, bytes, forward, up, parts}
    this.toggle = viewBox.querySelector('[data-testid="object-toggle"]');
    this.panel = viewBox.querySelector('[data-testid="object-panel"]');
    this.file = this.panel.querySelector('[data-testid="object-file"]');
    this.forward = this.panel.querySelector('[data-testid="object-forward"]');
    this.up = this.panel.querySelector('[data-testid="object-up"]');
    this.reset = this.panel.querySelector('[data-testid="object-board"]');
    this.status = this.panel.querySelector('[data-testid="object-status"]');
    this.file.accept = MODEL_EXTENSIONS.join(',');
    for (const select of [this.forward, this.up]) {
      for (const a of MODEL_AXES) select.add(new Option(a, a));
    }
    this.focus = new PanelFocus(this.panel, () => this.open(false));
    this.toggle.addEventListener('click', () => this.open(this.panel.hidden));
    this.panel.querySelector('[data-testid="object-close"]').addEventListener('click', () => this.open(false));
    this.file.addEventListener('change', () => {
      const f = this.file.files[0];
      if (f) this.load(f);
      this.file.value = '';
    });
    const turn = () => this.turn(this.forward.value, this.up.value);
    this.forward.addEventListener('change', turn);
    this.up.addEventListener('change', turn);
    this.reset.addEventListener('click', () => this.useBoard());
    viewBox.addEventListener('dragover', (e) => {
      if ([...(e.dataTransfer?.types || [])].includes('Files')) {
        e.preventDefault();
        e.dataTransfer.dropEffect = 'copy';
      }
    });
    viewBox.addEventListener('drop', (e) => {
      const f = e.dataTransfer?.files?.[0];
      if (!f) return;
      e.preventDefault();
      this.load(f);
    });
    this._show();
    this.restored = this._restore(); // (a Promise: tests wait on it)
  }

  open(open = true) {
    this.panel.hidden = !open;
    this.toggle.setAttribute('aria-expanded', String(open));
    if (open) this.focus.opened();
    else this.focus.closed();
  }

  /** Reads `file` (a File) and shows it in place of the board, in its format's usual orientation. */
  async load(file) {
    try {
      const bytes = await file.arrayBuffer();
      const { forward, up } = defaultOrientation(formatOf(file.name));
      await this._use({ name: file.name, bytes, forward, up }, true);
    } catch (err) {
      this._show(err.message);
    }
  }

  turn(forward, up) {
    if (!this.current) return;
    if (!validOrientation(forward, up)) {
      this._show(`forward and up must be two different axes (${forward}, ${up})`);
      return;
    }
    this.current = { ...this.current, forward, up };
    this.view.setObject(this.current.parts, { forward, up });
    keepModel(this._record()).catch(() => {});
    this._show();
  }

  useBoard() {
    this.current = null;
    this.view.setObject(null);
    keepModel(null).catch(() => {});
    this._show();
  }

  /** {name, format, triangles, forward, up} of the object shown, or null (the board). */
  describe() {
    const c = this.current;
    return c ? { name: c.name, format: c.parts.format, triangles: c.parts.triangles, forward: c.forward, up: c.up } : null;
  }

  async _use(record, keep) {
    const parts = await readModelFile(record.name, record.bytes);
    this.current = { ...record, parts };
    this.view.setObject(parts, { forward: record.forward, up: record.up });
    if (keep) await keepModel(this._record()).catch(() => {}); // (a browser without storage: shown, not kept)
    this._show();
  }

  _record() {
    const { name, bytes, forward, up } = this.current;
    return { name, bytes, forward, up };
  }

  async _restore() {
    let record;
    try {
      record = await keptModel();
    } catch {
      return; // no storage here: nothing kept
    }
    if (!record || typeof record.name !== 'string' || !(record.bytes instanceof ArrayBuffer)
        || !validOrientation(record.forward, record.up)) return;
    try {
      await this._use(record, false);
    } catch (err) {
      this._show(`the kept object could not be shown: ${err.message}`);
    }
  }

  _show(error = null) {
    const c = this.current;
    this.forward.disabled = this.up.disabled = this.reset.disabled = !c;
    if (c) {
      this.forward.value = c.forward;
      this.up.value = c.up;
    }
    this.status.dataset.error = error ? 'true' : 'false';
    this.status.textContent = error
      ?? (c ? `showing ${c.name} (${c.parts.triangles} triangles)` : `the board; ${COARSE_POINTER ? 'pick' : 'pick or drop'} a ${MODEL_EXTENSIONS.join(' ')} file`);
    this.toggle.textContent = c ? 'object ✓' : 'object';
  }
}
