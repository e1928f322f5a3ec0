// The dashboard page's entry (index.html): the 3D view's render worker first (render-worker-start.js:
// it loads three.js, builds the board and shows its first picture by itself), then the rest of the
// page (main.js) once that picture is on screen. The page's own module graph (three.js again, its copy
// of the board, the charts) would otherwise load and run while the worker does, and with software
// WebGL on two cores they take the worker's CPU: the first picture came later. If the worker cannot
// run or fails, the page loads at once and draws the view itself; if it is slow, after
// FIRST_PICTURE_WAIT_MS (on a loaded two-core machine the first picture can take 5 s, and loading the
// page beside it made it later still: the cap is for a worker that never answers).

import { earlyFirstPicture, startRenderWorkerEarly } from './render-worker-start.js';

const FIRST_PICTURE_WAIT_MS = 6000;

startRenderWorkerEarly(document.getElementById('view3d'));
await earlyFirstPicture(FIRST_PICTURE_WAIT_MS);
await import('./main.js');
