// The page's Welch PSD (spectrum.js): white noise of a known variance has density sqrt(2 sigma^2 / fs)
// (one-sided), a sine shows as a peak at its frequency, the FFT matches a direct DFT.
import { test } from 'node:test';
import assert from 'node:assert/strict';

import { fft, segmentLength, welch } from '../src/spectrum.js';

function gaussian(seed) { // a small deterministic generator (xorshift + Box-Muller)
  let s = seed >>> 0;
  const u = () => { s ^= s << 13; s >>>= 0; s ^= s >> 17; s ^= s << 5; s >>>= 0; return (s + 0.5) / 4294967296; };
  return () => Math.sqrt(-2 * Math.log(u())) * Math.cos(2 * Math.PI * u());
}

test('the FFT equals a direct DFT', () => {
  const x = [1, 2, -1, 0.5, 3, -2, 0, 1];
  const re = Float64Array.from(x);
  const im = new Float64Array(8);
  fft(re, im);
  for (let k = 0; k < 8; k++) {
    let r = 0;
    let i = 0;
    for (let n = 0; n < 8; n++) {
      r += x[n] * Math.cos((-2 * Math.PI * k * n) / 8);
      i += x[n] * Math.sin((-2 * Math.PI * k * n) / 8);
    }
    assert.ok(Math.abs(re[k] - r) < 1e-9 && Math.abs(im[k] - i) < 1e-9);
  }
});

test('white noise reads its density and a 50 Hz sine is the peak', () => {
  const fs = 400;
  const sigma = 0.2;
  const g = gaussian(7);
  const x = Array.from({ length: 40000 }, (_, i) => sigma * g() + 0.5 * Math.sin(2 * Math.PI * 50 * (i / fs)));
  const { f, psd } = welch(x, fs, 1024);
  const peak = psd.indexOf(Math.max(...psd));
  assert.ok(Math.abs(f[peak] - 50) <= fs / 1024);
  const band = [...psd].filter((_, k) => f[k] > 100 && f[k] < 180);
  const level = Math.sqrt(band.reduce((a, b) => a + b, 0) / band.length);
  assert.ok(Math.abs(level / Math.sqrt((2 * sigma * sigma) / fs) - 1) < 0.05, `level ${level}`);
  assert.equal(segmentLength(40000), 1024);
  assert.equal(segmentLength(100), 32);
});
