"""Waypoint commutation (Section 3.3): the detection-sphere rule of eq. 19 and hover at w_q.

At each guidance tick k the sequencer judges the measured position y_k = r_G (m): when it
lies in the closed ball of radius lambda (m) around the active waypoint w_j, w_j is
detected at k_j = k and w_{j+1} becomes active (at most one switch per tick). The last
waypoint w_q stays active for good (hover). The mission is complete once w_q has been
detected and the vehicle has stayed inside its sphere slower than ``settle_speed`` (m/s)
for ``settle_time`` (s).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from quad_common.params import ConfigError, ParamSpec, resolve
from quad_common.shared_params import SAMPLING_TIME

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


class WaypointSequencer:
    """The active waypoint w_j, the detection instants k_j and mission completion."""

    def __init__(self, config: WaypointConfig) -> None:
        self.config = config
        self.active_index = 0
        self.detection_ticks: list[int] = []
        self.complete_tick: int | None = None
        self._settled_ticks = 0
        self._settle_ticks_needed = int(np.ceil(
            config.settle_time / config.sampling_time - 1e-9))  # 1e-9: float noise in T ratios

    @property
    def active_waypoint(self) -> np.ndarray:
        """w_j, m."""
        return self.config.waypoints[self.active_index]

    @property
    def is_final(self) -> bool:
        """True once w_q is the active waypoint."""
        return self.active_index == len(self.config.waypoints) - 1

    @property
    def complete(self) -> bool:
        return self.complete_tick is not None

    def judge(self, k: int, position: np.ndarray, velocity: np.ndarray) -> bool:
        """Apply eq. 19 to the state of tick ``k``; return True when w_j was detected now."""
        inside = bool(np.linalg.norm(np.asarray(position) - self.active_waypoint)
                      <= self.config.detection_radius)
        detected = inside and len(self.detection_ticks) == self.active_index
        if detected:
            self.detection_ticks.append(k)
            if not self.is_final:
                self.active_index += 1
        if self.is_final and inside and len(self.detection_ticks) == len(self.config.waypoints):
            slow = float(np.linalg.norm(velocity)) < self.config.settle_speed
            self._settled_ticks = self._settled_ticks + 1 if slow else 0
            if self.complete_tick is None and self._settled_ticks > self._settle_ticks_needed:
                self.complete_tick = k
        else:
            self._settled_ticks = 0
        return detected
