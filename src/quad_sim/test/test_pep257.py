"""Docstrings of this package against ament_pep257's convention, as colcon test runs it."""

from pathlib import Path

from ament_pep257.main import main
import pytest

PACKAGE = Path(__file__).resolve().parents[1]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    rc = main(argv=[str(PACKAGE)])
    assert rc == 0, 'ament_pep257 found docstring problems (listed above)'
