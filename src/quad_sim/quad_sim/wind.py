"""Wind disturbance force F_G^d of Section 4.1: zero-mean Gaussian, truncated to eq. 3's bounds.

Each world axis is drawn independently (``Q`` is diagonal) from the normal law ``N(0, Q_ii)``
conditioned on ``F^d_min,i <= F <= F^d_max,i`` -- by rejection, never by clipping, so the
draw is exact and no probability piles up on the bounds. Two exact rejection samplers, the
cheaper chosen per axis:

- propose ``x ~ N(0, s^2)``, accept when inside ``[a, b]``; acceptance ``P = Phi(b/s) - Phi(a/s)``;
- propose ``x ~ U[a, b]``, accept with probability ``exp(-x^2 / (2 s^2))``; acceptance
  ``P s sqrt(2 pi) / (b - a)``.

The uniform proposal wins exactly when ``b - a < s sqrt(2 pi)``. With ``0`` in ``[a, b]``
either way the acceptance is at least ``Phi(sqrt(2 pi)) - 1/2 ~ 0.49``, for any width.
"""

from __future__ import annotations

import math

import numpy as np

SQRT_TWO_PI = math.sqrt(2.0 * math.pi)


class TruncatedGaussianWind:
    """Draws of the wind force (N, world ENU) from a seeded ``numpy.random.Generator``."""

    def __init__(self, force_min: np.ndarray, force_max: np.ndarray,
                 covariance_diag: np.ndarray, rng: np.random.Generator) -> None:
        """Bounds ``force_min <= 0 <= force_max`` (N, 3) and diagonal ``Q`` (N^2, 3, >= 0)."""
        low, high, variance = (_finite_triple(v, name) for v, name in (
            (force_min, 'force_min'), (force_max, 'force_max'),
            (covariance_diag, 'covariance_diag')))
        if (low > 0.0).any() or (high < 0.0).any():
            raise ValueError(f'expected force_min <= 0 <= force_max per axis, got {low} and '
                             f'{high}')
        if (variance < 0.0).any():
            raise ValueError(f'expected covariance_diag >= 0, got {variance}')
        if not isinstance(rng, np.random.Generator):
            raise TypeError(f'expected a numpy.random.Generator, got {type(rng).__name__}')
        self._rng = rng
        self._axes = [(float(a), float(b), math.sqrt(v)) for a, b, v in zip(low, high, variance)]

    def sample(self) -> np.ndarray:
        """One wind force draw (N, 3, world ENU), each axis inside its bounds."""
        return np.array([self._sample_axis(a, b, s) for a, b, s in self._axes])

    def _sample_axis(self, low: float, high: float, sigma: float) -> float:
        if sigma == 0.0 or low == high:
            return 0.0
        rng = self._rng
        if high - low < sigma * SQRT_TWO_PI:
            scale = -0.5 / (sigma * sigma)
            while True:
                x = rng.uniform(low, high)
                if rng.random() < math.exp(scale * x * x):
                    return x
        while True:
            x = rng.normal(0.0, sigma)
            if low <= x <= high:
                return x


def truncated_gaussian_variance(sigma: float, low: float, high: float) -> float:
    """Variance (units of ``sigma``^2) of ``N(0, sigma^2)`` truncated to ``[low, high]``.

    Closed form, with ``a = low/sigma``, ``b = high/sigma``, ``Z = Phi(b) - Phi(a)``:
    ``sigma^2 [1 + (a phi(a) - b phi(b)) / Z - ((phi(a) - phi(b)) / Z)^2]``. ``0`` when
    ``sigma`` or the width is 0. The sum cancels for widths far below ``sigma``: its relative
    error is about ``1e-16 (sigma / width)^2``.
    """
    if sigma == 0.0 or low == high:
        return 0.0
    a, b = low / sigma, high / sigma
    mass = 0.5 * (math.erf(b / math.sqrt(2.0)) - math.erf(a / math.sqrt(2.0)))
    phi_a, phi_b = _std_normal_pdf(a), _std_normal_pdf(b)
    ratio = (phi_a - phi_b) / mass
    return sigma * sigma * (1.0 + (a * phi_a - b * phi_b) / mass - ratio * ratio)


def _std_normal_pdf(x: float) -> float:
    return math.exp(-0.5 * x * x) / SQRT_TWO_PI


def _finite_triple(value: np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (3,) or not np.isfinite(array).all():
        raise ValueError(f'{name}: expected 3 finite numbers, got {value!r}')
    return array
