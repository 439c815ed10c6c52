"""
ROS's linters over test/ and scripts/, as every package's own lint tests run them over src/.

ament_flake8 and ament_pep257 with ament's own configuration (docs/linting.md). ament_flake8
loads whatever flake8 plugins are installed, so a missing plugin would quietly drop its checks:
the first test makes sure the ones ament's configuration relies on are there, in either mode
(PyPI wheels: requirements-ros.txt; a ROS install: the system's apt packages).
"""

import importlib.metadata
from pathlib import Path

from ament_flake8.main import main_with_errors
from ament_pep257.main import main as pep257_main
import pytest

# The flake8 plugins ament_flake8 depends on (its package.xml: exec_depend python3-flake8-*),
# with the code letters each adds. ros-dev-tools adds flake8-blind-except, -class-newline and
# -deprecated, which requirements-ros.txt pins too and the code passes, but which a ROS
# install without ros-dev-tools lacks.
PLUGINS = {'flake8-builtins': 'A', 'flake8-comprehensions': 'C4', 'flake8-docstrings': 'D',
           'flake8-import-order': 'I', 'flake8-quotes': 'Q'}


def lint_targets(repo_root: Path) -> list[str]:
    """Return the directories these tests lint (src/ has each package's own tests)."""
    return [str(repo_root / 'test'), str(repo_root / 'scripts')]


@pytest.mark.parametrize('plugin', sorted(PLUGINS))
def test_the_plugin_ament_configures_is_installed(plugin):
    try:
        version = importlib.metadata.version(plugin)
    except importlib.metadata.PackageNotFoundError:
        pytest.fail(f'flake8 plugin {plugin} is not installed: ament_flake8 would skip its '
                    f'{PLUGINS[plugin]}... checks (wheels: requirements-ros.txt; '
                    f'Ubuntu: apt install python3-{plugin})', pytrace=False)
    print(plugin, version)


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8(repo_root: Path) -> None:
    rc, errors = main_with_errors(argv=lint_targets(repo_root))
    assert rc == 0, f'{len(errors)} flake8 finding(s):\n' + '\n'.join(errors)


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257(repo_root: Path) -> None:
    assert pep257_main(argv=lint_targets(repo_root)) == 0, \
        'ament_pep257 found docstring problems (listed above)'
