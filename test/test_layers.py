"""
One dependency direction for the whole tree, read from the imports of every module.

Layers, bottom to top (README, Layout): quad_common; the plant (quad_sim), the guidance
(smc_guidance), the waypoint manager (waypoint_manager) and the bag (mcap_bag) side by side;
the composition (mission_runner); the analysis (mission_analysis); scripts/ and test/ on top.
A module of a package (its tests included) imports only its own package and packages of a
lower layer; a package imports only what its package.xml declares.
"""

from __future__ import annotations

import ast
from pathlib import Path
import xml.etree.ElementTree as ET

import pytest

LAYERS = {
    'quad_common': 0,
    'quad_sim': 1, 'smc_guidance': 1, 'waypoint_manager': 1, 'mcap_bag': 1,
    'mission_runner': 2,
    'mission_analysis': 3,
}
TOP = 4  # scripts/ and test/
IMPORT_CALLS = ('import_module', 'importorskip')  # importlib.import_module, pytest.importorskip


def imported_packages(source: str) -> list[tuple[int, str]]:
    """
    (line, top-level package) of every absolute import in ``source``.

    Nested ones and ``import_module('x.y')`` / ``importorskip('x.y')`` with a literal name
    included.
    """
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name.split('.')[0]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            found.append((node.lineno, node.module.split('.')[0]))
        elif (isinstance(node, ast.Call) and node.args
              and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str)
              and getattr(node.func, 'attr', getattr(node.func, 'id', None)) in IMPORT_CALLS):
            found.append((node.lineno, node.args[0].value.split('.')[0]))
    return sorted(found)


def violations(owner: str | None, rank: int, source: str, where: str) -> list[str]:
    """Return the imports of workspace packages in ``source`` that do not point down the layers."""
    return [f"{where}:{line}: {owner or 'top'} (layer {rank}) imports {pkg} "
            f'(layer {LAYERS[pkg]})'
            for line, pkg in imported_packages(source)
            if pkg in LAYERS and pkg != owner and LAYERS[pkg] >= rank]


def workspace_modules(root: Path) -> list[tuple[str | None, Path]]:
    """(owning package or None for scripts/ and test/, path) of every Python file."""
    modules = [(path.relative_to(root / 'src').parts[0], path)
               for path in sorted((root / 'src').rglob('*.py'))]
    modules += [(None, path) for top in ('scripts', 'test')
                for path in sorted((root / top).rglob('*.py'))]
    return [(owner, path) for owner, path in modules if '__pycache__' not in path.parts]


def declared_dependencies(package_xml: Path) -> set[str]:
    tags = ('depend', 'exec_depend', 'test_depend', 'build_depend')
    return {element.text.strip() for tag in tags for element in ET.parse(package_xml).iter(tag)}


def test_every_package_has_a_layer(repo_root: Path) -> None:
    packages = {path.parent.name for path in (repo_root / 'src').glob('*/package.xml')}
    assert packages == set(LAYERS)


def test_every_import_points_down_the_layers(repo_root: Path) -> None:
    found = []
    for owner, path in workspace_modules(repo_root):
        rank = TOP if owner is None else LAYERS[owner]
        found += violations(owner, rank, path.read_text(), str(path.relative_to(repo_root)))
    assert not found, '\n'.join(found)


def test_each_package_declares_the_workspace_packages_it_imports(repo_root: Path) -> None:
    missing = []
    for owner, path in workspace_modules(repo_root):
        if owner is None:
            continue
        declared = declared_dependencies(repo_root / 'src' / owner / 'package.xml')
        missing += [f'{path.relative_to(repo_root)}:{line}: {pkg} not in {owner}/package.xml'
                    for line, pkg in imported_packages(path.read_text())
                    if pkg in LAYERS and pkg != owner and pkg not in declared]
    assert not missing, '\n'.join(missing)


@pytest.mark.parametrize('owner, source, expected', [
    # side by side: the plant must not import the guidance, nor the bag the plant
    ('quad_sim', 'from smc_guidance.guidance_law import SmcGuidance\n',
     ['x.py:1: quad_sim (layer 1) imports smc_guidance (layer 1)']),
    ('mcap_bag', 'import os\n\n\ndef f():\n    import quad_sim.wind\n',
     ['x.py:5: mcap_bag (layer 1) imports quad_sim (layer 1)']),
    # upward: the composition must not import the analysis, even through importorskip
    ('mission_runner', "pytest.importorskip('mission_analysis.metrics')\n",
     ['x.py:1: mission_runner (layer 2) imports mission_analysis (layer 3)']),
    ('quad_common', 'from mission_runner import offline_runner\n',
     ['x.py:1: quad_common (layer 0) imports mission_runner (layer 2)']),
    # downward, own package, relative and outside imports are fine
    ('mission_analysis', 'from mcap_bag.bag_reader import open_bag\n'
     'from mission_runner.mission_config import MissionConfig\nimport numpy as np\n', []),
    ('quad_sim', 'from quad_sim.wind import plant_wind\nfrom . import quadrotor\n', []),
])
def test_the_check_refuses_what_points_sideways_or_up(owner, source, expected) -> None:
    assert violations(owner, LAYERS[owner], source, 'x.py') == expected


def test_scripts_and_tests_may_import_every_package() -> None:
    source = ''.join(f'import {pkg}\n' for pkg in LAYERS)
    assert violations(None, TOP, source, 'x.py') == []
