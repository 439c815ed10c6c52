"""flake8 over this package with ament's configuration (ament_flake8), as colcon test runs it."""

from pathlib import Path

from ament_flake8.main import main_with_errors
import pytest

PACKAGE = Path(__file__).resolve().parents[1]


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, errors = main_with_errors(argv=[str(PACKAGE)])
    assert rc == 0, f'{len(errors)} flake8 finding(s):\n' + '\n'.join(errors)
