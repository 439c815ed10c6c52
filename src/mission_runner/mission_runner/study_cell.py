"""
One cell of a study: a mission config plus the study switches, and the chunk it flies.

A :class:`Study` is what one set of seeds flies: a parameter file (already loaded, so a task
sent to a remote Dask worker carries it whole and needs no file there) and the switches of
``monte_carlo``: ``wind_scale`` multiplies the plant's wind truncation bounds F^d_min,
F^d_max by X and its standard deviation by X (covariance by X^2) while the guidance keeps its
design bounds (``disturbance_force_*``, so delta_d of the band, eq. 18, is the design one);
``wind_model`` replaces ``quad_sim_node.wind_model``; ``controller`` replaces
``smc_guidance_node.controller`` (``smc``, the paper's law, or ``pid``, the cascaded PID
baseline); ``kernel`` says how the batch flies its attitude steps (``compiled``, the default,
or ``numpy``, the reference: the same flights). :func:`fly` is the one call into the batch loop
(:class:`mission_runner.batch_loop.BatchClosedLoop`): mission i of a chunk equals the offline
runner's flight with ``--seed seeds[i]`` bit for bit.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any, Mapping

from mission_runner.batch_loop import (
    AXIS_METRICS, BatchClosedLoop, SCALAR_METRICS, WAYPOINT_METRICS)
from mission_runner.mission_config import GUIDANCE_NODE, MissionConfig, PLANT_NODE
import numpy as np
from quad_common.params import load_params_file, node_values
from quad_sim.sim_run_params import SimRunConfig

CONTROLLERS = ('smc', 'pid')
AXES = ('x', 'y', 'z')


@dataclasses.dataclass(frozen=True)
class Study:
    """What to fly: a config file and how the Monte Carlo departs from it."""

    config: Path
    wind_model: str | None = None    # None: the config's
    wind_scale: float = 1.0
    max_duration: float | None = None   # s of sim time; None: the config's max_duration
    controller: str | None = None    # None: the config's smc_guidance_node.controller
    parameters: Mapping[str, Mapping[str, Any]] | None = None  # the loaded file; None: read it
    kernel: str = 'compiled'         # how the batch flies its steps (batch_loop.KERNELS)

    def nodes(self) -> Mapping[str, Mapping[str, Any]]:
        """Return the parameter file's sections (``{node: {parameter: value}}``)."""
        return self.parameters if self.parameters is not None else load_params_file(self.config)

    def duration_s(self) -> float:
        """Sim time (s) after which an unfinished mission counts as failed."""
        if self.max_duration is not None:
            return self.max_duration
        values = node_values(self.nodes(), PLANT_NODE)
        return SimRunConfig.from_params(values, PLANT_NODE).max_duration_ns / 1e9

    def mission(self) -> MissionConfig:
        """
        Return the mission with the plant's wind model and scale applied.

        Raises ConfigError.
        """
        mission = MissionConfig.from_nodes(self.nodes(), self.config)
        plant = mission.plant
        x = self.wind_scale
        plant = dataclasses.replace(
            plant, wind_model=self.wind_model or plant.wind_model,
            wind_force_min=tuple(x * f for f in plant.wind_force_min),
            wind_force_max=tuple(x * f for f in plant.wind_force_max),
            wind_covariance=tuple(x * x * c for c in plant.wind_covariance))
        mission = dataclasses.replace(mission, plant=plant)
        setup = getattr(mission, 'guidance_setup', None)
        if self.controller is not None and setup is not None:
            mission = dataclasses.replace(
                mission, guidance_setup=dataclasses.replace(setup, controller=self.controller))
        return mission

    def controller_name(self, mission: MissionConfig) -> str:
        """Return the controller flown: the option, else the config's choice."""
        setup = getattr(mission, 'guidance_setup', None)
        return setup.controller if setup is not None else (self.controller or 'smc')

    def guidance(self, mission: MissionConfig, n: int) -> Any | None:
        """Return the batched law for ``n`` missions; None: the mission's own choice."""
        if getattr(mission, 'guidance_setup', None) is not None or self.controller in (
                None, 'smc'):
            return None
        from smc_guidance.cascaded_pid import BatchedCascadedPid, PidConfig
        values = node_values(self.nodes(), GUIDANCE_NODE)
        return BatchedCascadedPid(PidConfig.from_params(values, GUIDANCE_NODE), n)


def fly(study: Study, seeds: list[int]) -> dict[str, np.ndarray]:
    """Fly ``seeds`` as one batch in this process; per-mission metrics (seed order)."""
    mission = study.mission()
    loop = BatchClosedLoop(mission, seeds, study.guidance(mission, len(seeds)), study.kernel)
    loop.run(study.duration_s())
    return loop.results()


def metric_columns(results: dict[str, np.ndarray]) -> dict[str, tuple[np.ndarray, str]]:
    """
    Every per-mission metric as one column (name -> (values (N,), unit)).

    Per-axis metrics become ``<name>_x`` .. ``_z``, per-waypoint ones ``<name>_w1`` ...
    """
    columns = {name: (results[name].astype(float), unit)
               for name, unit in SCALAR_METRICS.items()}
    for name, unit in AXIS_METRICS.items():
        for i, axis in enumerate(AXES):
            columns[f'{name}_{axis}'] = (results[name][:, i].astype(float), unit)
    for name, unit in WAYPOINT_METRICS.items():
        for j in range(results[name].shape[1]):
            columns[f'{name}_w{j + 1}'] = (results[name][:, j].astype(float), unit)
    return columns
