"""
How ``quad_sim_node`` runs the flight: lockstep or real time, when it stops, whom it waits for.

These are the node's parameters beyond the vehicle and wind of :mod:`quad_sim.plant_params`.
"""

from __future__ import annotations

from dataclasses import dataclass
import re
from typing import Any, Mapping

from quad_common.params import ConfigError, ParamSpec, require_multiple, resolve, seconds_to_ns
from quad_common.shared_params import ATTITUDE_RATE, LOCKSTEP, PEER_TIMEOUT, SAMPLING_TIME
from quad_sim.measurement_params import MEASUREMENT_PARAMS
from quad_sim.plant_params import PLANT_PARAMS

NODE_NAME = re.compile(r'[A-Za-z_][A-Za-z0-9_]*')
"""A node's base name as rcl validates it (rmw node name rules)."""

LOOP_NODES = ['waypoint_manager_node', 'smc_guidance_node', 'attitude_pd_node']

SIM_RUN_PARAMS: tuple[ParamSpec, ...] = (
    SAMPLING_TIME,
    ParamSpec('observation_rate', 10.0, 'Hz',
              'rate of /quad/pose and /quad/twist (the guidance and the waypoint manager read '
              'them at ticks): T a whole number of its periods, each a whole number of attitude '
              'steps', 'ours (1/T: the guidance wakes only at ticks)',
              minimum=0.001, maximum=1.0e5),
    ParamSpec('clock_rate', 10.0, 'Hz',
              'rate of /clock (every node on sim time wakes for it): each period a whole number '
              'of attitude steps', 'ours (1/T: the guidance and the waypoint manager wake only '
              'at ticks; the PD and the plant act on stamps)', minimum=0.001, maximum=1.0e5),
    LOCKSTEP,
    ParamSpec('realtime_factor', 1.0, 'sim s per wall s',
              'pace of the real-time mode (lockstep false); lockstep runs as fast as it can',
              'ours', minimum=0.0, exclusive_minimum=True, maximum=1000.0),
    ParamSpec('max_duration', 120.0, 's',
              'sim time after which an unfinished mission stops and the node exits 1', 'ours',
              minimum=0.0, exclusive_minimum=True, maximum=1.0e6),
    ParamSpec('stop_on_mission_complete', True, '',
              'stop and exit 0 when /mission/status says complete (lockstep: waits for the '
              'status of every tick)', 'ours', kind=bool),
    PEER_TIMEOUT,
    ParamSpec('peer_grace_period', 30.0, 'wall s',
              'how long the run waits for a missing node (not up at start, silent or gone in '
              'flight) before it gives up and exits 3 naming it', 'ours',
              minimum=0.0, exclusive_minimum=True, maximum=3600.0),
    ParamSpec('wait_for_nodes', LOOP_NODES, '',
              'nodes that must be up, each with a matched subscription to /quad/pose and '
              '/quad/twist, before step 0 is published (they hear the first state)', 'ours',
              kind=str, length=-1),
    ParamSpec('wait_for_recorder', False, '',
              'start only once the recorder says every recorded topic is matched '
              '(/mcap_recorder/ready): no message before it is lost', 'ours', kind=bool),
)

SIM_NODE_PARAMS = PLANT_PARAMS + MEASUREMENT_PARAMS + SIM_RUN_PARAMS
"""Every parameter of quad_sim_node: the vehicle and wind, what is measured, how the run goes."""


@dataclass(frozen=True)
class SimRunConfig:
    """Validated run settings; times in integer ns."""

    sampling_period_ns: int
    observation_period_ns: int   # /quad/pose and /quad/twist
    clock_period_ns: int         # /clock
    lockstep: bool
    realtime_factor: float
    max_duration_ns: int
    stop_on_mission_complete: bool
    peer_timeout: float
    peer_grace_period: float
    wait_for_nodes: tuple[str, ...]
    wait_for_recorder: bool

    @classmethod
    def from_params(cls, values: Mapping[str, Any], owner: str = 'quad_sim_node'
                    ) -> 'SimRunConfig':
        v = resolve(SIM_RUN_PARAMS, values, owner)
        bad = [name for name in v['wait_for_nodes'] if not NODE_NAME.fullmatch(name)]
        if bad:
            raise ConfigError(f'{owner}.wait_for_nodes: expected ROS node names (letters, '
                              f'digits and _, not starting with a digit), got {bad!r}')
        if v['peer_grace_period'] < v['peer_timeout']:
            raise ConfigError(f"{owner}.peer_grace_period: expected >= peer_timeout "
                              f"({v['peer_timeout']:g} s: a missing node is named before the "
                              f"run gives up on it), got {v['peer_grace_period']:g} s")
        attitude_step_ns = seconds_to_ns(
            1.0 / resolve((ATTITUDE_RATE,), values, owner)['attitude_rate'])
        observation_ns = seconds_to_ns(1.0 / v['observation_rate'])
        clock_ns = seconds_to_ns(1.0 / v['clock_rate'])
        require_multiple(f'{owner}.observation_rate period', observation_ns,
                         'the attitude_rate period', attitude_step_ns)
        require_multiple(f'{owner}.clock_rate period', clock_ns, 'the attitude_rate period',
                         attitude_step_ns)
        sampling_ns = seconds_to_ns(v['sampling_time'])
        require_multiple(f'{owner}.sampling_time', sampling_ns,
                         'the observation_rate period (every tick state is observed)',
                         observation_ns)
        return cls(sampling_ns, observation_ns, clock_ns, v['lockstep'], v['realtime_factor'],
                   seconds_to_ns(v['max_duration']), v['stop_on_mission_complete'],
                   v['peer_timeout'], v['peer_grace_period'], tuple(v['wait_for_nodes']),
                   v['wait_for_recorder'])
