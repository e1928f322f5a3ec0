"""Overlapping Allan deviation and the IEEE Std 952 noise terms, on numpy arrays.

`overlapping_adev(x, rate_hz)`: for averaging times tau = m / rate_hz (m log-spaced, 8 per decade,
up to a ninth of the record: at least 9 clusters), from the integrated signal theta = cumsum(x) / rate:

    AVAR(tau) = sum_k (theta[k + 2m] - 2 theta[k + m] + theta[k])^2 / (2 tau^2 (N - 2m))

all axes at once (columns). The confidence of each point comes from its number of clusters
K = N / m: the Allan deviation's relative error is about 1 / sqrt(2 (K - 1)) (IEEE Std 952, Annex C).

`fit_terms(tau, avar, clusters)`: the three slope lines of a still sensor's Allan variance,
fitted together (non-negative weighted least squares, each point weighted by its relative error):

    AVAR(tau) = N^2 / tau + (0.664 B)^2 + K^2 tau / 3

N: white noise (angle / velocity random walk; the -1/2 line read at tau = 1 s), B: bias
instability (the flat line is 0.664 B = B sqrt(2 ln 2 / pi)), K: rate (acceleration) random walk (the
+1/2 line read at tau = 3 s). Fitted together, each term is freed from the others' share of the
curve, which a read-off at one tau is not (at 1 s the plateau still adds to the white noise).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

BIAS_FACTOR = math.sqrt(2.0 * math.log(2.0) / math.pi)  # 0.664: the flicker plateau over B
POINTS_PER_DECADE = 8
MIN_CLUSTERS = 9  # the longest tau keeps this many clusters (a relative error of about 25 %)
FIT_MIN_SAMPLES = 10  # the fit starts at 10 samples (below, the sensor's own filter and hold show)


@dataclass(frozen=True)
class AllanCurve:
    tau_s: np.ndarray  # (T,)
    adev: np.ndarray  # (T, axes)
    clusters: np.ndarray  # (T,) N / m

    @property
    def rel_error(self) -> np.ndarray:
        """About one standard deviation of each ADEV point, relative (T,)."""
        return relative_error(self.clusters)


def relative_error(clusters) -> np.ndarray:
    k = np.maximum(np.asarray(clusters, dtype=float), 2.0)
    return 1.0 / np.sqrt(2.0 * (k - 1.0))


def clusters_for(rel_error: float) -> float:
    """The clusters a point needs for a relative error of `rel_error` (inverse of relative_error)."""
    return 1.0 + 1.0 / (2.0 * rel_error * rel_error)


def averaging_factors(n: int, per_decade: int = POINTS_PER_DECADE, min_clusters: int = MIN_CLUSTERS) -> np.ndarray:
    top = n // min_clusters
    if top < 1:
        return np.zeros(0, dtype=np.int64)
    m = np.unique(np.round(np.logspace(0, math.log10(top), max(2, int(math.log10(top) * per_decade) + 1))))
    return m[(m >= 1) & (m <= top)].astype(np.int64)


def overlapping_adev(x: np.ndarray, rate_hz: float) -> AllanCurve:
    """x: (N,) or (N, axes) samples at rate_hz (finite); the overlapping Allan deviation per axis."""
    x = np.asarray(x, dtype=float)
    if x.ndim == 1:
        x = x[:, None]
    n = x.shape[0]
    ms = averaging_factors(n)
    # the integral of the signal less its mean (the mean cancels in the second difference; without
    # it, theta grows with the bias and its rounding would swamp the small differences at long tau)
    theta = np.zeros((x.shape[1], n + 1))  # one contiguous row per axis
    np.cumsum(((x - x.mean(axis=0)) / rate_hz).T, axis=1, out=theta[:, 1:])
    buf = np.empty_like(theta)
    adev = np.empty((len(ms), x.shape[1]))
    for i, m in enumerate(ms):
        m = int(m)
        length = n + 1 - 2 * m
        d = buf[:, :length]
        np.add(theta[:, 2 * m:], theta[:, :length], out=d)  # theta[k + 2m] - 2 theta[k + m] + theta[k]
        np.subtract(d, theta[:, m:m + length], out=d)
        np.subtract(d, theta[:, m:m + length], out=d)
        tau = m / rate_hz
        adev[i] = np.sqrt(np.einsum("ij,ij->i", d, d) / (2.0 * tau * tau * length))
    return AllanCurve(tau_s=ms / rate_hz, adev=adev, clusters=n / ms.astype(float))


@dataclass(frozen=True)
class NoiseTerms:
    white: float  # N, unit/sqrt(Hz) (= unit sqrt(s)... per sqrt(s) of the integrated quantity)
    bias_instability: float  # B, unit
    random_walk: float  # K, unit/sqrt(s)

    def adev(self, tau_s) -> np.ndarray:
        tau = np.asarray(tau_s, dtype=float)
        return np.sqrt(self.white ** 2 / tau + (BIAS_FACTOR * self.bias_instability) ** 2 +
                       self.random_walk ** 2 * tau / 3.0)

    @property
    def tau_of_minimum_s(self) -> float | None:
        """Where the fitted curve is lowest (None without a random walk: it keeps falling)."""
        if self.random_walk <= 0 or self.white <= 0:
            return None
        return math.sqrt(3.0) * self.white / self.random_walk


def fit_terms(curve: AllanCurve, column: int, rate_hz: float) -> NoiseTerms:
    from scipy.optimize import nnls
    tau = curve.tau_s
    use = tau * rate_hz >= FIT_MIN_SAMPLES
    if use.sum() < 3:
        use = np.ones_like(tau, dtype=bool)
    tau, avar = tau[use], curve.adev[use, column] ** 2
    sigma = np.maximum(2.0 * curve.rel_error[use] * avar, np.finfo(float).tiny)  # AVAR's own error
    design = np.column_stack([1.0 / tau, np.ones_like(tau), tau / 3.0]) / sigma[:, None]
    coef, _ = nnls(design, avar / sigma)
    return NoiseTerms(white=math.sqrt(coef[0]), bias_instability=math.sqrt(coef[1]) / BIAS_FACTOR,
                      random_walk=math.sqrt(coef[2]))
