"""
What the guidance and the attitude PD read: the true state with noise, bias and delay.

The parameters are :mod:`quad_sim.measurement_params` (every one off by default). Two
models, both for N vehicles at once (N = 1 in the node graph and the offline runner, N
missions in the batch loop), so every path draws and adds the same numbers:

- :class:`StateMeasurement`, at every observation period dt (``observation_rate``, what
  ``/quad/pose`` and ``/quad/twist`` carry; the guidance and the waypoint manager read them
  at ticks): per world axis, measured position p_hat_n = (p_n + sigma_p w_n) + b_n and
  velocity v_hat_n = (v_n + sigma_v w'_n) + b'_n, w, w' standard normal white noise; the
  biases b, b' each an optional first-order Gauss-Markov process, exactly discretised,
  b_{n+1} = exp(-dt / tc) b_n + sqrt(1 - exp(-2 dt / tc)) sigma_b w''_{n+1}, started in its
  stationary law b_0 = sigma_b w''_0 (stationary standard deviation sigma_b, its own time
  constant tc). With a delay of D observation periods, observation n publishes the
  measurement taken at observation max(n - D, 0), stamped with the publication time n dt:
  the stamp says when the guidance receives it, so the lockstep (which waits on stamps) runs
  unchanged and the delay is in the content, as a late sensor's would be. The orientation
  and body rates these messages carry are the true ones of the measured observation (the
  guidance reads neither).
- :class:`OdometryNoise`, at every attitude step (``/quad/odometry``, the PD's input): the
  attitude turned by a small body-frame rotation of rotation vector theta = sigma_att w
  (rad, per body axis; :func:`perturbed_attitude`) and the body rates plus sigma_rate w
  (rad/s). Position and linear velocity stay true (the PD reads neither).

Each source draws from its own generator, ``np.random.default_rng(np.random.SeedSequence(
seed, spawn_key=(id,)))`` with one fixed id per source (:data:`SOURCE_IDS`): independent of
the wind's ``np.random.default_rng(seed)`` and of one another, so switching one on changes
neither the wind nor another source's draws of a seed. A source whose standard deviations
are all 0 is off: no generator, nothing drawn, the values passed through untouched.
"""

from __future__ import annotations

from collections import deque
import math
from typing import Sequence

from numba import njit
import numpy as np
from quad_sim.measurement_params import MeasurementConfig

SOURCE_IDS = {'position_noise': 1, 'velocity_noise': 2, 'position_bias': 3,
              'velocity_bias': 4, 'attitude_noise': 5, 'body_rate_noise': 6}
"""The spawn key of each source's generator (fixed: a seed's draws never change)."""


def source_generator(seed: int, source: str) -> np.random.Generator:
    """Return the generator of ``source`` (:data:`SOURCE_IDS`) for the run seeded ``seed``."""
    return np.random.default_rng(np.random.SeedSequence(int(seed),
                                                        spawn_key=(SOURCE_IDS[source],)))


@njit(cache=True)
def perturbed_attitude(q, rotation, out):
    """
    Store in ``out`` (4) the attitude ``q`` ([x, y, z, w]) turned by ``rotation`` (rad, body).

    out = q * dq with dq = [g, 1] / sqrt(1 + |g|^2), g = rotation / 2: the unit quaternion
    of the Gibbs vector g, a rotation of angle 2 atan(|rotation| / 2) (|rotation| to third
    order) about the rotation vector, in body axes. Products, sums, one division and one
    square root, each correctly rounded: the same bits in every path.
    """
    gx, gy, gz = 0.5 * rotation[0], 0.5 * rotation[1], 0.5 * rotation[2]
    scale = 1.0 / math.sqrt(1.0 + ((gx * gx + gy * gy) + gz * gz))
    px, py, pz, pw = gx * scale, gy * scale, gz * scale, scale
    qx, qy, qz, qw = q[0], q[1], q[2], q[3]
    out[0] = qw * px + qx * pw + qy * pz - qz * py
    out[1] = qw * py - qx * pz + qy * pw + qz * px
    out[2] = qw * pz + qx * py - qy * px + qz * pw
    out[3] = qw * pw - qx * px - qy * py - qz * pz


@njit(cache=True)
def perturbed_attitudes(quaternions, rotations):
    """Return (M, 4): :func:`perturbed_attitude` of each row of ``quaternions`` (M, 4)."""
    out = np.empty((quaternions.shape[0], 4))
    for m in range(quaternions.shape[0]):
        perturbed_attitude(quaternions[m], rotations[m], out[m])
    return out


class NormalStreams:
    """
    Standard normal triples for N rows, row i from its own generator of one source.

    Drawn in blocks and handed out in order: a block of numpy's draws is the same stream as
    the draws one by one, so a row gets the same numbers however its draws are grouped.
    """

    def __init__(self, seeds: Sequence[int], source: str, chunk: int = 64) -> None:
        self._generators = [source_generator(seed, source) for seed in seeds]
        self._values = np.zeros((len(self._generators), int(chunk), 3))
        self._next = np.full(len(self._generators), int(chunk), dtype=np.int64)  # empty

    def take(self, rows: np.ndarray, count: int) -> np.ndarray:
        """Return the next ``count`` triples of each row in ``rows`` (len(rows), count, 3)."""
        rows = np.asarray(rows, dtype=np.intp)
        if count > self._values.shape[1]:
            self._widen(8 * count)
        width = self._values.shape[1]
        for i in rows[self._next[rows] + count > width]:
            rest = width - self._next[i]
            self._values[i, :rest] = self._values[i, self._next[i]:]
            self._values[i, rest:] = self._generators[i].standard_normal((width - rest, 3))
            self._next[i] = 0
        index = self._next[rows][:, None] + np.arange(count)
        self._next[rows] += count
        return self._values[rows[:, None], index]

    def _widen(self, width: int) -> None:
        """Hold ``width`` triples a row, the undrawn ones kept in order at the end."""
        old, old_width = self._values, self._values.shape[1]
        self._values = np.zeros((old.shape[0], width, 3))
        self._values[:, width - old_width:] = old
        self._next += width - old_width

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the rows ``rows`` (indices, in their order)."""
        rows = np.asarray(rows, dtype=np.intp)
        self._generators = [self._generators[i] for i in rows]
        self._values, self._next = self._values[rows], self._next[rows]


class _WhiteNoise:
    """sigma w_n per axis, or nothing when sigma is 0 on every axis."""

    def __init__(self, std, seeds: Sequence[int], source: str) -> None:
        self.std = np.asarray(std, dtype=float)
        self.streams = NormalStreams(seeds, source) if self.std.any() else None

    def add(self, values: np.ndarray) -> np.ndarray:
        """Return ``values`` (N, 3) plus the next draw of every row (the same when off)."""
        if self.streams is None:
            return values
        return values + self.std * self.streams.take(np.arange(len(values)), 1)[:, 0]


class _GaussMarkovBias:
    """The first-order Gauss-Markov bias of every row (module docstring), or none."""

    def __init__(self, std, time_constant: float, period_s: float, seeds: Sequence[int],
                 source: str) -> None:
        self.std = np.asarray(std, dtype=float)
        self.streams = NormalStreams(seeds, source) if self.std.any() else None
        self.decay = math.exp(-period_s / time_constant)            # exp(-dt / tc)
        self.drive = math.sqrt(-math.expm1(-2.0 * period_s / time_constant))
        self.bias: np.ndarray | None = None                         # (N, 3), before b_0

    def add(self, values: np.ndarray) -> np.ndarray:
        """Return ``values`` (N, 3) plus every row's bias at this observation, then step it."""
        if self.streams is None:
            return values
        draw = self.std * self.streams.take(np.arange(len(values)), 1)[:, 0]
        self.bias = draw if self.bias is None else self.decay * self.bias + self.drive * draw
        return values + self.bias

    def keep(self, rows: np.ndarray) -> None:
        if self.streams is not None:
            self.streams.keep(rows)
            if self.bias is not None:
                self.bias = self.bias[rows]


class StateMeasurement:
    """
    ``/quad/pose`` and ``/quad/twist`` of N vehicles, one call per observation (module docs).

    ``seeds`` (N) are the runs' seeds; ``observation_period_ns`` is dt.
    """

    def __init__(self, config: MeasurementConfig, observation_period_ns: int,
                 seeds: Sequence[int]) -> None:
        period_s = observation_period_ns * 1e-9
        self.config = config
        self._position_noise = _WhiteNoise(config.position_noise_std, seeds, 'position_noise')
        self._velocity_noise = _WhiteNoise(config.velocity_noise_std, seeds, 'velocity_noise')
        self._position_bias = _GaussMarkovBias(
            config.position_bias_std, config.position_bias_time_constant, period_s, seeds,
            'position_bias')
        self._velocity_bias = _GaussMarkovBias(
            config.velocity_bias_std, config.velocity_bias_time_constant, period_s, seeds,
            'velocity_bias')
        self._taken: deque[tuple[np.ndarray, ...]] = deque(maxlen=config.delay + 1)

    def observe(self, position: np.ndarray, velocity: np.ndarray, quaternion: np.ndarray,
                body_rates: np.ndarray) -> tuple[np.ndarray, ...]:
        """
        Take observation n of the true state; return what observation n publishes.

        In: position (N, 3) m and velocity (N, 3) m/s in world, quaternion (N, 4) [x, y, z,
        w], body rates (N, 3) rad/s. Out: the same four of observation max(n - D, 0), position
        and velocity measured. With every source off, the inputs themselves.
        """
        measured = self._position_bias.add(self._position_noise.add(position))
        measured_velocity = self._velocity_bias.add(self._velocity_noise.add(velocity))
        taken = (measured, measured_velocity, quaternion, body_rates)
        if self.config.delay:   # kept for later: a copy, whatever the caller does with its own
            taken = tuple(np.array(values, dtype=float) for values in taken)
        self._taken.append(taken)
        return self._taken[0]

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the vehicles ``rows`` (indices, in their order)."""
        rows = np.asarray(rows, dtype=np.intp)
        for source in (self._position_noise, self._velocity_noise):
            if source.streams is not None:
                source.streams.keep(rows)
        self._position_bias.keep(rows)
        self._velocity_bias.keep(rows)
        taken = [tuple(values[rows] for values in entry) for entry in self._taken]
        self._taken.clear()
        self._taken.extend(taken)


class OdometryNoise:
    """The noise of ``/quad/odometry``'s attitude and body rates for N vehicles (module docs)."""

    def __init__(self, config: MeasurementConfig, seeds: Sequence[int]) -> None:
        self.n = len(seeds)
        self._attitude = _WhiteNoise(config.attitude_noise_std, seeds, 'attitude_noise')
        self._rates = _WhiteNoise(config.body_rate_noise_std, seeds, 'body_rate_noise')

    def draw(self, row_steps: np.ndarray) -> np.ndarray:
        """
        Return (N, S, 6): row i's next ``row_steps[i]`` steps of noise, S = max(row_steps).

        Per step the rotation vector theta (rad, body) then the body-rate noise (rad/s);
        entries past a row's own steps are 0 (drawn for no one).
        """
        row_steps = np.asarray(row_steps, dtype=np.int64)
        out = np.zeros((self.n, int(row_steps.max(initial=0)), 6))
        for count in np.unique(row_steps[row_steps > 0]):
            rows = np.flatnonzero(row_steps == count)
            for source, part in ((self._attitude, slice(0, 3)), (self._rates, slice(3, 6))):
                if source.streams is not None:
                    out[rows, :count, part] = source.std * source.streams.take(rows, int(count))
        return out

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the vehicles ``rows`` (indices, in their order)."""
        rows = np.asarray(rows, dtype=np.intp)
        for source in (self._attitude, self._rates):
            if source.streams is not None:
                source.streams.keep(rows)
        self.n = len(rows)


def read_odometry(quaternion: np.ndarray, body_rates: np.ndarray, noise: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the attitude (M, 4) and body rates (M, 3) the PD reads, ``noise`` (M, 6) added.

    The same operations as the compiled kernel's (:func:`perturbed_attitude`, then a sum).
    """
    return (perturbed_attitudes(np.ascontiguousarray(quaternion, dtype=float),
                                np.ascontiguousarray(noise[:, :3])),
            body_rates + noise[:, 3:])
