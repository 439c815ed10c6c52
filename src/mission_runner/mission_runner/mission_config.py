"""
The whole mission's configuration: every node's section of one ROS 2 parameter file.

Each section is validated by its own package's schema; the rules that span nodes (one
sampling time, one attitude rate, ticks on attitude steps) are checked here, once.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
import difflib
import math
from pathlib import Path
from typing import Any, Mapping

from quad_common.params import (
    ConfigError, load_params_file, node_values, require_multiple, seconds_to_ns,
    WILDCARD_NODE)
from quad_sim.measurement_params import MeasurementConfig
from quad_sim.plant_params import PlantConfig
from quad_sim.sim_run_params import SIM_NODE_PARAMS, SimRunConfig
from smc_guidance.attitude_pd import ATTITUDE_NODE_PARAMS, AttitudeConfig, AttitudeNodeConfig
from smc_guidance.guidance_factory import GUIDANCE_NODE_PARAMS, GuidanceSetup
from smc_guidance.guidance_params import GuidanceConfig
from waypoint_manager.mission_progress import WAYPOINT_NODE_PARAMS
from waypoint_manager.waypoint_sequence import WaypointConfig

PLANT_NODE = 'quad_sim_node'
WAYPOINT_NODE = 'waypoint_manager_node'
GUIDANCE_NODE = 'smc_guidance_node'
ATTITUDE_NODE = 'attitude_pd_node'
NODE_PARAMETERS: dict[str, frozenset[str]] = {
    node: frozenset(spec.name for spec in specs)
    for node, specs in ((PLANT_NODE, SIM_NODE_PARAMS), (WAYPOINT_NODE, WAYPOINT_NODE_PARAMS),
                        (GUIDANCE_NODE, GUIDANCE_NODE_PARAMS),
                        (ATTITUDE_NODE, ATTITUDE_NODE_PARAMS))}
"""The parameters each node of the mission declares (its schema's names)."""
ROS_PARAMETERS = frozenset({'use_sim_time', 'qos_overrides'})
"""Keys every rclpy node accepts besides its own: sim time, and rclpy's QoS overrides."""


def unknown_key_error(path: str | Path, section: str, key: str, known: frozenset[str]
                      ) -> ConfigError:
    """Return the one-line error for ``key`` of ``section``, naming the nearest known name."""
    nearest = difflib.get_close_matches(key, sorted(known), n=1, cutoff=0.6)
    hint = f' (did you mean {nearest[0]!r}?)' if nearest else ''
    shown = key if key.isprintable() else repr(key)   # the message stays one line
    return ConfigError(f'{path}: {section}.{shown}: unknown parameter{hint}')


def check_known_keys(nodes: Mapping[str, Mapping[str, Any]], path: str | Path) -> None:
    """
    Raise :class:`ConfigError` for the first key no node of the mission declares.

    A node's section may hold its own parameters and the ROS ones (``use_sim_time``,
    ``qos_overrides``); the shared ``/**`` section those of any of the four nodes. Sections
    of other nodes (a recorder, an external plant) are theirs to check.
    """
    every = frozenset().union(*NODE_PARAMETERS.values()) | ROS_PARAMETERS
    for section, values in nodes.items():
        if section == WILDCARD_NODE:
            known = every
        elif section in NODE_PARAMETERS:
            known = NODE_PARAMETERS[section] | ROS_PARAMETERS
        else:
            continue
        for key in values:
            if key not in known:
                raise unknown_key_error(path, section, str(key), known)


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
    """
    Validated configuration of the four nodes, plus the guidance period in ns.

    ``measurement`` is what the simulator's ``/quad/pose``, ``/quad/twist`` and
    ``/quad/odometry`` add to the true state, every ``observation_period_ns`` (None: T) for
    the first two (:mod:`quad_sim.measurement`).
    """

    plant: PlantConfig
    waypoints: WaypointConfig
    guidance: GuidanceConfig
    attitude: AttitudeConfig
    sampling_period_ns: int
    guidance_setup: GuidanceSetup | None = None  # the controller choice (smc/pid) and both configs
    measurement: MeasurementConfig = MeasurementConfig()   # default: the true state, all off
    observation_period_ns: int | None = None     # /quad/pose and /quad/twist; None: T

    @property
    def observation_ns(self) -> int:
        """Return the observation period (ns): ``observation_period_ns``, or T when None."""
        return self.observation_period_ns or self.sampling_period_ns

    @classmethod
    def from_file(cls, path: str | Path, seed: int | None = None) -> 'MissionConfig':
        """Load and validate ``path``; ``seed`` overrides quad_sim_node's ``seed``."""
        return cls.from_nodes(load_params_file(path), path, seed)

    @classmethod
    def from_nodes(cls, nodes: Mapping[str, Mapping[str, Any]], path: str | Path,
                   seed: int | None = None) -> 'MissionConfig':
        """Validate a loaded parameter file (``path`` names it in errors); see from_file."""
        check_known_keys(nodes, path)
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
        measurement = MeasurementConfig.from_params(plant_values, PLANT_NODE)
        run = SimRunConfig.from_params(plant_values, PLANT_NODE)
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
        return cls(plant, waypoints, guidance, attitude, period_ns, setup, measurement,
                   run.observation_period_ns)
