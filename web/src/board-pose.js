// A small drawing of the board in one of the six poses of the accelerometer step ("+x up" ...): an
// SVG of the board (its components side with a chip, the USB jack at its -x end, as the gateway's
// hints say: "+x up" stands it on its USB-jack end) turned so that axis points up, seen from a fixed
// camera above and in front, with an arrow for "up". Plain SVG polygons: no WebGL context per face.

const SVG_NS = 'http://www.w3.org/2000/svg';

// The board's axes in the world (x right, y away from the viewer, z up) for each face up; standing
// on an end or an edge, its components side faces the viewer.
const POSES = {
  '+z': [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
  '-z': [[1, 0, 0], [0, -1, 0], [0, 0, -1]],
  '+x': [[0, 0, 1], [-1, 0, 0], [0, -1, 0]],
  '-x': [[0, 0, -1], [1, 0, 0], [0, -1, 0]],
  '+y': [[1, 0, 0], [0, 0, 1], [0, -1, 0]],
  '-y': [[-1, 0, 0], [0, 0, -1], [0, -1, 0]],
};

// Boxes in the board frame: [min, max, colour, part]
const BOXES = [
  [[-1, -0.62, -0.07], [1, 0.62, 0.07], '#3f8f4f', 'board'],
  [[-0.28, -0.28, 0.07], [0.28, 0.28, 0.16], '#26282b', 'chip'], // on the components side
  [[-1.12, -0.22, 0.07], [-0.72, 0.22, 0.3], '#b4bac1', 'jack'], // the USB jack, at the -x end
];
const SIDES = [ // corners (bits: x y z from min 0 / max 1) and the outward normal, per box face
  [[0, 2, 6, 4], [-1, 0, 0]], [[1, 5, 7, 3], [1, 0, 0]],
  [[0, 4, 5, 1], [0, -1, 0]], [[2, 3, 7, 6], [0, 1, 0]],
  [[0, 1, 3, 2], [0, 0, -1]], [[4, 6, 7, 5], [0, 0, 1]],
];
const YAW = (-28 * Math.PI) / 180;
const PITCH = (24 * Math.PI) / 180;
const LIGHT = [-0.35, -0.55, 0.75]; // (world, towards the light)

function toWorld(pose, p) {
  const [ex, ey, ez] = pose;
  return [0, 1, 2].map((i) => p[0] * ex[i] + p[1] * ey[i] + p[2] * ez[i]);
}

/** World -> [screen x, screen y (down), depth (larger: farther)]. */
function project(w) {
  const x1 = w[0] * Math.cos(YAW) - w[1] * Math.sin(YAW);
  const y1 = w[0] * Math.sin(YAW) + w[1] * Math.cos(YAW);
  const y2 = y1 * Math.cos(PITCH) - w[2] * Math.sin(PITCH);
  const z2 = y1 * Math.sin(PITCH) + w[2] * Math.cos(PITCH);
  return [x1, -z2, y2];
}

function shade(hex, k) {
  const n = parseInt(hex.slice(1), 16);
  const c = [n >> 16, (n >> 8) & 255, n & 255].map((v) => Math.round(Math.min(255, v * k)));
  return `rgb(${c.join(',')})`;
}

/** The visible polygons of the board in pose `face`, farthest first: [{points: [[x, y]...], fill, depth, part}]. */
export function posePolygons(face) {
  const pose = POSES[face];
  if (!pose) throw new Error(`no such face: ${face}`);
  const polys = [];
  const up = project(toWorld(pose, [0, 0, 1])); // the components side faces the camera if up[2] < 0
  for (const [lo, hi, colour, part] of BOXES) {
    if (part === 'chip' && up[2] >= 0) continue; // (behind the board, which is larger than it)
    const corners = [];
    for (let b = 0; b < 8; b++) corners.push([b & 4 ? hi[0] : lo[0], b & 2 ? hi[1] : lo[1], b & 1 ? hi[2] : lo[2]]);
    for (const [idx, normal] of SIDES) {
      const n = project(toWorld(pose, normal)).map((v, i) => v - project([0, 0, 0])[i]);
      if (n[2] >= -1e-9) continue; // faces away from the camera
      const nw = toWorld(pose, normal);
      const lit = Math.max(0, nw[0] * LIGHT[0] + nw[1] * LIGHT[1] + nw[2] * LIGHT[2]);
      const pts = idx.map((i) => project(toWorld(pose, corners[i])));
      const depth = pts.reduce((s, p) => s + p[2], 0) / pts.length;
      polys.push({ points: pts.map((p) => [p[0], p[1]]), fill: shade(colour, 0.55 + 0.5 * lit), depth, part });
    }
  }
  return polys.sort((a, b) => b.depth - a.depth);
}

const VIEW = (() => { // one viewBox for all six, so they are drawn to one scale
  let x0 = Infinity; let y0 = Infinity; let x1 = -Infinity; let y1 = -Infinity;
  for (const face of Object.keys(POSES)) {
    for (const { points } of posePolygons(face)) {
      for (const [x, y] of points) { x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y); }
    }
  }
  const arrow = 0.45; // room on the right for the up arrow
  return [x0 - 0.08, y0 - 0.08, x1 - x0 + 0.16 + arrow, y1 - y0 + 0.16];
})();

/** An <svg> of the board in pose `face` (role img, named by `label`), with an arrow pointing up. */
export function poseSvg(face, label) {
  const svg = document.createElementNS(SVG_NS, 'svg');
  svg.setAttribute('viewBox', VIEW.map((v) => v.toFixed(3)).join(' '));
  svg.setAttribute('role', 'img');
  svg.setAttribute('aria-label', label);
  svg.classList.add('pose');
  const title = document.createElementNS(SVG_NS, 'title');
  title.textContent = label;
  svg.append(title);
  for (const { points, fill } of posePolygons(face)) {
    const p = document.createElementNS(SVG_NS, 'polygon');
    p.setAttribute('points', points.map(([x, y]) => `${x.toFixed(3)},${y.toFixed(3)}`).join(' '));
    p.setAttribute('fill', fill);
    p.setAttribute('stroke', 'rgba(0,0,0,0.35)');
    p.setAttribute('stroke-width', '0.02');
    p.setAttribute('stroke-linejoin', 'round');
    svg.append(p);
  }
  const ax = VIEW[0] + VIEW[2] - 0.2;
  const top = VIEW[1] + 0.12;
  const bottom = VIEW[1] + VIEW[3] - 0.12;
  const arrow = document.createElementNS(SVG_NS, 'path');
  arrow.setAttribute('d', `M${ax} ${bottom} L${ax} ${top + 0.2} M${ax - 0.12} ${top + 0.24} L${ax} ${top} L${ax + 0.12} ${top + 0.24}`);
  arrow.setAttribute('class', 'pose-up');
  arrow.setAttribute('fill', 'none');
  arrow.setAttribute('stroke', 'currentColor');
  arrow.setAttribute('stroke-width', '0.07');
  arrow.setAttribute('stroke-linecap', 'round');
  svg.append(arrow);
  return svg;
}

export const POSE_FACES = Object.keys(POSES);
