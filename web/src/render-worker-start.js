// Starts the 3D view's render worker (render-worker.js) as early as the page can: index.html calls
// startRenderWorkerEarly() from a small module of its own, before main.js and its module graph have
// loaded, so the worker loads three.js, makes its WebGL context, builds the board and compiles its
// shaders (the long part under software WebGL) while the page is still loading; the worker then draws
// a first picture of the default view by itself. Scene3D (scene.js) takes the worker over with
// takeEarlyRenderWorker(), with the messages it sent meanwhile. No imports: it must load at once.

let early = null; // {worker, messages, errors} until taken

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

/** Starts the worker for `container` now, unless the page will draw in the page; its messages are kept
 * until Scene3D takes it. */
export function startRenderWorkerEarly(container) {
  const { renderScale, render } = viewOptionsFromUrl();
  if (early || !container || render !== 'worker' || !canRenderInWorker()) return;
  const worker = startRenderWorker(container, renderScale);
  early = { worker, renderScale, messages: [], errors: [], startedMs: performance.now() };
  worker.onmessage = (e) => early.messages.push(e);
  worker.onerror = (e) => { e.preventDefault(); early.errors.push(e); };
}

/** The early worker if one was started with this render scale (once): {worker, messages, errors,
 * startedMs}; else null. */
export function takeEarlyRenderWorker(renderScale) {
  const taken = early && early.renderScale === renderScale ? early : null;
  if (taken) {
    taken.worker.onmessage = null;
    taken.worker.onerror = null;
  }
  early = null;
  return taken;
}
