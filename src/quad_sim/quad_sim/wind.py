"""
Wind disturbance force F_G^d (N, world ENU): Section 4.1's model and two stress models.

All three stay inside eq. 3's bounds [F^d_min, F^d_max] exactly, are drawn from the seeded
``numpy.random.Generator`` passed in (never the global one), and are sampled by the plant
once per wind period and held in between (zero-order hold). ``wind_model`` selects one
(:func:`make_wind`, :data:`WIND_MODELS`):

- ``gaussian`` (the paper's, :class:`TruncatedGaussianWind`): a fresh zero-mean Gaussian
  draw per period, covariance Q, truncated to the bounds (below).
- ``gust`` (:class:`GustWind`): piecewise-constant gusts. At t = 0 and then every
  ``GUST_HOLD_S`` = 10 s (``round(10 s / wind_period)`` periods) each axis takes a new
  constant level drawn uniformly in [F^d_min,i, F^d_max,i); the paper mission (~33 s) meets
  four levels, so both a constant push and steps inside the bounds. Q is not used.
- ``slow`` (:class:`SlowWind`): a slowly varying force, per axis
  ``F_i(t) = c_i + r_i (1/3) sum_m sin(2 pi t / P_m + phi_im)`` with
  ``c = (F^d_max + F^d_min) / 2``, ``r = (F^d_max - F^d_min) / 2``, periods
  ``SLOW_PERIODS_S`` = (60, 37, 23) s and phases phi_im uniform in [0, 2 pi) drawn once;
  ``|sum / 3| <= 1`` keeps it inside the bounds (a final clip only guards the last ulp),
  reaching them only when the three phases line up. Evaluated at the sample times
  t = n wind_period. Q is not used.

The Gaussian model: each world axis is drawn independently (``Q`` is diagonal) from the
normal law ``N(0, Q_ii)`` conditioned on ``F^d_min,i <= F <= F^d_max,i`` -- by rejection,
never by clipping, so the draw is exact and no probability piles up on the bounds. Two exact
rejection samplers, the cheaper chosen per axis:

- propose ``x ~ N(0, s^2)``, accept when inside ``[a, b]``; acceptance ``P = Phi(b/s) - Phi(a/s)``;
- propose ``x ~ U[a, b]``, accept with probability ``exp(-x^2 / (2 s^2))``; acceptance
  ``P s sqrt(2 pi) / (b - a)``.

The uniform proposal wins exactly when ``b - a < s sqrt(2 pi)``. With ``0`` in ``[a, b]``
either way the acceptance is at least ``Phi(sqrt(2 pi)) - 1/2 ~ 0.49``, for any width.
"""

from __future__ import annotations

import math
from typing import Protocol, TYPE_CHECKING

from numba import njit
import numpy as np

if TYPE_CHECKING:
    from quad_sim.plant_params import PlantConfig

SQRT_TWO_PI = math.sqrt(2.0 * math.pi)
WIND_MODELS = ('gaussian', 'gust', 'slow')
"""Values of the plant's ``wind_model`` parameter (module docstring)."""
GUST_HOLD_S = 10.0                    # s, duration of one gust level
SLOW_PERIODS_S = (60.0, 37.0, 23.0)   # s, periods of the slow wind's three sinusoids


class WindModel(Protocol):
    """What the plant needs of a wind model: one force per wind period."""

    def sample(self) -> np.ndarray:
        """Return the next wind force F_G^d (N, 3, world ENU), inside the bounds."""
        ...

    def sample_many(self, count: int) -> np.ndarray:
        """Return the next ``count`` forces (count, 3): the same as ``count`` calls of sample()."""
        ...


class TruncatedGaussianWind:
    """
    Draws of the wind force (N, world ENU) from a seeded ``numpy.random.Generator``.

    :meth:`sample_many` gives the next ``count`` draws exactly as ``count`` calls of
    :meth:`sample` would: the generator's proposals are drawn in blocks (a block of numpy's
    draws is the same stream as the scalar draws one by one) and kept until used, and the
    rejection runs over them compiled (:func:`_scan_proposals`). When the axes need
    different proposals (one normal, another uniform) the scalar draws are used instead.
    """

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
        _check_rng(rng)
        self._rng = rng
        self._axes = [(float(a), float(b), math.sqrt(v)) for a, b, v in zip(low, high, variance)]
        kinds = {_proposal(a, b, s) for a, b, s in self._axes} - {_NONE}
        self._kind = kinds.pop() if len(kinds) == 1 else (_NONE if not kinds else None)
        self._table = np.array([[a, b, s, _proposal(a, b, s)] for a, b, s in self._axes])
        self._pending = np.empty(0)   # drawn, not yet used (uniform: pairs of doubles)

    def sample(self) -> np.ndarray:
        """One wind force draw (N, 3, world ENU), each axis inside its bounds."""
        return self.sample_many(1)[0]

    def sample_many(self, count: int) -> np.ndarray:
        """Return the next ``count`` draws (count, 3), as ``count`` calls of :meth:`sample`."""
        if self._kind is None:
            return np.array([[self._sample_axis(a, b, s) for a, b, s in self._axes]
                             for _ in range(count)]).reshape(count, 3)
        out = np.zeros((count, 3))
        if self._kind == _NONE:
            return out
        done = 0
        while done < count:
            used, done = _scan_proposals(self._pending, self._table, out, done)
            self._pending = self._pending[used:]
            if done < count:
                more = self._draw(3 * (count - done) + 8)
                self._pending = np.concatenate([self._pending, more])
        return out

    def _draw(self, size: int) -> np.ndarray:
        """
        Return a block of proposals in the generator's order.

        Standard normals, or pairs of doubles in [0, 1) (``normal(0, 1)`` and ``uniform(0, 1)``
        give them exactly).
        """
        if self._kind == _NORMAL:
            return self._rng.normal(0.0, 1.0, size)
        return self._rng.uniform(0.0, 1.0, 2 * size)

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


_NONE, _NORMAL, _UNIFORM = 0.0, 1.0, 2.0   # an axis's proposal: none (zero force), N(0, s^2), U


def _proposal(low: float, high: float, sigma: float) -> float:
    """Which proposal the rejection sampler of an axis draws (module docstring)."""
    if sigma == 0.0 or low == high:
        return _NONE
    return _UNIFORM if high - low < sigma * SQRT_TWO_PI else _NORMAL


@njit(cache=True)
def _scan_proposals(pending, table, out, done):
    """
    Accept or reject ``pending`` proposals in order into ``out`` rows ``done``.. (3 axes each).

    Return (proposals used, rows complete). ``table`` rows: low, high, sigma, kind.

    A normal proposal z gives x = 0 + sigma z (numpy's ``normal(0, sigma)``), kept when
    low <= x <= high; a uniform one, two doubles d1, d2, gives x = low + (high - low) d1
    (numpy's ``uniform``), kept when d2 < exp(-x^2 / (2 sigma^2)). A row left incomplete
    when the proposals run out is redone from its first axis with the next block.
    """
    used = 0
    rows = out.shape[0]
    while done < rows:
        start = used
        complete = True
        for axis in range(3):
            low, high, sigma, kind = table[axis, 0], table[axis, 1], table[axis, 2], table[axis, 3]
            if kind == 0.0:
                out[done, axis] = 0.0
                continue
            accepted = False
            if kind == 1.0:
                while used < pending.size:
                    x = 0.0 + sigma * pending[used]
                    used += 1
                    if low <= x <= high:
                        out[done, axis] = x
                        accepted = True
                        break
            else:
                scale = -0.5 / (sigma * sigma)
                while used + 1 < pending.size:
                    x = low + (high - low) * pending[used]
                    d = pending[used + 1]
                    used += 2
                    if d < math.exp(scale * x * x):
                        out[done, axis] = x
                        accepted = True
                        break
            if not accepted:
                complete = False
                break
        if not complete:
            return start, done
        done += 1
    return used, done


class GustWind:
    """Piecewise-constant gusts, uniform inside the bounds, each held ``hold_s`` (docstring)."""

    def __init__(self, force_min: np.ndarray, force_max: np.ndarray, period_s: float,
                 rng: np.random.Generator, hold_s: float = GUST_HOLD_S) -> None:
        """Bounds (N, 3), the sampling (wind) period and the gust duration (s, > 0)."""
        self._low, self._high = _check_bounds(force_min, force_max)
        _check_rng(rng)
        if not (math.isfinite(period_s) and period_s > 0.0 and math.isfinite(hold_s)
                and hold_s > 0.0):
            raise ValueError(f'expected a positive period and hold, got {period_s!r} and '
                             f'{hold_s!r}')
        self._rng = rng
        self._hold_samples = max(1, round(hold_s / period_s))
        self._count = 0
        self._level = np.zeros(3)

    def sample(self) -> np.ndarray:
        """Return the force of the next wind period (N, 3): a new level every ``hold`` samples."""
        if self._count % self._hold_samples == 0:
            self._level = np.array([self._rng.uniform(a, b) if a < b else a
                                    for a, b in zip(self._low, self._high)])
        self._count += 1
        return self._level.copy()

    def sample_many(self, count: int) -> np.ndarray:
        """Return the next ``count`` forces (count, 3), as ``count`` calls of :meth:`sample`."""
        return np.array([self.sample() for _ in range(count)]).reshape(count, 3)


class SlowWind:
    """Slowly varying force: three sinusoids per axis, random phases, inside the bounds."""

    def __init__(self, force_min: np.ndarray, force_max: np.ndarray, period_s: float,
                 rng: np.random.Generator, periods_s: tuple[float, ...] = SLOW_PERIODS_S
                 ) -> None:
        """Bounds (N, 3), the sampling (wind) period (s) and the sinusoids' periods (s)."""
        self._low, self._high = _check_bounds(force_min, force_max)
        _check_rng(rng)
        if not (math.isfinite(period_s) and period_s > 0.0):
            raise ValueError(f'expected a positive period, got {period_s!r}')
        self._period_s = float(period_s)
        self._frequencies = 2.0 * math.pi / np.asarray(periods_s, dtype=float)  # rad/s
        self._phases = rng.uniform(0.0, 2.0 * math.pi, size=(3, len(periods_s)))  # rad
        self._centre = 0.5 * (self._high + self._low)
        self._radius = 0.5 * (self._high - self._low)
        self._count = 0

    def force_at(self, t: float) -> np.ndarray:
        """F_G^d (N, 3) at time ``t`` (s)."""
        waves = np.sin(self._frequencies * t + self._phases).mean(axis=1)
        return np.clip(self._centre + self._radius * waves, self._low, self._high)

    def sample(self) -> np.ndarray:
        """Return the force at the next sample time n * period (N, 3)."""
        force = self.force_at(self._count * self._period_s)
        self._count += 1
        return force

    def sample_many(self, count: int) -> np.ndarray:
        """Return the next ``count`` forces (count, 3), as ``count`` calls of :meth:`sample`."""
        return np.array([self.sample() for _ in range(count)]).reshape(count, 3)


def make_wind(model: str, force_min: np.ndarray, force_max: np.ndarray,
              covariance_diag: np.ndarray, period_s: float,
              rng: np.random.Generator) -> WindModel:
    """Return the wind model named ``model`` (:data:`WIND_MODELS`), drawing from ``rng``."""
    if model == 'gaussian':
        return TruncatedGaussianWind(force_min, force_max, covariance_diag, rng)
    if model == 'gust':
        return GustWind(force_min, force_max, period_s, rng)
    if model == 'slow':
        return SlowWind(force_min, force_max, period_s, rng)
    raise ValueError(f"wind model: expected one of {', '.join(WIND_MODELS)}, got {model!r}")


def plant_wind(config: 'PlantConfig', rng: np.random.Generator | None = None) -> WindModel:
    """
    Return the plant's wind: ``config.wind_model`` with its bounds, Q and period.

    ``rng`` defaults to ``np.random.default_rng(config.seed)``, as every run seeds it.
    """
    return make_wind(config.wind_model, np.asarray(config.wind_force_min),
                     np.asarray(config.wind_force_max), np.asarray(config.wind_covariance),
                     config.wind_period_ns * 1e-9,
                     np.random.default_rng(config.seed) if rng is None else rng)


class WindBatch:
    """
    The winds of N missions, mission i drawing from ``np.random.default_rng(seeds[i])``.

    Each mission's forces are drawn ``chunk`` at a time (:meth:`WindModel.sample_many`) and
    handed out in order, so mission i gets exactly the forces its single run draws, at a
    cost in Python once per ``chunk`` wind periods instead of once per period.
    """

    def __init__(self, config: 'PlantConfig', seeds, chunk: int = 64) -> None:
        self._models = [plant_wind(config, np.random.default_rng(int(seed))) for seed in seeds]
        self._chunk = int(chunk)
        self._forces = np.zeros((len(self._models), self._chunk, 3))
        self._next = np.full(len(self._models), self._chunk, dtype=np.int64)  # chunk: empty

    def sample(self, rows: np.ndarray) -> np.ndarray:
        """Return the next force of each mission in ``rows`` (indices), (len(rows), 3)."""
        rows = np.asarray(rows, dtype=np.intp)
        for i in rows[self._next[rows] == self._chunk]:
            self._forces[i] = self._models[i].sample_many(self._chunk)
            self._next[i] = 0
        forces = self._forces[rows, self._next[rows]]
        self._next[rows] += 1
        return forces

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the missions ``rows`` (indices, in their order)."""
        rows = np.asarray(rows, dtype=np.intp)
        self._models = [self._models[i] for i in rows]
        self._forces = self._forces[rows]
        self._next = self._next[rows]


def truncated_gaussian_variance(sigma: float, low: float, high: float) -> float:
    """
    Variance (units of ``sigma``^2) of ``N(0, sigma^2)`` truncated to ``[low, high]``.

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


def _check_bounds(force_min: np.ndarray, force_max: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    low, high = _finite_triple(force_min, 'force_min'), _finite_triple(force_max, 'force_max')
    if (low > high).any():
        raise ValueError(f'expected force_min <= force_max per axis, got {low} and {high}')
    return low, high


def _check_rng(rng: np.random.Generator) -> None:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f'expected a numpy.random.Generator, got {type(rng).__name__}')


def _finite_triple(value: np.ndarray, name: str) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    if array.shape != (3,) or not np.isfinite(array).all():
        raise ValueError(f'{name}: expected 3 finite numbers, got {value!r}')
    return array
