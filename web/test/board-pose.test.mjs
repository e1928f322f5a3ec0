// The six poses of the accelerometer step drawn as the board turned that way (web/src/board-pose.js).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { posePolygons, POSE_FACES } from '../src/board-pose.js';

const centre = (polys, part) => {
  const pts = polys.filter((p) => p.part === part).flatMap((p) => p.points);
  return pts.length ? [pts.reduce((s, p) => s + p[0], 0) / pts.length, pts.reduce((s, p) => s + p[1], 0) / pts.length] : null;
};

test('each face is its own drawing, and the components side shows where it faces the viewer', () => {
  assert.deepEqual(POSE_FACES.sort(), ['+x', '+y', '+z', '-x', '-y', '-z']);
  const keys = new Set(POSE_FACES.map((f) => JSON.stringify(posePolygons(f).map((p) => p.points))));
  assert.equal(keys.size, 6);
  assert.ok(posePolygons('+z').some((p) => p.part === 'chip'), 'flat, components up: the chip is seen');
  assert.ok(!posePolygons('-z').some((p) => p.part === 'chip'), 'upside down: the chip is hidden');
  for (const f of ['+x', '-x', '+y', '-y']) assert.ok(posePolygons(f).some((p) => p.part === 'chip'), f);
});

test('+x up stands on its USB-jack end, -x up has the jack on top (screen y grows downwards)', () => {
  const up = posePolygons('+x'); const down = posePolygons('-x');
  assert.ok(centre(up, 'jack')[1] > centre(up, 'board')[1] + 0.5);
  assert.ok(centre(down, 'jack')[1] < centre(down, 'board')[1] - 0.5);
  // standing on an end, the board is taller than wide on the screen; on an edge or flat, wider than tall,
  // and on an edge taller than flat
  const extent = (f) => { const pts = posePolygons(f).filter((p) => p.part === 'board').flatMap((p) => p.points);
    const xs = pts.map((p) => p[0]); const ys = pts.map((p) => p[1]);
    return [Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys)]; };
  for (const f of ['+x', '-x']) assert.ok(extent(f)[1] > extent(f)[0], f);
  for (const f of ['+y', '-y', '+z', '-z']) assert.ok(extent(f)[0] > extent(f)[1], f);
  for (const f of ['+y', '-y']) assert.ok(extent(f)[1] > 1.3 * extent('+z')[1], f);
});
