"""Shared fixtures: the paper's plant (Table 1, Section 4.1 wind) as configured in the YAML."""

from pathlib import Path

import pytest
from quad_common.params import load_params_file, node_values
from quad_sim.plant_params import PlantConfig

PAPER_MISSION = Path(__file__).resolve().parents[3] / 'config' / 'paper_mission.yaml'


@pytest.fixture
def paper_values() -> dict:
    """quad_sim_node's parameters from config/paper_mission.yaml (its section plus /**)."""
    return node_values(load_params_file(PAPER_MISSION), 'quad_sim_node')


@pytest.fixture
def paper_config(paper_values) -> PlantConfig:
    return PlantConfig.from_params(paper_values)
