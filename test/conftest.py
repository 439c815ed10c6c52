"""
Fixtures for the system tests: where the workspace is, and a ROS environment of their own.

System tests start the installed node executables as subprocesses (launch_testing is not on
PyPI). Run them with ``scripts/run_tests.sh``, which builds the workspace and sources it
first, so ``os.environ`` already holds PATH, PYTHONPATH and AMENT_PREFIX_PATH.

No process may outlive the test that started it: every test runs with a mark of its own in
``os.environ`` (inherited by whatever it starts, through scripts, ``ros2 run`` and restarts),
and a process still carrying it after the test's teardown is killed and fails the test, named;
processes of module-scoped fixtures are checked the same way when their module ends.
"""

from __future__ import annotations

import itertools
import os
from pathlib import Path
import signal
import socket
from typing import Callable, Dict, Iterator, List

import pytest
from support.environment import caller_environment
from support.processes import environment_values
from support.waiting import wait_until

REPO_ROOT = Path(__file__).resolve().parent.parent

# Domain ids that Fast DDS can use on Linux without port clashes are 0..101 and 215..232; 0 is
# everyone's default, so the tests take theirs from 1..101.
_FIRST_DOMAIN, _LAST_DOMAIN = 1, 101


def _domain_looks_free(domain_id: int) -> bool:
    """
    Whether no DDS participant on this host holds domain ``domain_id``'s first unicast port.

    Fast DDS gives participant 0 of domain d the metatraffic unicast port 7410 + 250 d; if we
    can bind it, no local participant of that domain was started before us (a cheap hint, not
    a lock).
    """
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        try:
            sock.bind(('', 7410 + 250 * domain_id))
        except OSError:
            return False
    return True


def _domain_ids() -> Iterator[int]:
    """Endless domain ids for this pytest process: PID-based start, skipping busy ones."""
    span = _LAST_DOMAIN - _FIRST_DOMAIN + 1
    taken = {os.environ.get('ROS_DOMAIN_ID', '')}   # the run's own, from run_tests.sh
    for step in itertools.count():
        domain_id = _FIRST_DOMAIN + (os.getpid() + step) % span
        if str(domain_id) in taken:
            continue
        if _domain_looks_free(domain_id) or step >= span:
            yield domain_id


_DOMAINS = _domain_ids()


@pytest.fixture(scope='session')
def repo_root() -> Path:
    """Return the repository's top directory (holds config/, scripts/, src/, install/)."""
    return REPO_ROOT


def _new_ros_env() -> Dict[str, str]:
    env = caller_environment()
    env['ROS_DOMAIN_ID'] = str(next(_DOMAINS))
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['PYTHONUNBUFFERED'] = '1'
    env['RCUTILS_COLORIZED_OUTPUT'] = '0'
    return env


@pytest.fixture
def ros_env() -> Dict[str, str]:
    """
    Return the environment for the subprocesses of one test.

    The caller's (``caller_environment``) with a ROS_DOMAIN_ID that no other test of this run
    uses and DDS discovery kept on localhost.

    Python output is unbuffered and log colours are off, so the logs a failing test prints
    come whole and plain.
    """
    return _new_ros_env()


@pytest.fixture(scope='session')
def new_ros_env() -> Callable[[], Dict[str, str]]:
    """
    Return a maker of environments like ``ros_env``'s, each with a domain of its own.

    Called as ``new_ros_env()``.

    For fixtures that outlive one test (module-scoped recordings).
    """
    return _new_ros_env


@pytest.fixture(scope='session')
def ros_executable(repo_root: Path) -> Callable[[str, str], Path]:
    """
    Return a finder of installed console scripts.

    Called as ``ros_executable(package, name)``.

    Where ``ros2 run`` would find it (``install/<package>/lib/<package>/<name>``); fails the test
    if missing.
    """
    def find(package: str, name: str) -> Path:
        path = repo_root / 'install' / package / 'lib' / package / name
        if not os.access(path, os.X_OK):
            pytest.fail(f'{path} is not installed: run scripts/run_tests.sh (it builds first)')
        return path
    return find


# Marks in the environment: "<mark>:<mark>..." (a pytest run inside a test adds its own).
_RUN_MARK = 'QUAD_TEST_RUN'     # this pytest run: checked when a test module ends
_CASE_MARK = 'QUAD_TEST_CASE'   # the running test: checked after its teardown
_CASES = itertools.count()


def _add_mark(variable: str, mark: str) -> str:
    return f'{os.environ[variable]}:{mark}' if os.environ.get(variable) else mark


os.environ[_RUN_MARK] = _add_mark(_RUN_MARK, str(os.getpid()))


def _marked_processes(variable: str, mark: str) -> List[int]:
    """
    Pids of live processes (of this user) whose environment's ``variable`` holds ``mark``.

    Not this process (its environment is that of its start) nor zombies (theirs reads empty).
    """
    return [pid for pid, value in environment_values(variable).items()
            if pid != os.getpid() and mark in value.split(':')]


def _command_line(pid: int) -> str:
    try:
        raw = Path(f'/proc/{pid}/cmdline').read_bytes()
    except OSError:
        return '(gone)'
    return raw.replace(b'\0', b' ').decode(errors='replace').strip()


# s a process the test stopped may still take to exit after its teardown (one SIGKILLed with
# its parent is gone once the kernel runs it again, later on busy cores): what is still there
# after this bound outlived the test.
_EXIT_TIMEOUT_S = 10.0


def _kill_leftovers(variable: str, mark: str, what: str) -> None:
    """
    SIGKILL every process marked ``mark`` still there after ``_EXIT_TIMEOUT_S``.

    Fail naming them if there were any.
    """
    marked = wait_until(lambda: _marked_processes(variable, mark), lambda pids: not pids,
                        _EXIT_TIMEOUT_S)
    leftovers = {pid: _command_line(pid) for pid in marked}
    for pid in leftovers:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    if leftovers:
        named = '; '.join(f'pid {pid}: {cmd}' for pid, cmd in leftovers.items())
        pytest.fail(f'{len(leftovers)} process(es) outlived {what} (killed now): {named}',
                    pytrace=False)


@pytest.fixture(autouse=True, scope='module')
def no_process_outlives_the_module(request) -> Iterator[None]:
    yield
    _kill_leftovers(_RUN_MARK, os.environ[_RUN_MARK].rsplit(':', 1)[-1],
                    f'module {request.module.__name__}')


@pytest.fixture(autouse=True)
def no_process_outlives_the_test(request, monkeypatch) -> Iterator[None]:
    """Mark the test's environment; after its teardown, nothing it started may still run."""
    mark = f'{os.getpid()}-{next(_CASES)}'
    monkeypatch.setenv(_CASE_MARK, _add_mark(_CASE_MARK, mark))
    yield
    _kill_leftovers(_CASE_MARK, mark, request.node.nodeid)
