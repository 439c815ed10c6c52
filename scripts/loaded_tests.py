#!/usr/bin/env python3
"""
Run the system tests N times with every core kept busy; sum up every failure by test name.

    scripts/loaded_tests.py [--runs N] [--busy K] [--log-dir DIR] [-- PYTEST_ARGS...]

A tool for finding races, not part of the test command: the suite must stay green on a
machine whose cores are busy (CI's 2-core VM shares them), and a test that reads something
once after waiting for something else fails here first. It starts K busy processes (default:
one per core this process may run on), each a Python loop at normal priority, and runs
``QUAD_PACKAGE_TESTS=0 scripts/run_tests.sh`` (the system tests of ``test/``) N times
(default 3) while they run; each run's output goes to the terminal and to
``DIR/run<i>.log``, its results to ``DIR/run<i>.xml`` (JUnit XML, read back for the
summary). Printed: the machine, each run's wall time and result, then every failed test
with the runs it failed in. The busy processes and the run in progress are stopped on exit,
Ctrl-C or SIGTERM. ``--busy 0`` times an idle run for comparison.

Exit status: 0 when every run passed, 1 when any failed, 2 for bad input, 130 when
interrupted.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ElementTree

ROOT = Path(__file__).resolve().parent.parent
BUSY_LOOP = 'while True:\n    pass\n'
STOP_GRACE_S = 60.0   # s a run gets to stop its tests' processes after Ctrl-C, then SIGKILL


class Interrupted(Exception):
    """SIGINT or SIGTERM arrived: stop what runs, exit 130."""


def positive_int(text: str) -> int:
    """Parse an integer >= 1 (argparse type)."""
    value = non_negative_int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f'expected an integer >= 1, got {text!r}')
    return value


def non_negative_int(text: str) -> int:
    """Parse an integer >= 0 (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected an integer, got {text!r}') from None
    if value < 0:
        raise argparse.ArgumentTypeError(f'expected an integer >= 0, got {text!r}')
    return value


def parse_args(argv: list[str]) -> argparse.Namespace:
    """Return the command line's options; exit 2 with one line on bad input."""
    parser = argparse.ArgumentParser(
        prog='loaded_tests.py', description=__doc__.strip().splitlines()[0],
        epilog="Arguments after -- go to the system tests' pytest (e.g. -- -k restarts).")
    parser.add_argument('--runs', type=positive_int, default=3,
                        help='how many times to run the system tests (default 3)')
    parser.add_argument('--busy', type=non_negative_int, default=len(os.sched_getaffinity(0)),
                        help='busy processes kept running (default: one per core, '
                             f'{len(os.sched_getaffinity(0))} here; 0: an idle run)')
    parser.add_argument('--log-dir', type=Path, default=None,
                        help="where each run's log and JUnit XML go (default: a new "
                             'directory under the system temporary directory)')
    parser.add_argument('pytest_args', nargs='*', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.log_dir is None:
        args.log_dir = Path(tempfile.mkdtemp(prefix='loaded_tests_'))
    else:
        try:
            args.log_dir.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            parser.error(f'--log-dir: cannot create {args.log_dir} ({err.strerror})')
    return args


def machine() -> str:
    """Return the CPU model name (lscpu) and the core count."""
    model = 'unknown CPU'
    try:
        for line in subprocess.run(['lscpu'], capture_output=True, text=True).stdout.splitlines():
            if line.startswith('Model name:'):
                model = line.split(':', 1)[1].strip()
    except OSError:
        pass
    return f'{model}, {os.cpu_count()} cores'


def start_busy(count: int) -> list[subprocess.Popen]:
    """Start ``count`` busy loops (normal priority: they inherit this process's nice value)."""
    return [subprocess.Popen([sys.executable, '-c', BUSY_LOOP], stdin=subprocess.DEVNULL)
            for _ in range(count)]


def stop(processes: list[subprocess.Popen]) -> None:
    """SIGKILL the busy loops and reap them."""
    for process in processes:
        if process.poll() is None:
            process.kill()
    for process in processes:
        process.wait()


def stop_run(run: subprocess.Popen) -> None:
    """Ctrl-C to the run's process group (pytest tears its tests down), then SIGKILL."""
    if run.poll() is not None:
        return
    try:
        os.killpg(run.pid, signal.SIGINT)
        run.wait(STOP_GRACE_S)
    except subprocess.TimeoutExpired:
        os.killpg(run.pid, signal.SIGKILL)
        run.wait()
    except ProcessLookupError:
        pass


def run_suite(index: int, log_dir: Path, pytest_args: list[str]) -> tuple[int, float, Path]:
    """Run the system tests once; return (exit status, wall seconds, JUnit XML path)."""
    xml = log_dir / f'run{index}.xml'
    log = log_dir / f'run{index}.log'
    env = {**os.environ, 'QUAD_PACKAGE_TESTS': '0'}
    started = time.monotonic()
    with log.open('w') as out:
        run = subprocess.Popen([str(ROOT / 'scripts/run_tests.sh'), f'--junitxml={xml}',
                                *pytest_args], cwd=ROOT, env=env, stdout=subprocess.PIPE,
                               stderr=subprocess.STDOUT, text=True, start_new_session=True)
        try:
            for line in run.stdout:
                sys.stdout.write(line)
                out.write(line)
            status = run.wait()
        finally:
            stop_run(run)
    return status, time.monotonic() - started, xml


def failures(xml: Path) -> list[str]:
    """Return the test ids (file::name) that failed or errored in a JUnit XML report."""
    try:
        root = ElementTree.parse(xml).getroot()
    except (OSError, ElementTree.ParseError):
        return []
    failed = []
    for case in root.iter('testcase'):
        if case.find('failure') is not None or case.find('error') is not None:
            path = case.get('classname', '').replace('.', '/')
            failed.append(f"{path}.py::{case.get('name')}")
    return failed


def counts(xml: Path) -> str:
    """Return 'P passed, F failed, E errors, S skipped' from a JUnit XML report."""
    try:
        suite = next(ElementTree.parse(xml).getroot().iter('testsuite'))
    except (OSError, ElementTree.ParseError, StopIteration):
        return 'no report'
    total, failed, errors, skipped = (int(suite.get(k, 0)) for k in
                                      ('tests', 'failures', 'errors', 'skipped'))
    return (f'{total - failed - errors - skipped} passed, {failed} failed, {errors} errors, '
            f'{skipped} skipped')


def raise_interrupted(signum: int, _frame) -> None:
    """Raise Interrupted once; a second Ctrl-C or SIGTERM must not break the clean-up."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Interrupted(signal.Signals(signum).name)


def main(argv: list[str]) -> int:
    """Run the suite ``--runs`` times under load; return the exit status."""
    args = parse_args(argv)
    signal.signal(signal.SIGTERM, raise_interrupted)
    signal.signal(signal.SIGINT, raise_interrupted)
    print(f'loaded_tests: {machine()}; {args.busy} busy processes; {args.runs} runs; '
          f'load average {os.getloadavg()[0]:.2f} before; logs in {args.log_dir}', flush=True)
    busy: list[subprocess.Popen] = []
    results = []
    try:
        busy = start_busy(args.busy)
        for index in range(1, args.runs + 1):
            print(f'loaded_tests: run {index} of {args.runs} starts', flush=True)
            status, wall, xml = run_suite(index, args.log_dir, args.pytest_args)
            results.append((index, status, wall, xml))
            print(f'loaded_tests: run {index}: exit {status} in {wall / 60:.1f} min '
                  f'({counts(xml)})', flush=True)
    except Interrupted as why:
        print(f'loaded_tests: stopped by {why} after {len(results)} complete run(s)',
              file=sys.stderr, flush=True)
        return 130
    finally:
        stop(busy)
        summarize(results)
    return 0 if all(status == 0 for _, status, _, _ in results) else 1


def summarize(results: list[tuple[int, int, float, Path]]) -> None:
    """Print each run's result and every failed test with the runs it failed in."""
    failed_in = defaultdict(list)
    print('\nloaded_tests: summary')
    for index, status, wall, xml in results:
        verdict = 'passed' if status == 0 else f'FAILED (exit {status})'
        print(f'  run {index}: {verdict}, {wall / 60:.1f} min wall, {counts(xml)}')
        for test in failures(xml):
            failed_in[test].append(index)
    for test, runs in sorted(failed_in.items()):
        print(f"  failed in run(s) {', '.join(map(str, runs))}: {test}")
    if not results:
        print('  no run completed')
    elif not failed_in:
        print('  no test failed')
    sys.stdout.flush()


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
