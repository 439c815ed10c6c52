"""
The viewer files under config/ parse and name only topics of the contract.

The example parameter file for an external plant loads.

``config/foxglove_mission.json`` (a Foxglove layout) and ``config/rviz_mission.rviz`` (an RViz 2
config, YAML) name topics as strings beginning with ``/``: a topic, or a Foxglove message path
``/topic.field...``. Every one must be in ``quad_common.topics.TOPIC_TYPES``: a view of a
topic that does not exist shows nothing, silently.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterator

import pytest
from quad_common import topics
from quad_common.params import load_params_file
import yaml

VIEWERS = ['foxglove_mission.json', 'rviz_mission.rviz']


def strings(value: Any) -> Iterator[str]:
    """Every string in a parsed JSON/YAML document, keys included."""
    if isinstance(value, str):
        yield value
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from strings(key)
            yield from strings(item)
    elif isinstance(value, list):
        for item in value:
            yield from strings(item)


def named_topics(path: Path) -> set[str]:
    text = path.read_text()
    document = json.loads(text) if path.suffix == '.json' else yaml.safe_load(text)
    return {s.split('.')[0] for s in strings(document) if s.startswith('/')}


@pytest.mark.parametrize('name', VIEWERS)
def test_viewer_config_names_only_contract_topics(repo_root: Path, name: str) -> None:
    named = named_topics(repo_root / 'config' / name)
    assert named, f'{name} names no topic'
    assert named <= set(topics.TOPIC_TYPES), f'{name}: not in the contract: ' \
        f'{sorted(named - set(topics.TOPIC_TYPES))}'
    # The mission is drawn: the reference path, the detection spheres and the vehicle.
    assert {topics.PATH, topics.MARKERS, topics.POSE} <= named, name


def test_rviz_config_fixes_the_world_frame(repo_root: Path) -> None:
    config = yaml.safe_load((repo_root / 'config/rviz_mission.rviz').read_text())
    assert config['Visualization Manager']['Global Options']['Fixed Frame'] == \
        topics.WORLD_FRAME


def test_external_plant_parameter_file_loads(repo_root: Path) -> None:
    nodes = load_params_file(repo_root / 'config/external_plant.yaml')
    assert set(nodes) == {'/**', 'smc_guidance_node', 'waypoint_manager_node'}
    overrides = nodes['/**']['qos_overrides']
    assert set(overrides) == {topics.POSE, topics.TWIST}
    for topic in (topics.POSE, topics.TWIST):
        assert overrides[topic]['subscription'] == {
            'reliability': 'reliable', 'durability': 'volatile', 'depth': 10}
