#!/usr/bin/env python3
"""
Print the parameter tables of docs/parameters.md from the nodes' parameter schemas.

The schemas in the packages are the single source of every name, unit, default and source;
``test/test_docs.py`` fails when docs/parameters.md no longer holds this output.
    python scripts/param_table.py            # print the tables
    python scripts/param_table.py --write    # write them into docs/parameters.md (its markers)
"""

from __future__ import annotations

from pathlib import Path
import re
import sys

from mission_runner.mission_config import ATTITUDE_NODE, GUIDANCE_NODE, PLANT_NODE, WAYPOINT_NODE
from quad_common.params import ParamSpec
from quad_sim.sim_run_params import SIM_NODE_PARAMS
from smc_guidance.attitude_pd import ATTITUDE_NODE_PARAMS
from smc_guidance.guidance_factory import GUIDANCE_NODE_PARAMS
from waypoint_manager.mission_progress import WAYPOINT_NODE_PARAMS

NODES = ((PLANT_NODE, SIM_NODE_PARAMS), (WAYPOINT_NODE, WAYPOINT_NODE_PARAMS),
         (GUIDANCE_NODE, GUIDANCE_NODE_PARAMS), (ATTITUDE_NODE, ATTITUDE_NODE_PARAMS))


def value_text(value: object) -> str:
    if isinstance(value, list):
        return '[' + ', '.join(value_text(v) for v in value) + ']'
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f'{value:g}'
    return str(value)


def row(spec: ParamSpec) -> str:
    text = value_text(spec.default)
    return (f"| `{spec.name}` | {spec.unit or '-'} | `{text}` | {spec.source} | "
            f"{spec.description.replace('|', '&#124;')} |")


def tables() -> str:
    parts = []
    for node, specs in NODES:
        parts.append(f'### `{node}`\n')
        parts.append('| parameter | unit | default | source | meaning |')
        parts.append('|---|---|---|---|---|')
        parts.extend(row(spec) for spec in specs)
        parts.append('')
    return '\n'.join(parts).rstrip() + '\n'


PARAMETERS_DOC = Path(__file__).resolve().parent.parent / 'docs' / 'parameters.md'
BLOCK = re.compile(r'(<!-- param-table:begin -->\n).*?(<!-- param-table:end -->)', re.S)


def write_doc() -> None:
    text = PARAMETERS_DOC.read_text()
    if not BLOCK.search(text):
        sys.exit(f'param_table.py: {PARAMETERS_DOC} has no param-table markers')
    PARAMETERS_DOC.write_text(BLOCK.sub(lambda m: m.group(1) + tables() + m.group(2), text))


if __name__ == '__main__':
    if sys.argv[1:] == ['--write']:
        write_doc()
    else:
        print(tables(), end='')
