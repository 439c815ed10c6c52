"""
Parameters of ``quad_sim_node``: the vehicle of Table 1, the wind of Section 4.1, our rates.

``PLANT_PARAMS`` is the schema (one :class:`ParamSpec` per parameter, defaults = the paper's
values as in ``config/paper_mission.yaml``); :meth:`PlantConfig.from_params` validates a set of
values against it and checks the rules that involve several parameters, once.

Three switches take a non-ideality of the plant out, for the ablation of Assumption 1
(``scripts/inner_loop_study.py``); each is off by default (the full plant):
``motor_time_constant: 0`` (no motor lag: the rotors take their commanded speed at once),
``ideal_attitude: true`` (the body takes the attitude setpoint at once and the thrust equals
its command; the plant then needs the setpoint, which only the offline runner and the batch
loop hand it, so ``quad_sim_node`` refuses it) and ``ground_contact: false`` (free flight
everywhere, also below z = 0). ``wind_period`` sets how long each wind force is held.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping

from quad_common.params import ConfigError, ParamSpec, require_multiple, resolve, seconds_to_ns
from quad_common.shared_params import ATTITUDE_RATE, GRAVITY
from quad_sim.wind import WIND_MODELS

MIN_PHYSICS_RATE = 1000.0  # Hz; the ground contact and the motor lag need steps <= 1 ms
MAX_PHYSICS_RATE = 1.0e6   # Hz; a step of 1 us, still a whole number of ns
MAX_WIND_PERIOD = 3600.0   # s; a wind held longer is a constant wind for any mission
RPM_TO_RAD_PER_S = 2.0 * math.pi / 60.0

PLANT_PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec('mass', 1.0, 'kg', 'vehicle mass m (eq. 1)', 'Table 1',
              minimum=0.0, exclusive_minimum=True),
    ParamSpec('inertia', [0.0171, 0.0171, 0.0286], 'kg m^2', 'diagonal of the inertia matrix J',
              'Table 1', length=3, minimum=0.0, exclusive_minimum=True),
    ParamSpec('arm_length', 0.2, 'm', 'frame radius l, rotor to centre of mass, "plus" layout',
              'Table 1', minimum=0.0, exclusive_minimum=True),
    ParamSpec('motor_time_constant', 0.01, 's',
              'first-order motor-drive lag tau; 0 = no lag (ablation), else >= the physics step',
              'Table 1', minimum=0.0),
    ParamSpec('max_rotor_speed', 10000.0, 'rpm', 'motor maximum speed omega_max', 'Table 1',
              minimum=0.0, exclusive_minimum=True),
    ParamSpec('thrust_coefficient', 3.13e-5, 'N s^2', 'k_f: rotor thrust k_f omega^2',
              'Table 1', minimum=0.0, exclusive_minimum=True),
    ParamSpec('moment_coefficient', 7.5e-7, 'N m s^2', 'k_t: rotor drag moment k_t omega^2',
              'Table 1', minimum=0.0, exclusive_minimum=True),
    ParamSpec('physics_rate', 1000.0, 'Hz', 'fixed-step RK4 integration rate', 'ours',
              minimum=MIN_PHYSICS_RATE, maximum=MAX_PHYSICS_RATE),
    ParamSpec('wind_force_min', [-0.2, -0.2, -0.15], 'N',
              'lower truncation bound F^d_min of the wind force (eq. 3), each <= 0', 'Table 2',
              length=3),
    ParamSpec('wind_force_max', [0.2, 0.2, 0.15], 'N',
              'upper truncation bound F^d_max of the wind force (eq. 3), each >= 0', 'Table 2',
              length=3),
    ParamSpec('wind_covariance', [0.01, 0.01, 0.005625], 'N^2',
              'diagonal of Q, covariance of the untruncated zero-mean Gaussian wind',
              'Section 4.1', length=3, minimum=0.0),
    ParamSpec('wind_period', 0.1, 's',
              'wind resampling period (zero-order hold), a whole number of attitude steps',
              'ours', minimum=0.0, exclusive_minimum=True, maximum=MAX_WIND_PERIOD),
    ParamSpec('wind_model', 'gaussian', '',
              'wind model inside the bounds: gaussian (truncated Gaussian redrawn every '
              'wind_period), gust (uniform constant levels, each held 10 s), slow (mean of '
              '3 sinusoids, periods 60/37/23 s, random phases)',
              'Section 4.1 (gaussian); ours', kind=str, choices=WIND_MODELS),
    ParamSpec('seed', 0, '', 'wind random seed (numpy PCG64)', 'ours', kind=int, minimum=0),
    ParamSpec('initial_position', [0.0, 0.0, 0.0], 'm',
              'start position r_G (world ENU), at rest; z >= 0 (ground at z = 0)',
              'Section 4.2', length=3),
    ParamSpec('initial_yaw', 0.0, 'rad', 'start heading about world z', 'ours'),
    ParamSpec('ideal_attitude', False, '',
              'true: the body takes the attitude setpoint at once and the thrust equals its '
              'command (Assumption 1; ablation, offline only: quad_sim_node refuses it)',
              'ours', kind=bool),
    ParamSpec('ground_contact', True, '',
              'false: no ground at z = 0, free flight everywhere (ablation)', 'ours', kind=bool),
    ATTITUDE_RATE,
    GRAVITY,
)

Vector3 = tuple[float, float, float]


@dataclass(frozen=True)
class PlantConfig:
    """Validated plant parameters in SI units; times as integer nanoseconds."""

    mass: float                     # kg
    inertia: Vector3                # kg m^2, diagonal of J
    arm_length: float               # m
    motor_time_constant: float      # s, 0 = no motor lag
    max_rotor_speed: float          # rad/s (the parameter is in rpm)
    thrust_coefficient: float       # N s^2
    moment_coefficient: float       # N m s^2
    gravity: float                  # m/s^2
    physics_step_ns: int            # ns, 1 / physics_rate
    attitude_step_ns: int           # ns, 1 / attitude_rate, a multiple of physics_step_ns
    wind_period_ns: int             # ns, a multiple of attitude_step_ns
    wind_force_min: Vector3         # N
    wind_force_max: Vector3         # N
    wind_covariance: Vector3        # N^2
    seed: int
    initial_position: Vector3       # m
    initial_yaw: float              # rad
    wind_model: str = 'gaussian'    # one of quad_sim.wind.WIND_MODELS
    ideal_attitude: bool = False    # the body takes the setpoint at once, thrust = command
    ground_contact: bool = True     # False: free flight below z = 0 too

    @classmethod
    def from_params(cls, values: Mapping[str, Any], owner: str = 'quad_sim_node') -> PlantConfig:
        """
        Validate ``values`` (name -> value; defaults fill the gaps) into a config.

        Raises :class:`ConfigError` with a one-line message naming the parameter.
        """
        p = resolve(PLANT_PARAMS, values, owner)
        _check_wind_bounds(p['wind_force_min'], p['wind_force_max'], owner)
        if p['initial_position'][2] < 0.0:
            raise ConfigError(f'{owner}.initial_position: expected z >= 0 (the ground is at '
                              f"z = 0), got {p['initial_position']!r}")
        max_rotor_speed = p['max_rotor_speed'] * RPM_TO_RAD_PER_S
        # a product, not ** 2: a huge speed then gives inf instead of raising OverflowError
        max_thrust = 4.0 * p['thrust_coefficient'] * max_rotor_speed * max_rotor_speed
        weight = p['mass'] * p['gravity']
        if max_thrust <= weight:
            raise ConfigError(f'{owner}.max_rotor_speed: expected 4 k_f omega_max^2 '
                              f'({max_thrust:g} N) > m g ({weight:g} N) so the vehicle can '
                              f"hover, got {p['max_rotor_speed']!r} rpm")
        physics_step_ns = seconds_to_ns(1.0 / p['physics_rate'])
        tau = p['motor_time_constant']
        if tau > 0.0 and tau * 1e9 < physics_step_ns - 0.5:   # below the step, to the ns
            # explicit RK4 on w_dot = -w / tau is stable only for step / tau < 2.79
            raise ConfigError(f'{owner}.motor_time_constant: expected 0 (no lag) or at least '
                              f'the physics step ({physics_step_ns * 1e-9:g} s), got {tau!r} s')
        attitude_step_ns = seconds_to_ns(1.0 / p['attitude_rate'])
        wind_period_ns = seconds_to_ns(p['wind_period'])
        require_multiple(f'{owner}.attitude_rate period', attitude_step_ns,
                         'the physics_rate period', physics_step_ns)
        require_multiple(f'{owner}.wind_period', wind_period_ns,
                         'the attitude_rate period', attitude_step_ns)
        return cls(
            mass=p['mass'], inertia=tuple(p['inertia']), arm_length=p['arm_length'],
            motor_time_constant=p['motor_time_constant'], max_rotor_speed=max_rotor_speed,
            thrust_coefficient=p['thrust_coefficient'],
            moment_coefficient=p['moment_coefficient'], gravity=p['gravity'],
            physics_step_ns=physics_step_ns, attitude_step_ns=attitude_step_ns,
            wind_period_ns=wind_period_ns, wind_force_min=tuple(p['wind_force_min']),
            wind_force_max=tuple(p['wind_force_max']),
            wind_covariance=tuple(p['wind_covariance']), seed=p['seed'],
            initial_position=tuple(p['initial_position']), initial_yaw=p['initial_yaw'],
            wind_model=p['wind_model'], ideal_attitude=p['ideal_attitude'],
            ground_contact=p['ground_contact'])


def _check_wind_bounds(low: list[float], high: list[float], owner: str) -> None:
    """Eq. 3 bounds: F^d_min <= F^d_max per axis, and 0 inside (the wind is zero-mean)."""
    if any(lo > hi for lo, hi in zip(low, high)):
        raise ConfigError(f'{owner}.wind_force_min: expected each element <= wind_force_max '
                          f'{high!r}, got {low!r}')
    if any(lo > 0.0 for lo in low):
        raise ConfigError(f'{owner}.wind_force_min: expected each element <= 0 (the wind is '
                          f'zero-mean), got {low!r}')
    if any(hi < 0.0 for hi in high):
        raise ConfigError(f'{owner}.wind_force_max: expected each element >= 0 (the wind is '
                          f'zero-mean), got {high!r}')
