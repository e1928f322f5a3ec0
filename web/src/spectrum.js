// Welch power spectral density in the page (own radix-2 FFT): for the live spectrum (spectrum-page.js).
// One-sided density, unit^2/Hz: segments of `nperseg` samples, a Hann window, half overlap, each
// |X(f)|^2 * 2 / (fs * sum(w^2)) (DC and Nyquist not doubled), averaged over the segments; the mean
// of each segment is taken out first (as scipy.signal.welch's default detrend).

/** In-place iterative radix-2 FFT of (re, im), length a power of two. */
export function fft(re, im) {
  const n = re.length;
  for (let i = 1, j = 0; i < n; i++) { // bit-reversal permutation
    let bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) {
      [re[i], re[j]] = [re[j], re[i]];
      [im[i], im[j]] = [im[j], im[i]];
    }
  }
  for (let len = 2; len <= n; len <<= 1) {
    const ang = (-2 * Math.PI) / len;
    const wr = Math.cos(ang);
    const wi = Math.sin(ang);
    for (let i = 0; i < n; i += len) {
      let cr = 1;
      let ci = 0;
      for (let k = 0; k < len / 2; k++) {
        const a = i + k;
        const b = a + len / 2;
        const tr = re[b] * cr - im[b] * ci;
        const ti = re[b] * ci + im[b] * cr;
        re[b] = re[a] - tr;
        im[b] = im[a] - ti;
        re[a] += tr;
        im[a] += ti;
        const next = cr * wr - ci * wi;
        ci = cr * wi + ci * wr;
        cr = next;
      }
    }
  }
}

/** The largest power of two <= n/2 (so at least three half-overlapping segments), at least 16. */
export function segmentLength(n, most = 1024) {
  let m = 16;
  while (m * 2 <= Math.min(most, n / 2)) m *= 2;
  return m;
}

/** Welch PSD of `x` (array of numbers) at `fs` Hz: { f: Float64Array, psd: Float64Array } (one-sided). */
export function welch(x, fs, nperseg = segmentLength(x.length)) {
  const n = nperseg;
  const half = n / 2 + 1;
  const f = new Float64Array(half);
  const psd = new Float64Array(half);
  for (let k = 0; k < half; k++) f[k] = (k * fs) / n;
  if (x.length < n) return { f, psd };
  const w = new Float64Array(n);
  let s2 = 0;
  for (let i = 0; i < n; i++) {
    w[i] = 0.5 - 0.5 * Math.cos((2 * Math.PI * i) / n); // periodic Hann (as scipy's 'hann' window)
    s2 += w[i] * w[i];
  }
  const re = new Float64Array(n);
  const im = new Float64Array(n);
  let segments = 0;
  for (let start = 0; start + n <= x.length; start += n / 2) {
    let mean = 0;
    for (let i = 0; i < n; i++) mean += x[start + i];
    mean /= n;
    for (let i = 0; i < n; i++) {
      re[i] = (x[start + i] - mean) * w[i];
      im[i] = 0;
    }
    fft(re, im);
    for (let k = 0; k < half; k++) psd[k] += re[k] * re[k] + im[k] * im[k];
    segments += 1;
  }
  const scale = 1 / (fs * s2 * segments);
  for (let k = 0; k < half; k++) psd[k] *= scale * (k === 0 || k === half - 1 ? 1 : 2);
  return { f, psd };
}
