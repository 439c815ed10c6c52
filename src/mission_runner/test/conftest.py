"""Shared fixture: the paper's mission config as YAML data."""

from pathlib import Path

import pytest
import yaml

PAPER_MISSION = Path(__file__).resolve().parents[3] / 'config' / 'paper_mission.yaml'


@pytest.fixture(scope='session')
def paper_sections() -> dict:
    """
    config/paper_mission.yaml as YAML data, ``{node: {'ros__parameters': {...}}}``.

    Tests that change it change a deep copy.
    """
    return yaml.safe_load(PAPER_MISSION.read_text())
