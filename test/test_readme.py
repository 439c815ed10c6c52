"""The paper config stays true to the code's parameter schemas (the docs: test_docs.py)."""

from __future__ import annotations

from mission_runner.mission_config import MissionConfig
from quad_common.params import load_params_file, node_values
from quad_sim.sim_run_params import SIM_NODE_PARAMS
from smc_guidance.attitude_pd import ATTITUDE_NODE_PARAMS
from smc_guidance.guidance_factory import GUIDANCE_NODE_PARAMS
from waypoint_manager.mission_progress import WAYPOINT_NODE_PARAMS


def test_paper_config_sets_every_parameter_to_its_paper_default(repo_root):
    path = repo_root / 'config/paper_mission.yaml'
    nodes = load_params_file(path)
    for node, specs in (('quad_sim_node', SIM_NODE_PARAMS),
                        ('waypoint_manager_node', WAYPOINT_NODE_PARAMS),
                        ('smc_guidance_node', GUIDANCE_NODE_PARAMS),
                        ('attitude_pd_node', ATTITUDE_NODE_PARAMS)):
        values = node_values(nodes, node)
        for spec in specs:
            assert spec.name in values, f'{node}.{spec.name} missing from {path.name}'
            assert values[spec.name] == spec.default, f'{node}.{spec.name}'
    MissionConfig.from_file(path)  # and the whole file validates
