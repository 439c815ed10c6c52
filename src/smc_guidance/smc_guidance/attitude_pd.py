"""
Saturated attitude PD inner loop (Section 4.1): torques from the quaternion error and rates.

torque = sat(K_p e - K_d omega), with e the rotation (rad, body frame) that takes the
measured attitude to the setpoint and omega the body rates (rad/s); each body axis is
saturated at ``torque_limit`` (N m). The thrust setpoint (N) passes through unchanged.
Attitudes (4,) and rates (3,), or batches (N, 4) and (N, 3) with the same float operations
per row.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from quad_common.params import ConfigError, ParamSpec, resolve, seconds_to_ns
from quad_common.rotations import quat_conjugate, quat_multiply, yaw_quaternion
from quad_common.shared_params import ATTITUDE_RATE, LOCKSTEP, PEER_TIMEOUT, SAMPLING_TIME
from smc_guidance.compiled_pd import pd_torque

ATTITUDE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('kp', 40.0, 'N m/rad', 'proportional gain K_p', 'Section 4.1',
              minimum=0.0, exclusive_minimum=True, maximum=1.0e4),
    ParamSpec('kd', 2.0, 'N m s/rad', 'derivative gain K_d', 'Section 4.1',
              minimum=0.0, maximum=1.0e4),
    ParamSpec('torque_limit', [1.0, 1.0, 0.1], 'N m', 'saturation of the torque per body axis',
              'ours', length=3, minimum=0.0, exclusive_minimum=True),
    ATTITUDE_RATE,
)


@dataclass(frozen=True)
class AttitudeConfig:
    """Validated PD gains and limits."""

    kp: float
    kd: float
    torque_limit: np.ndarray
    attitude_rate: float

    @classmethod
    def from_params(cls, values: Mapping[str, Any], owner: str = 'attitude_pd_node'
                    ) -> 'AttitudeConfig':
        v = resolve(ATTITUDE_PARAMS, values, owner)
        return cls(v['kp'], v['kd'], np.array(v['torque_limit']), v['attitude_rate'])


def attitude_error(attitude: np.ndarray, setpoint: np.ndarray) -> np.ndarray:
    """
    Rotation vector (rad, body frame) from ``attitude`` to ``setpoint`` ([x, y, z, w]).

    e = 2 sign(w_e) vec(q_e) with q_e = q^-1 * q_d: exact for small errors, and always
    the short way round.
    """
    q_e = quat_multiply(quat_conjugate(attitude), setpoint)
    return np.where(q_e[..., 3:] >= 0.0, 2.0, -2.0) * q_e[..., :3]


def level_attitude(attitude: np.ndarray) -> np.ndarray:
    """Return the level attitude ([x, y, z, w]: zero roll, pitch) with ``attitude``'s heading."""
    x, y, z, w = attitude
    return yaw_quaternion(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


FAILSAFE_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('setpoint_timeout', 0.5, 's',
              'sim time without fresh setpoints after which the PD holds a level attitude at '
              'hover_thrust (real-time mode; lockstep waits instead)',
              'ours, as PX4 offboard mode (0.5 s)', minimum=0.0, exclusive_minimum=True,
              maximum=60.0),
    ParamSpec('hover_thrust', 9.81, 'N', 'thrust of the failsafe hold: m g of Table 1',
              'Table 1', minimum=0.0, maximum=1.0e3),
    ParamSpec('setpoint_latency_warning', 0.03, 's',
              "sim time from a setpoint's stamp to the first state it is applied to above "
              'which the PD warns (real-time mode; offline the paper mission fails at 60 ms)',
              'ours, scripts/latency_margin.py', minimum=0.0, maximum=60.0),
)

ATTITUDE_NODE_PARAMS = (ATTITUDE_PARAMS + FAILSAFE_PARAMS
                        + (SAMPLING_TIME, LOCKSTEP, PEER_TIMEOUT))
"""attitude_pd_node's parameters: the PD's, its failsafe hold, the tick period, lockstep and
the peer timeout."""


@dataclass(frozen=True)
class AttitudeNodeConfig:
    """The PD's config plus when the node must wait for fresh setpoints."""

    pd: AttitudeConfig
    period_ns: int   # guidance ticks: in lockstep the PD waits for setpoints stamped there
    lockstep: bool
    peer_timeout: float  # wall s
    setpoint_timeout_ns: int  # sim time
    hover_thrust: float  # N
    setpoint_latency_warning_ns: int  # sim time

    @classmethod
    def from_params(cls, values: Mapping[str, Any], owner: str = 'attitude_pd_node'
                    ) -> 'AttitudeNodeConfig':
        v = resolve(FAILSAFE_PARAMS + (SAMPLING_TIME, LOCKSTEP, PEER_TIMEOUT), values, owner)
        if v['setpoint_timeout'] <= v['sampling_time']:
            raise ConfigError(f"{owner}.setpoint_timeout: expected > sampling_time "
                              f"({v['sampling_time']:g} s: setpoints come once a tick), got "
                              f"{v['setpoint_timeout']:g} s")
        return cls(AttitudeConfig.from_params(values, owner), seconds_to_ns(v['sampling_time']),
                   v['lockstep'], v['peer_timeout'], seconds_to_ns(v['setpoint_timeout']),
                   v['hover_thrust'], seconds_to_ns(v['setpoint_latency_warning']))


class AttitudePD:
    """The saturated PD law; stateless apart from its configuration."""

    def __init__(self, config: AttitudeConfig) -> None:
        self.config = config
        self._limit_array = np.ascontiguousarray(config.torque_limit, dtype=float)

    def torque(self, attitude: np.ndarray, body_rates: np.ndarray,
               setpoint: np.ndarray) -> np.ndarray:
        """
        Return the body torque command, N m.

        For measured attitude, body rates (rad/s) and attitude setpoint.

        One attitude (4,) or a batch (N, 4) with rates (N, 3) and setpoints (N, 4). One
        attitude runs the compiled law (:func:`smc_guidance.compiled_pd.pd_torque`), with
        the float operations of a batch row.
        """
        c = self.config
        if np.ndim(attitude) == 1:
            return self._torque_one(attitude, body_rates, setpoint)
        raw = c.kp * attitude_error(attitude, setpoint) - c.kd * np.asarray(body_rates)
        return np.clip(raw, -c.torque_limit, c.torque_limit)

    def _torque_one(self, attitude: np.ndarray, body_rates: np.ndarray,
                    setpoint: np.ndarray) -> np.ndarray:
        """:meth:`torque` for one attitude: the compiled law of :mod:`smc_guidance.compiled_pd`."""
        c = self.config
        out = np.empty(3)
        pd_torque(np.asarray(attitude, dtype=float), np.asarray(body_rates, dtype=float),
                  np.asarray(setpoint, dtype=float), c.kp, c.kd, self._limit_array, out)
        return out
