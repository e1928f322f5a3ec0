// The dashboard's spectrum chart, its pure parts (spectrum-chart.js): the sample ring, the rate, the
// spectrum of the last seconds and the peak it names.
import { test } from 'node:test';
import assert from 'node:assert/strict';

import { SampleRing, peakOf, rateOf, spectrumOf } from '../src/spectrum-chart.js';

function noise(seed) {
  let s = seed;
  return () => { // a small LCG, then Box-Muller: deterministic white noise
    s = (s * 1664525 + 1013904223) % 4294967296;
    const u = (s + 1) / 4294967297;
    s = (s * 1664525 + 1013904223) % 4294967296;
    const v = (s + 1) / 4294967297;
    return Math.sqrt(-2 * Math.log(u)) * Math.cos(2 * Math.PI * v);
  };
}

test('a 37 Hz tone in white noise is the peak, within a bin; noise alone has none', () => {
  const ring = new SampleRing(4000);
  const quiet = new SampleRing(4000);
  const rand = noise(7);
  for (let i = 0; i < 2000; i++) {
    const t = i / 200;
    ring.push(t, rand(), 2 * Math.sin(2 * Math.PI * 37 * t) + 0.1 * rand(), rand());
    quiet.push(t, rand(), rand(), rand());
  }
  const s = spectrumOf(ring, 5);
  assert.ok(Math.abs(s.fs - 200) < 1e-6 && Math.abs(s.samples - 1000) <= 1);
  const total = s.f.map((_, k) => Math.hypot(s.density[0][k], s.density[1][k], s.density[2][k]));
  const peak = peakOf(s.f, total);
  assert.ok(Math.abs(peak.hz - 37) <= s.f[0], `peak at ${peak.hz} Hz, bins of ${s.f[0]} Hz`);
  const q = spectrumOf(quiet, 5, [1]);
  assert.equal(peakOf(q.f, q.density[0]), null);
});

test('the ring keeps the newest samples in order and starts again when time goes back', () => {
  const ring = new SampleRing(5);
  for (let i = 0; i < 8; i++) ring.push(i, i, 10 * i, 100 * i);
  const { t, axes } = ring.last(100);
  assert.deepEqual(Array.from(t), [3, 4, 5, 6, 7]);
  assert.deepEqual(Array.from(axes[2]), [300, 400, 500, 600, 700]);
  assert.deepEqual(Array.from(ring.last(2).t), [6, 7]);
  ring.push(1, 0, 0, 0);
  assert.equal(ring.count, 1);
  assert.ok(Number.isNaN(rateOf(new Float64Array([1]))));
  assert.equal(spectrumOf(ring, 5), null);
});
