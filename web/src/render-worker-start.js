// Starts the 3D view's render worker (render-worker.js) as early as the page can: index.html's entry
// (dashboard-start.js) calls startRenderWorkerEarly() before main.js and its module graph have loaded,
// so the worker loads three.js, makes its WebGL context, builds the board and compiles its shaders
// (the long part under software WebGL) while the page is still loading; the worker then draws
// a first picture of the default view by itself, and this module puts it on the view's canvas at once
// (made here, a 'bitmaprenderer' one), whether or not main.js has loaded. Scene3D (scene.js) takes the
// worker and its canvas over with takeEarlyRenderWorker(), with the messages it sent meanwhile.
// dashboard-start.js loads main.js once that first picture is on screen (earlyFirstPicture()): the
// page's own three.js and model then do not compete with the worker for the CPU. No imports: it must
// load at once.

let early = null; // {worker, canvas, messages, errors, ...} until taken
let firstPicture = null; // resolves with the page time the early picture was on screen (null: none)

/** The page's 3D options from its URL: ?scale=0.25..1 (render resolution, else 'auto') and
 * ?render=page (draw in the page, not in a worker). */
export function viewOptionsFromUrl(search = window.location.search) {
  const params = new URLSearchParams(search);
  const scale = Number(params.get('scale'));
  const renderScale = Number.isFinite(scale) && scale > 0 ? Math.min(1, Math.max(0.25, scale)) : 'auto';
  return { renderScale, render: params.get('render') === 'page' ? 'page' : 'worker' };
}

/** Whether this browser can draw WebGL in a worker and hand the pictures to a canvas. */
export function canRenderInWorker() {
  return typeof Worker === 'function' && typeof OffscreenCanvas === 'function'
    && typeof OffscreenCanvas.prototype.transferToImageBitmap === 'function'
    && typeof ImageBitmapRenderingContext === 'function';
}

/** A new render worker, told to start at the container's size (its first picture: the default view). */
export function startRenderWorker(container, renderScale) {
  const worker = new Worker(new URL('./render-worker.js', import.meta.url), { type: 'module' });
  worker.postMessage({ type: 'init', width: Math.max(1, container.clientWidth), height: Math.max(1, container.clientHeight),
    devicePixelRatio: window.devicePixelRatio || 1, renderScale });
  return worker;
}

/** Starts the worker for `container` now, with the view's canvas, unless the page will draw in the
 * page; its messages are kept until Scene3D takes it, its first picture shown meanwhile. */
export function startRenderWorkerEarly(container) {
  const { renderScale, render } = viewOptionsFromUrl();
  if (early || !container || render !== 'worker' || !canRenderInWorker()) return;
  const canvas = document.createElement('canvas');
  canvas.setAttribute('data-testid', 'view3d');
  canvas.setAttribute('role', 'img');
  canvas.setAttribute('aria-label', '3D view'); // (Scene3D gives it its full name)
  container.appendChild(canvas);
  const bitmaps = canvas.getContext('bitmaprenderer');
  const worker = startRenderWorker(container, renderScale);
  let shown = () => {};
  firstPicture = new Promise((resolve) => { shown = resolve; });
  early = { worker, canvas, renderScale, messages: [], errors: [], startedMs: performance.now() };
  const held = early;
  worker.onmessage = (e) => {
    const m = e.data;
    if (m.type === 'picture' && !held.picture) { // on the canvas now; its frame done once the next has begun
      held.picture = { size: [m.bitmap.width, m.bitmap.height], shown: firstPicture };
      m.shownEarly = held.picture; // (for Scene3D: its bitmap is used up)
      bitmaps.transferFromImageBitmap(m.bitmap);
      requestAnimationFrame(() => requestAnimationFrame((t) => {
        const starting = container.querySelector('[data-testid="view3d-starting"]');
        if (starting) starting.hidden = true;
        shown(t);
      }));
    } else if (m.type === 'failed') shown(null);
    held.messages.push(e);
  };
  worker.onerror = (e) => { e.preventDefault(); held.errors.push(e); shown(null); };
}

/** Resolves once the early worker's first picture is on screen (with its page time), at once when no
 * early worker runs, and with null when it failed or took longer than `timeoutMs`. */
export function earlyFirstPicture(timeoutMs = 3000) {
  if (!firstPicture) return Promise.resolve(null);
  return Promise.race([firstPicture, new Promise((resolve) => { setTimeout(() => resolve(null), timeoutMs); })]);
}

/** The early worker if one was started with this render scale (once): {worker, canvas, messages,
 * errors, startedMs}, its first picture message (if it came) with `shownEarly`: {size, shown (a
 * Promise of the page time it was on screen)}; else null (an early worker with another render scale,
 * or any when `renderScale` is null, is stopped and its canvas removed). */
export function takeEarlyRenderWorker(renderScale) {
  const held = early;
  early = null;
  if (!held) return null;
  held.worker.onmessage = null;
  held.worker.onerror = null;
  if (held.renderScale === renderScale) return held;
  held.worker.terminate();
  held.canvas.remove();
  return null;
}
