"""
The measurement model's parameters: what the guidance and the attitude PD read, off by default.

``quad_sim_node`` publishes the true state unless these say otherwise; the model itself is
:mod:`quad_sim.measurement`. Every standard deviation 0 and ``measurement_delay`` 0 (the
defaults) is today's flight, bit for bit: nothing is drawn, nothing is delayed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

from quad_common.params import ParamSpec, resolve

MAX_POSITION_STD = 100.0     # m: beyond it the measurement says nothing of a mission's metres
MAX_VELOCITY_STD = 100.0     # m/s
MAX_ATTITUDE_STD = 0.5       # rad: the small-rotation form of quad_sim.measurement holds below
MAX_BODY_RATE_STD = 100.0    # rad/s
MAX_BIAS_TIME_CONSTANT = 1.0e6   # s
MAX_DELAY = 1000             # observation periods

MEASUREMENT_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('position_noise_std', [0.0, 0.0, 0.0], 'm',
              'standard deviation per world axis of the zero-mean Gaussian white noise on the '
              'position of /quad/pose, drawn at every observation; 0 = none', 'ours',
              length=3, minimum=0.0, maximum=MAX_POSITION_STD),
    ParamSpec('velocity_noise_std', [0.0, 0.0, 0.0], 'm/s',
              'standard deviation per world axis of the zero-mean Gaussian white noise on the '
              'velocity of /quad/twist, drawn at every observation; 0 = none', 'ours',
              length=3, minimum=0.0, maximum=MAX_VELOCITY_STD),
    ParamSpec('position_bias_std', [0.0, 0.0, 0.0], 'm',
              'stationary standard deviation per world axis of a first-order Gauss-Markov bias '
              'on the position of /quad/pose (how GNSS errors wander); 0 = none', 'ours',
              length=3, minimum=0.0, maximum=MAX_POSITION_STD),
    ParamSpec('position_bias_time_constant', 60.0, 's',
              'correlation time of the position bias (exp(-dt / tc) per observation period)',
              'ours', minimum=0.0, exclusive_minimum=True, maximum=MAX_BIAS_TIME_CONSTANT),
    ParamSpec('velocity_bias_std', [0.0, 0.0, 0.0], 'm/s',
              'stationary standard deviation per world axis of a first-order Gauss-Markov bias '
              'on the velocity of /quad/twist; 0 = none', 'ours',
              length=3, minimum=0.0, maximum=MAX_VELOCITY_STD),
    ParamSpec('velocity_bias_time_constant', 60.0, 's',
              'correlation time of the velocity bias (exp(-dt / tc) per observation period)',
              'ours', minimum=0.0, exclusive_minimum=True, maximum=MAX_BIAS_TIME_CONSTANT),
    ParamSpec('measurement_delay', 0, 'observation periods',
              'delay of /quad/pose and /quad/twist: observation n carries the measurement taken '
              'at observation max(n - D, 0), stamped n (the lockstep waits on stamps)', 'ours',
              kind=int, minimum=0, maximum=MAX_DELAY),
    ParamSpec('attitude_noise_std', [0.0, 0.0, 0.0], 'rad',
              'standard deviation per body axis of the small rotation applied to the attitude of '
              "/quad/odometry (the attitude PD's input) at every attitude step; 0 = none",
              'ours', length=3, minimum=0.0, maximum=MAX_ATTITUDE_STD),
    ParamSpec('body_rate_noise_std', [0.0, 0.0, 0.0], 'rad/s',
              'standard deviation per body axis of the Gaussian white noise on the body rates '
              'of /quad/odometry at every attitude step; 0 = none', 'ours',
              length=3, minimum=0.0, maximum=MAX_BODY_RATE_STD),
)

Vector3 = tuple[float, float, float]
_OFF = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class MeasurementConfig:
    """Validated measurement settings (SI units; the delay in observation periods)."""

    position_noise_std: Vector3 = _OFF          # m
    velocity_noise_std: Vector3 = _OFF          # m/s
    position_bias_std: Vector3 = _OFF           # m
    position_bias_time_constant: float = 60.0   # s
    velocity_bias_std: Vector3 = _OFF           # m/s
    velocity_bias_time_constant: float = 60.0   # s
    delay: int = 0                              # observation periods
    attitude_noise_std: Vector3 = _OFF          # rad
    body_rate_noise_std: Vector3 = _OFF         # rad/s

    @classmethod
    def from_params(cls, values: Mapping[str, Any], owner: str = 'quad_sim_node'
                    ) -> 'MeasurementConfig':
        """Validate ``values`` (defaults fill the gaps); ConfigError, one line, on a bad one."""
        p = resolve(MEASUREMENT_PARAMS, values, owner)
        return cls(
            position_noise_std=tuple(p['position_noise_std']),
            velocity_noise_std=tuple(p['velocity_noise_std']),
            position_bias_std=tuple(p['position_bias_std']),
            position_bias_time_constant=p['position_bias_time_constant'],
            velocity_bias_std=tuple(p['velocity_bias_std']),
            velocity_bias_time_constant=p['velocity_bias_time_constant'],
            delay=p['measurement_delay'],
            attitude_noise_std=tuple(p['attitude_noise_std']),
            body_rate_noise_std=tuple(p['body_rate_noise_std']))

    @property
    def observation_on(self) -> bool:
        """Whether /quad/pose and /quad/twist differ from the true state (noise, bias, delay)."""
        return self.delay > 0 or any(any(std) for std in (
            self.position_noise_std, self.velocity_noise_std, self.position_bias_std,
            self.velocity_bias_std))

    @property
    def odometry_on(self) -> bool:
        """Whether /quad/odometry's attitude or body rates carry noise."""
        return any(self.attitude_noise_std) or any(self.body_rate_noise_std)
