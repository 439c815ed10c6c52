"""
Every name the scripts import from our packages exists, also the imports inside functions.

The study and benchmark scripts import lazily (inside functions, after argument parsing), so
``--help`` runs even when an import is stale; a package moved (issue 10) left
``scripts/inner_loop_study.py`` importing ``quad_sim.mission_config``, which failed only once a
study had been started. This reads each script's source and imports what it names.
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
OURS = ('quad_common', 'quad_sim', 'smc_guidance', 'waypoint_manager', 'mcap_bag',
        'mission_runner', 'mission_analysis')
SCRIPTS = sorted((ROOT / 'scripts').glob('*.py'))


def imported_names(path: Path) -> list[tuple[int, str, str | None]]:
    """(line, module, name or None) of every import of our packages in ``path``."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found += [(node.lineno, node.module, alias.name) for alias in node.names]
        elif isinstance(node, ast.Import):
            found += [(node.lineno, alias.name, None) for alias in node.names]
    return [entry for entry in found if entry[1].split('.')[0] in OURS]


@pytest.mark.parametrize('script', SCRIPTS, ids=lambda p: p.name)
def test_every_import_of_our_packages_resolves(script):
    problems = []
    for line, module, name in imported_names(script):
        try:
            imported = importlib.import_module(module)
        except ImportError as err:
            problems.append(f'{script.name}:{line}: {module}: {err}')
            continue
        if name is not None and not hasattr(imported, name):
            try:
                importlib.import_module(f'{module}.{name}')
            except ImportError:
                problems.append(f'{script.name}:{line}: {module} has no {name}')
    assert not problems, '\n'.join(problems)


def test_the_scripts_import_our_packages():
    """
    Check that the test above has something to check.

    (a rename of the packages would empty it).
    """
    assert imported_names(ROOT / 'scripts' / 'inner_loop_study.py')
