#!/usr/bin/env python3
"""
Mutation score of the numeric cores (a benchmark that prints figures, not a CI test).

    source scripts/setup_env.sh && python scripts/mutation_score.py [MODULE ...] [--list]

For each module (default: all of MODULES; names as in ``--list``, e.g. ``sliding_mode``) the
mutation tool cosmic-ray (pinned in requirements-mutation.txt, pip-installed into .venv by
this script when missing) changes one operator, number, comparison or constant of the source
at a time and runs that module's unit tests (``pytest -x`` on the files MODULES names) on the
changed copy; a mutant is killed when the tests fail (or run over the time limit: three times
the unmutated run, at least 20 s). It prints per module the tests, the mutants, killed,
survived and the score killed / (killed + survived), then every survivor (line, operator,
diff).

The tests of a module are the unit-test files of its own package whose imports reach it,
directly or through another module of the package (checked by importing every test file and
looking for the module in sys.modules): a file that never imports the module cannot fail for
a mutant of it, so leaving those out changes no outcome, only the time.

- sliding_mode, guidance_law, thrust_attitude: test_batch_guidance, test_cascaded_pid,
  test_guidance_params, test_sliding_mode, test_thrust_attitude (smc_guidance; not
  test_attitude_pd, test_setpoint_latency, which import none of them).
- attitude_pd: test_attitude_pd, test_batch_guidance, test_guidance_params; compiled_pd
  (the PD's compiled law, which attitude_pd's one-attitude torque calls): the same files, run
  uncompiled (MODULE_ENV).
- quadrotor: test_batch_plant, test_ground_contact, test_plant_switches,
  test_quadrotor_dynamics (quad_sim); rotor_allocation: those and test_rotor_allocation;
  wind: all of quad_sim/test (plant_params imports wind, so every quad_sim test does);
  fast_plant: test_fast_plant, test_ground_contact (run uncompiled: MODULE_ENV).
- cdr: test_cdr (quad_common).
- flight_kernel (mission_runner's compiled batch kernel): test_flight_kernel, compiled (its
  tests fly whole missions against the numpy reference: uncompiled they would take hours a
  mutant; compiled, each mutant compiles anew, about 4 min a run here, so time it first).
- waypoint_sequence: all of waypoint_manager/test.
- path_metrics, metrics: test_metrics, test_path_metrics; control_metrics: those and
  test_control_metrics (mission_analysis). The other mission_analysis files that import them,
  test_analyze_cli (the CLI's files and messages) and test_figures_any_mission (figures
  render at their size, 1 min), assert no metric value.

Tests of other packages that import a module are missed on purpose: mission_analysis'
test_batch_loop, test_disturbance_stress, test_flight_record and mission_runner's tests fly
whole missions through the guidance and plant (a minute per run here), and the system tests
in test/ start nodes. A survivor has to be killed by a unit test of its own package anyway.

It works on a copy of src/ and config/ in a temporary folder, put first on PYTHONPATH, so the
worktree and the colcon install are never changed, even when the run is interrupted.
Operators left out (EXCLUDED_OPERATORS) are ones that turn float arithmetic into an integer-only
operator (``a * b`` -> ``a >> b``, ``a % b``, ...), which fail with a TypeError on the first
call; the README's "Mutation score" section gives the last figures and the equivalent mutants.
A module takes minutes (mutants x test run): time one before running them all.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parent.parent
REQUIREMENTS = ROOT / 'requirements-mutation.txt'
PACKAGES = ('quad_common', 'quad_sim', 'smc_guidance', 'waypoint_manager', 'mission_analysis',
            'mission_runner')
_SMC = 'smc_guidance/test/'
_GUIDANCE_TESTS = tuple(_SMC + f for f in (
    'test_batch_guidance.py', 'test_cascaded_pid.py', 'test_guidance_params.py',
    'test_sliding_mode.py', 'test_thrust_attitude.py'))
_SIM = 'quad_sim/test/'
_PLANT_TESTS = tuple(_SIM + f for f in (
    'test_batch_plant.py', 'test_ground_contact.py', 'test_plant_switches.py',
    'test_quadrotor_dynamics.py'))
_PATH_TESTS = tuple('mission_analysis/test/' + f for f in (
    'test_metrics.py', 'test_path_metrics.py'))
MODULES = {
    'sliding_mode': ('smc_guidance/smc_guidance/sliding_mode.py', _GUIDANCE_TESTS),
    'guidance_law': ('smc_guidance/smc_guidance/guidance_law.py', _GUIDANCE_TESTS),
    'thrust_attitude': ('smc_guidance/smc_guidance/thrust_attitude.py', _GUIDANCE_TESTS),
    'attitude_pd': ('smc_guidance/smc_guidance/attitude_pd.py', tuple(_SMC + f for f in (
        'test_attitude_pd.py', 'test_batch_guidance.py', 'test_guidance_params.py'))),
    'compiled_pd': ('smc_guidance/smc_guidance/compiled_pd.py', tuple(_SMC + f for f in (
        'test_attitude_pd.py', 'test_batch_guidance.py', 'test_guidance_params.py'))),
    'quadrotor': ('quad_sim/quad_sim/quadrotor.py', _PLANT_TESTS),
    'fast_plant': ('quad_sim/quad_sim/fast_plant.py', tuple(_SIM + f for f in (
        'test_fast_plant.py', 'test_ground_contact.py'))),
    'rotor_allocation': ('quad_sim/quad_sim/rotor_allocation.py',
                         _PLANT_TESTS + (_SIM + 'test_rotor_allocation.py',)),
    'wind': ('quad_sim/quad_sim/wind.py', (_SIM,)),
    'waypoint_sequence': ('waypoint_manager/waypoint_manager/waypoint_sequence.py',
                          ('waypoint_manager/test/',)),
    'path_metrics': ('mission_analysis/mission_analysis/path_metrics.py', _PATH_TESTS),
    'control_metrics': ('mission_analysis/mission_analysis/control_metrics.py',
                        ('mission_analysis/test/test_control_metrics.py',) + _PATH_TESTS),
    'metrics': ('mission_analysis/mission_analysis/metrics.py', _PATH_TESTS),
    'cdr': ('quad_common/quad_common/cdr.py', ('quad_common/test/test_cdr.py',)),
    'flight_kernel': ('mission_runner/mission_runner/flight_kernel.py',
                      ('mission_runner/test/test_flight_kernel.py',)),
}
"""Module name -> (path under src/, the unit-test files or folders under src/ that it runs).
The first folder of the path is the package whose copy must be the one imported."""

MODULE_ENV = {'fast_plant': {'NUMBA_DISABLE_JIT': '1'},
              'compiled_pd': {'NUMBA_DISABLE_JIT': '1'}}
"""Environment variables set for a module's runs (the baseline and every mutant). fast_plant's and
compiled_pd's @njit functions run as plain Python: numba compiles each mutant anew (its source
changed), 3 s of an 11 s run here, so fast_plant's 1188 mutants would take over 3 h; uncompiled, a
killed mutant takes about 1 s. The same source runs. Compiled code differs in what it does not
check: an index past an array's end reads or writes memory, ``math.sqrt`` of a negative number is
NaN, where Python raises; a mutant killed by such an exception is counted killed (compiled, it is a
fault just the same). The survivors are to be run compiled too (a removed @njit of a helper, say,
does not compile); the README gives how they were."""

_ARITHMETIC = '(Add|Sub|Mul|Div|Pow|FloorDiv|Mod)'
EXCLUDED_OPERATORS = (
    f'core/ReplaceBinaryOperator_{_ARITHMETIC}_(FloorDiv|Mod|RShift|LShift|BitOr|BitAnd|BitXor)$',
)
MIN_TIMEOUT_S = 20.0


def _pinned_version() -> str:
    for line in REQUIREMENTS.read_text().splitlines():
        if line.startswith('cosmic-ray=='):
            return line.split('==', 1)[1].strip()
    raise SystemExit(f'mutation_score: {REQUIREMENTS.name}: expected a cosmic-ray== pin')


def _ensure_tool() -> None:
    """pip-install requirements-mutation.txt into .venv unless the pinned cosmic-ray is there."""
    if Path(sys.prefix).resolve() != (ROOT / '.venv').resolve():
        raise SystemExit("mutation_score: run it with .venv's Python: "
                         'source scripts/setup_env.sh first')
    try:
        if importlib.metadata.version('cosmic-ray') == _pinned_version():
            return
    except importlib.metadata.PackageNotFoundError:
        pass
    print(f'mutation_score: installing {REQUIREMENTS.name} into .venv', flush=True)
    subprocess.run([sys.executable, '-m', 'pip', 'install', '--quiet',
                    '--disable-pip-version-check', '-r', str(REQUIREMENTS)], check=True)


def _copy_tree(work: Path) -> dict[str, str]:
    """src/ and config/ copied into ``work``; returns the environment that imports the copy."""
    ignore = shutil.ignore_patterns('__pycache__', '*.egg-info', '.pytest_cache', '.hypothesis')
    shutil.copytree(ROOT / 'src', work / 'src', ignore=ignore)
    shutil.copytree(ROOT / 'config', work / 'config', ignore=ignore)
    env = dict(os.environ)
    paths = [str(work / 'src' / p) for p in PACKAGES]
    env['PYTHONPATH'] = os.pathsep.join(paths + [p for p in [env.get('PYTHONPATH')] if p])
    env['PYTHONDONTWRITEBYTECODE'] = '1'
    return env


def _test_command(tests: tuple[str, ...]) -> list[str]:
    return [sys.executable, '-m', 'pytest', '-x', '-q', '-p', 'no:cacheprovider',
            *(f'src/{t}' for t in tests)]


def _baseline(work: Path, env: dict[str, str], package: str, module: Path,
              tests: tuple[str, ...]) -> float:
    """Seconds of one unmutated test run; exits if it fails or imports another copy."""
    where = subprocess.run(
        [sys.executable, '-c', f'import {package}; print({package}.__file__)'],
        cwd=work, env=env, capture_output=True, text=True, check=True).stdout.strip()
    if not Path(where).resolve().is_relative_to(module.parents[1].resolve()):
        raise SystemExit(f'mutation_score: {package} imports from {where}, not the copy')
    start = time.monotonic()
    run = subprocess.run(_test_command(tests), cwd=work, env=env, capture_output=True,
                         text=True)
    if run.returncode != 0:
        sys.stdout.write(run.stdout[-3000:])
        raise SystemExit(f"mutation_score: the unmutated tests fail: {' '.join(tests)}")
    return time.monotonic() - start


def _config(path: Path, module: Path, tests: tuple[str, ...], timeout: float) -> None:
    command = ' '.join(_test_command(tests))
    excluded = ', '.join(f"'{e}'" for e in EXCLUDED_OPERATORS)
    path.write_text(f"""[cosmic-ray]
module-path = '{module}'
timeout = {timeout:.1f}
excluded-modules = []
test-command = '{command}'

[cosmic-ray.distributor]
name = 'local'

[cosmic-ray.filters.operators-filter]
exclude-operators = [{excluded}]
""")


def _report(name: str, session: Path, seconds: float) -> tuple[int, int]:
    from cosmic_ray.work_db import WorkDB, use_db
    from cosmic_ray.work_item import TestOutcome, WorkerOutcome

    killed, survivors = 0, []
    with use_db(str(session), WorkDB.Mode.open) as db:
        for item, result in db.completed_work_items:
            if result.worker_outcome == WorkerOutcome.SKIPPED:
                continue
            if result.test_outcome == TestOutcome.SURVIVED:
                survivors.append((item, result))
            else:
                killed += 1
    total = killed + len(survivors)
    score = 100.0 * killed / total if total else float('nan')
    print(f'{name}: {total} mutants, {killed} killed, {len(survivors)} survived, '
          f'score {score:.1f} % ({seconds:.0f} s)', flush=True)
    for item, result in sorted(survivors, key=lambda s: s[0].mutations[0].start_pos):
        for m in item.mutations:
            changed = [ln for ln in (result.diff or '').splitlines()
                       if ln[:1] in '+-' and ln[:3] not in ('+++', '---')]
            print(f'  survived: line {m.start_pos[0]} {m.operator_name} '
                  f"#{m.occurrence}: {' | '.join(ln.strip() for ln in changed)}")
    return killed, len(survivors)


def _run_module(name: str, work: Path, env: dict[str, str]) -> tuple[int, int]:
    relative, tests = MODULES[name]
    env = {**env, **MODULE_ENV.get(name, {})}
    package = relative.split('/', 1)[0]
    module = work / 'src' / relative
    print(f"{name}: tests {' '.join(tests)}", flush=True)
    base = _baseline(work, env, package, module, tests)
    timeout = max(MIN_TIMEOUT_S, 3.0 * base)
    config = work / f'{name}.toml'
    session = work / f'{name}.sqlite'
    _config(config, module, tests, timeout)
    start = time.monotonic()
    for command in (['cosmic-ray', 'init', str(config), str(session)],
                    ['cr-filter-operators', str(session), str(config)],
                    ['cosmic-ray', 'exec', str(config), str(session)]):
        subprocess.run(command, cwd=work, env=env, check=True, stdout=subprocess.DEVNULL)
    return _report(name, session, time.monotonic() - start)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('modules', nargs='*', metavar='MODULE',
                        help='modules to mutate (default: all, see --list)')
    parser.add_argument('--list', action='store_true', help='print the module names and exit')
    args = parser.parse_args()
    if args.list:
        for name, (path, tests) in MODULES.items():
            print(f"{name}\tsrc/{path}\t{' '.join(tests)}")
        return 0
    unknown = [m for m in args.modules if m not in MODULES]
    if unknown:
        parser.error(f"unknown module {unknown[0]!r}: expected one of {', '.join(MODULES)}")
    _ensure_tool()
    totals = [0, 0]
    with tempfile.TemporaryDirectory(prefix='mutation_score_') as tmp:
        work = Path(tmp)
        env = _copy_tree(work)
        env['PATH'] = os.pathsep.join([str(Path(sys.executable).parent), env.get('PATH', '')])
        for name in args.modules or MODULES:
            killed, survived = _run_module(name, work, env)
            totals[0] += killed
            totals[1] += survived
    total = sum(totals)
    if total:
        print(f'all: {total} mutants, {totals[0]} killed, score {100.0 * totals[0] / total:.1f} %')
    return 0


if __name__ == '__main__':
    sys.exit(main())
