"""
Waypoint commutation (Section 3.3): the detection-sphere rule of eq. 19 and hover at w_q.

At each guidance tick k the sequencer judges the measured position y_k = r_G (m): when it
lies in the closed ball of radius lambda (m) around the active waypoint w_j, w_j is
detected at k_j = k and w_{j+1} becomes active (at most one switch per tick). The last
waypoint w_q stays active for good (hover). The mission is complete once w_q has been
detected and the vehicle has stayed inside its sphere slower than ``settle_speed`` (m/s)
for ``settle_time`` (s).

:class:`WaypointSequencerBatch` is the same state machine for N missions at once (the
vectorised Monte Carlo), with arrays in place of the counters; both use
:func:`in_detection_sphere` and :func:`settle_ticks_needed`, so a batch row judges as the
single sequencer does, bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from quad_common.params import ConfigError, ParamSpec, resolve
from quad_common.shared_params import SAMPLING_TIME
from quad_common.vectors import norm_last

WAYPOINT_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('waypoints',
              [0.0, 0.0, 3.0, 3.0, 0.0, 3.0, 3.0, 3.0, 3.0, 6.0, 3.0, 3.0, 6.0, 3.0, 0.0], 'm',
              'mission w_1..w_q in S_G as a flat list x1 y1 z1 x2 ...', 'Section 4.2',
              length=-1, length_multiple=3),
    ParamSpec('detection_radius', 0.5, 'm', 'radius lambda of the detection sphere (eq. 19)',
              'Table 2', minimum=0.0, exclusive_minimum=True, maximum=1.0e4),
    SAMPLING_TIME,
    ParamSpec('settle_speed', 0.1, 'm/s', 'speed below which the vehicle counts as settled',
              'ours', minimum=0.0, exclusive_minimum=True),
    ParamSpec('settle_time', 1.0, 's', 'time settled inside the last sphere to complete',
              'ours', minimum=0.0),
)


@dataclass(frozen=True)
class WaypointConfig:
    """Validated mission: ``waypoints`` is a (q, 3) array in m."""

    waypoints: np.ndarray
    detection_radius: float
    sampling_time: float
    settle_speed: float
    settle_time: float

    @classmethod
    def from_params(cls, values: Mapping[str, Any], owner: str = 'waypoint_manager_node'
                    ) -> 'WaypointConfig':
        v = resolve(WAYPOINT_PARAMS, values, owner)
        points = np.array(v['waypoints']).reshape(-1, 3)
        repeated = np.flatnonzero(np.all(points[1:] == points[:-1], axis=1))
        if repeated.size:
            j = int(repeated[0]) + 1
            raise ConfigError(f'{owner}.waypoints: expected no two consecutive equal waypoints, '
                              f'got w{j} = w{j + 1} = {points[j].tolist()}')
        return cls(points, v['detection_radius'], v['sampling_time'], v['settle_speed'],
                   v['settle_time'])


def in_detection_sphere(position: np.ndarray, waypoint: np.ndarray,
                        radius: float) -> np.ndarray:
    """Eq. 19: y_k in the closed ball of radius lambda (m) around w_j; (3,) or (..., 3)."""
    return norm_last(np.asarray(position, dtype=float) - waypoint) <= radius


def is_slow(velocity: np.ndarray, settle_speed: float) -> np.ndarray:
    """|r_G dot| below ``settle_speed`` (m/s); (3,) or (..., 3)."""
    return norm_last(np.asarray(velocity, dtype=float)) < settle_speed


def settle_ticks_needed(config: WaypointConfig) -> int:
    """Ticks the vehicle must stay settled in the last sphere before the mission completes."""
    return int(np.ceil(config.settle_time / config.sampling_time - 1e-9))  # 1e-9: float noise


class WaypointSequencer:
    """The active waypoint w_j, the detection instants k_j and mission completion."""

    def __init__(self, config: WaypointConfig) -> None:
        self.config = config
        self.active_index = 0
        self.detection_ticks: list[int] = []
        self.complete_tick: int | None = None
        self._settled_ticks = 0
        self._settle_ticks_needed = settle_ticks_needed(config)

    @property
    def active_waypoint(self) -> np.ndarray:
        """w_j, m."""
        return self.config.waypoints[self.active_index]

    @property
    def is_final(self) -> bool:
        """Return true once w_q is the active waypoint."""
        return self.active_index == len(self.config.waypoints) - 1

    @property
    def complete(self) -> bool:
        return self.complete_tick is not None

    def judge(self, k: int, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Apply eq. 19 to the state of tick ``k``; return True when w_j was detected now."""
        inside = bool(in_detection_sphere(position, self.active_waypoint,
                                          self.config.detection_radius))
        detected = inside and len(self.detection_ticks) == self.active_index
        if detected:
            self.detection_ticks.append(k)
            if not self.is_final:
                self.active_index += 1
        if self.is_final and inside and len(self.detection_ticks) == len(self.config.waypoints):
            slow = bool(is_slow(velocity, self.config.settle_speed))
            self._settled_ticks = self._settled_ticks + 1 if slow else 0
            if self.complete_tick is None and self._settled_ticks > self._settle_ticks_needed:
                self.complete_tick = k
        else:
            self._settled_ticks = 0
        return detected


class WaypointSequencerBatch:
    """
    :class:`WaypointSequencer` for N missions at once; every counter is an (N,) array.

    ``detection_ticks`` is (N, q) with -1 where w_j is not detected yet, ``complete_tick``
    (N,) with -1 while incomplete. :meth:`judge` applies the single sequencer's rules to
    each row; rows are independent.
    """

    def __init__(self, config: WaypointConfig, n: int) -> None:
        self.config = config
        self.n = int(n)
        q = len(config.waypoints)
        self.active_index = np.zeros(self.n, dtype=np.int64)
        self.detected_count = np.zeros(self.n, dtype=np.int64)
        self.detection_ticks = np.full((self.n, q), -1, dtype=np.int64)
        self.complete_tick = np.full(self.n, -1, dtype=np.int64)
        self._settled_ticks = np.zeros(self.n, dtype=np.int64)
        self._settle_ticks_needed = settle_ticks_needed(config)

    @property
    def active_waypoint(self) -> np.ndarray:
        """w_j of every mission, m, (N, 3)."""
        return self.config.waypoints[self.active_index]

    @property
    def complete(self) -> np.ndarray:
        """(N,) bool: the mission is complete."""
        return self.complete_tick >= 0

    def keep(self, rows: np.ndarray) -> None:
        """Keep only the missions ``rows`` (indices, in their order): the batch shrinks."""
        rows = np.asarray(rows, dtype=np.intp)
        for name in ('active_index', 'detected_count', 'detection_ticks', 'complete_tick',
                     '_settled_ticks'):
            setattr(self, name, getattr(self, name)[rows])
        self.n = len(rows)

    def judge(self, k: int, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
        """Eq. 19 on the states of tick ``k`` ((N, 3) each); returns (N,) bool: detected now."""
        q = len(self.config.waypoints)
        inside = in_detection_sphere(positions, self.active_waypoint,
                                     self.config.detection_radius)
        detected = inside & (self.detected_count == self.active_index)
        rows = np.flatnonzero(detected)
        self.detection_ticks[rows, self.active_index[rows]] = k
        self.detected_count += detected
        self.active_index += detected & (self.active_index < q - 1)
        settling = (self.active_index == q - 1) & inside & (self.detected_count == q)
        slow = is_slow(velocities, self.config.settle_speed)
        self._settled_ticks = np.where(settling & slow, self._settled_ticks + 1, 0)
        done = (settling & (self.complete_tick < 0)
                & (self._settled_ticks > self._settle_ticks_needed))
        self.complete_tick[done] = k
        return detected
