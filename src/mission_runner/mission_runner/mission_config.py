"""
The whole mission's configuration: every node's section of one ROS 2 parameter file.

Each section is validated by its own package's schema; the rules that span nodes (one
sampling time, one attitude rate, ticks on attitude steps) are checked here, once.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import math
from pathlib import Path

from quad_common.params import (
    ConfigError, load_params_file, node_values, require_multiple, seconds_to_ns)
from quad_sim.plant_params import PlantConfig
from quad_sim.sim_run_params import SimRunConfig
from smc_guidance.attitude_pd import AttitudeConfig, AttitudeNodeConfig
from smc_guidance.guidance_factory import GuidanceSetup
from smc_guidance.guidance_params import GuidanceConfig
from waypoint_manager.waypoint_sequence import WaypointConfig

PLANT_NODE = 'quad_sim_node'
WAYPOINT_NODE = 'waypoint_manager_node'
GUIDANCE_NODE = 'smc_guidance_node'
ATTITUDE_NODE = 'attitude_pd_node'


def config_max_duration_s(path: str | Path) -> float:
    """
    ``quad_sim_node.max_duration`` of the parameter file ``path`` (s of sim time).

    Where the graph stops an unfinished mission, and so the default of the offline tools.
    """
    values = node_values(load_params_file(path), PLANT_NODE)
    return SimRunConfig.from_params(values, PLANT_NODE).max_duration_ns / 1e9


def add_max_duration_option(parser: argparse.ArgumentParser) -> None:
    """``--max-duration S`` of the offline tools; None when not given (the config's)."""
    parser.add_argument('--max-duration', type=float, default=None,
                        help='sim time (s) after which an unfinished mission counts as failed '
                             "(default: the config's quad_sim_node.max_duration, as in the graph)")


def check_max_duration_option(parser: argparse.ArgumentParser, value: float | None) -> None:
    """One line naming ``--max-duration`` (``parser.error``) unless it is None or positive."""
    if value is not None and (not math.isfinite(value) or value <= 0.0):
        parser.error(f'--max-duration: expected a positive number of seconds, got {value}')


@dataclass(frozen=True)
class MissionConfig:
    """Validated configuration of the four nodes, plus the guidance period in ns."""

    plant: PlantConfig
    waypoints: WaypointConfig
    guidance: GuidanceConfig
    attitude: AttitudeConfig
    sampling_period_ns: int
    guidance_setup: GuidanceSetup | None = None  # the controller choice (smc/pid) and both configs

    @classmethod
    def from_file(cls, path: str | Path, seed: int | None = None) -> 'MissionConfig':
        """Load and validate ``path``; ``seed`` overrides quad_sim_node's ``seed``."""
        nodes = load_params_file(path)
        plant_values = node_values(nodes, PLANT_NODE)
        if seed is not None:
            plant_values['seed'] = seed
        plant = PlantConfig.from_params(plant_values, PLANT_NODE)
        waypoints = WaypointConfig.from_params(node_values(nodes, WAYPOINT_NODE), WAYPOINT_NODE)
        setup = GuidanceSetup.from_params(node_values(nodes, GUIDANCE_NODE), GUIDANCE_NODE)
        guidance = setup.smc
        # The node settings of the simulator and the PD (run, failsafe, lockstep) are validated
        # too, so that --check vouches for every node's file; only the PD's gains fly here.
        attitude = AttitudeNodeConfig.from_params(node_values(nodes, ATTITUDE_NODE),
                                                  ATTITUDE_NODE).pd
        SimRunConfig.from_params(plant_values, PLANT_NODE)
        period_ns = seconds_to_ns(guidance.sampling_time)
        if seconds_to_ns(waypoints.sampling_time) != period_ns:
            raise ConfigError(f'{WAYPOINT_NODE}.sampling_time: expected the guidance sampling '
                              f'time {guidance.sampling_time:g} s, '
                              f'got {waypoints.sampling_time:g} s')
        if seconds_to_ns(1.0 / attitude.attitude_rate) != plant.attitude_step_ns:
            raise ConfigError(f'{ATTITUDE_NODE}.attitude_rate: expected the plant attitude rate '
                              f'{1e9 / plant.attitude_step_ns:g} Hz, '
                              f'got {attitude.attitude_rate:g} Hz')
        require_multiple(f'{GUIDANCE_NODE}.sampling_time', period_ns,
                         'the attitude step', plant.attitude_step_ns)
        return cls(plant, waypoints, guidance, attitude, period_ns, setup)
