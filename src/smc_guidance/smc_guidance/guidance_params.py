"""Parameters of the SMC guidance (Table 2, Section 3) as a schema and a validated config."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
from quad_common.params import ConfigError, ParamSpec, resolve
from quad_common.shared_params import GRAVITY, SAMPLING_TIME

GUIDANCE_PARAMS: tuple[ParamSpec, ...] = (
    SAMPLING_TIME,
    GRAVITY,
    ParamSpec('mass', 1.0, 'kg', 'model mass m used by eqs. 5, 11, 15 and 16', 'Table 1',
              minimum=0.0, exclusive_minimum=True, maximum=1.0e4),
    ParamSpec('disturbance_force_min', [-0.2, -0.2, -0.15], 'N',
              'lower bound F^d_min of the disturbance force (eq. 3)', 'Table 2', length=3),
    ParamSpec('disturbance_force_max', [0.2, 0.2, 0.15], 'N',
              'upper bound F^d_max of the disturbance force (eq. 3)', 'Table 2', length=3),
    ParamSpec('convergence_steps', [60, 60, 60], 'samples of T',
              'time of convergence tau of the reaching law per axis (eq. 21)', 'Table 2',
              kind=int, length=3, minimum=1, maximum=1.0e7),
    ParamSpec('yaw_reference', 0.0, 'rad', 'heading of the attitude setpoint (Section 3.5)',
              'ours', minimum=-np.pi, maximum=np.pi),
    ParamSpec('control_input_limit', [0.0, 0.0, 0.0], 'm/s^2',
              'bound on |u_i| per axis, 0 = no bound on that axis (Fig. 8)', 'ours (off)',
              length=3, minimum=0.0),
    ParamSpec('max_tilt', 0.0, 'rad', 'bound on the tilt of F_bar from vertical, 0 = no bound',
              'ours (off)', minimum=0.0, maximum=np.pi / 2),
    ParamSpec('thrust_min', 0.0, 'N', 'lower bound on |F_bar| (0 = none)', 'ours (off)',
              minimum=0.0),
    ParamSpec('thrust_max', 0.0, 'N', 'upper bound on |F_bar|, 0 = no bound', 'ours (off)',
              minimum=0.0),
)


@dataclass(frozen=True)
class GuidanceConfig:
    """Validated guidance parameters; vectors are numpy arrays in S_G."""

    sampling_time: float
    gravity: float
    mass: float
    disturbance_force_min: np.ndarray
    disturbance_force_max: np.ndarray
    convergence_steps: np.ndarray
    yaw_reference: float
    control_input_limit: np.ndarray
    max_tilt: float
    thrust_min: float
    thrust_max: float

    @classmethod
    def from_params(cls, values: Mapping[str, Any], owner: str = 'smc_guidance_node'
                    ) -> 'GuidanceConfig':
        """Validate ``values`` (defaults filled in) and the cross-parameter rules."""
        v = resolve(GUIDANCE_PARAMS, values, owner)
        f_min = np.array(v['disturbance_force_min'])
        f_max = np.array(v['disturbance_force_max'])
        if np.any(f_min > f_max):
            raise ConfigError(f'{owner}.disturbance_force_min: expected <= disturbance_force_max '
                              f'on every axis, got {list(f_min)} > {list(f_max)}')
        if v['thrust_max'] > 0.0 and v['thrust_min'] > v['thrust_max']:
            raise ConfigError(f"{owner}.thrust_min: expected <= thrust_max "
                              f"({v['thrust_max']:g} N), got {v['thrust_min']:g} N")
        return cls(
            sampling_time=v['sampling_time'], gravity=v['gravity'], mass=v['mass'],
            disturbance_force_min=f_min, disturbance_force_max=f_max,
            convergence_steps=np.array(v['convergence_steps'], dtype=int),
            yaw_reference=v['yaw_reference'],
            control_input_limit=np.array(v['control_input_limit']),
            max_tilt=v['max_tilt'], thrust_min=v['thrust_min'], thrust_max=v['thrust_max'])
