"""
The environment a system test gives what it starts: the caller's, less our run choices.

Our variables that change what a script does must not leak from whoever ran the tests into a
test: ``QUAD_PACKAGE_TESTS=0`` (``scripts/run_tests.sh`` skips the package tests) made a test
that checks ``colcon test``'s summary fail, and ``QUAD_MISSION_RUN`` marks the processes of one
``run_mission.sh`` run. A test that needs one of them sets it itself. ``QUAD_PYTHON`` and
``QUAD_ROS_SETUP`` stay: they name the installation this workspace was set up on, which a
script run in it must find again (without them ``setup_env.sh`` would remake ``.venv`` for
another one); a test that sets up a workspace elsewhere sets both (``SETUP_CHOICES``).
The test marks of conftest.py (``QUAD_TEST_RUN``, ``QUAD_TEST_CASE``) are inherited on purpose.
"""

from __future__ import annotations

import os

RUN_CHOICES = ('QUAD_PACKAGE_TESTS', 'QUAD_MISSION_RUN')
SETUP_CHOICES = ('QUAD_PYTHON', 'QUAD_ROS_SETUP')


def caller_environment() -> dict[str, str]:
    """Return a copy of ``os.environ`` without ``RUN_CHOICES``."""
    return {k: v for k, v in os.environ.items() if k not in RUN_CHOICES}
