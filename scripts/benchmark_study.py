#!/usr/bin/env python3
"""
Benchmark the study runner: missions/s by workers, and its overhead (a benchmark).

    flock -x /work/cpu.lock python scripts/benchmark_study.py [--study FILE] [--seeds N]
        [--cells K] [--workers 1 2 ...] [--repeats R] [--dask-profile]

Runs the installed ``study`` command on one study (default the whole
``config/studies/plant_mass_error.yaml``: 9 cells x 1000 seeds; ``--seeds`` and ``--cells``
cut it) once per worker count (default 1, 2 and every core) and repetition, each a fresh
local Dask cluster, and prints missions/s from its study.json (the cluster's start to its
stop). After each one-worker run it flies the same chunks by calling the batch loop directly
(:func:`mission_runner.study_runner.fly_chunk`, one chunk after the other) in a fresh
process of this script: what the one worker computed, without Dask, Parquet or progress.
The runner's overhead is the one-worker study's wall time over that direct loop's, minus 1
(goal: under 5 %), one figure per repetition, each from two runs next to each other; the
direct loop's time leaves out its imports (the worker's count in the study's). The figure is
the product of two parts: the study's wall time over its tasks' time on the worker
(study.json's ``task_time_s``: the cluster's start and stop, scheduling, the gaps between
tasks; from one run, so free of the machine's drift), and the tasks' time over the direct
loop's (the same chunks computed in a Dask worker and in a plain process). It also
prints the whole command's time (launch to exit: imports, validation, the report and its
plots) against the direct process's. Nothing else runs beside the study (no polling).
Wall-clock figures of this machine: quote them with it and the load (printed).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

import yaml

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_STUDY = ROOT / 'config' / 'studies' / 'plant_mass_error.yaml'


def cut_study(study: Path, seeds: int | None, cells: int | None, folder: Path) -> Path:
    """Return the study with ``seeds`` seeds a cell and its first axis cut to ``cells`` values."""
    data = yaml.safe_load(study.read_text())
    data['config'] = str((study.parent / data['config']).resolve())
    if seeds is not None:
        data['seeds'] = {'start': data['seeds']['start'], 'count': seeds}
    if cells is not None:
        first = next(iter(data['axes']))
        data['axes'][first] = data['axes'][first][:cells]
    path = folder / f'bench_{study.name}'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def run_study(executable: Path, study: Path, workers: int, out: Path,
              extra: list[str]) -> tuple[dict, dict]:
    """
    Run the study command once; return its study.json and its timeline.

    The timeline: 'first_line' (the cluster ready) and 'exit', s since launch.
    """
    launched = time.perf_counter()
    proc = subprocess.Popen([str(executable), str(study), '--workers', str(workers), '--out',
                             str(out), *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.readline()      # stderr holds at most warnings before it: no pipe fills
    first_line = time.perf_counter() - launched
    _, stderr = proc.communicate()
    ended = time.perf_counter() - launched
    if proc.returncode:
        sys.exit(f'benchmark_study: study failed:\n{stderr}')
    timeline = {'first_line': first_line, 'exit': ended}
    return json.loads((out / 'study.json').read_text()), timeline


def fly_direct(study: Path, chunk: int) -> None:
    """Fly the study's chunks one after another here; print the loop's wall time, s."""
    from mission_runner.study_file import load_study
    from mission_runner.study_runner import fly_chunk, missing_chunks
    chunks = missing_chunks(load_study(study), {}, chunk)
    started = time.perf_counter()
    for cell, seeds in chunks:
        fly_chunk(cell.study, seeds)
    print(time.perf_counter() - started)


def run_direct(study: Path, chunk: int) -> tuple[float, float]:
    """Fly the chunks in a fresh process (:func:`fly_direct`); its loop's time and its wall."""
    launched = time.perf_counter()
    result = subprocess.run([sys.executable, __file__, '--fly-direct', str(study),
                             '--chunk', str(chunk)], capture_output=True, text=True)
    wall = time.perf_counter() - launched
    if result.returncode:
        sys.exit(f'benchmark_study: direct loop failed:\n{result.stderr}')
    return float(result.stdout.splitlines()[-1]), wall


def percent(ratio: float) -> str:
    return f'{100.0 * (ratio - 1.0):+.1f} %'


def parse_args() -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--study', type=Path, default=DEFAULT_STUDY)
    parser.add_argument('--seeds', type=int, default=None, help="seeds a cell (the study's)")
    parser.add_argument('--cells', type=int, default=None,
                        help="values kept of the study's first axis (all)")
    parser.add_argument('--workers', type=int, nargs='+',
                        default=sorted({1, 2, os.cpu_count() or 1}))
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--dask-profile', action='store_true',
                        help="pass --dask-profile to the study (Dask's profiler on)")
    parser.add_argument('--fly-direct', type=Path, default=None, help=argparse.SUPPRESS)
    parser.add_argument('--chunk', type=int, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    for name in ('seeds', 'cells', 'repeats'):
        if getattr(args, name) is not None and getattr(args, name) < 1:
            parser.error(f'--{name}: expected an integer >= 1')
    if min(args.workers) < 1:
        parser.error('--workers: expected integers >= 1')
    return args


def main() -> int:
    args = parse_args()
    if args.fly_direct is not None:
        fly_direct(args.fly_direct, args.chunk)
        return 0
    try:
        from ament_index_python.packages import get_package_prefix
        from quad_common.run_output import describe_machine
        executable = Path(get_package_prefix('mission_runner')) / 'lib' / 'mission_runner'
    except (ImportError, LookupError) as err:
        sys.exit(f'benchmark_study: {err}: run it in `source scripts/setup_env.sh`')
    print(f'benchmark_study: {describe_machine()}; load {os.getloadavg()[0]:.2f}', flush=True)
    extra = ['--dask-profile'] if args.dask_profile else []
    rates: dict[int, list[float]] = {w: [] for w in args.workers}
    runner, command, outside, inside, split = [], [], [], [], None
    with tempfile.TemporaryDirectory() as folder:
        study = cut_study(args.study, args.seeds, args.cells, Path(folder))
        for repeat in range(args.repeats):
            for workers in args.workers:
                out = Path(folder) / f'r{repeat}_w{workers}'
                doc, timeline = run_study(executable / 'study', study, workers, out, extra)
                rates[workers].append(doc['missions_per_s'])
                line = (f"  repeat {repeat + 1}, {workers} worker(s): {doc['missions']} "
                        f"missions in {doc['wall_time_s']:.1f} s = "
                        f"{doc['missions_per_s']:.2f} missions/s (chunks of "
                        f"{doc['chunk_size']})")
                if workers == 1:
                    direct, direct_wall = run_direct(study, doc['chunk_size'])
                    split = timeline, doc
                    runner.append(doc['wall_time_s'] / direct)
                    command.append(timeline['exit'] / direct_wall)
                    outside.append(doc['wall_time_s'] / doc['task_time_s'])
                    inside.append(doc['task_time_s'] / direct)
                    line += (f"; tasks {doc['task_time_s']:.1f} s; direct loop "
                             f"{direct:.1f} s: runner overhead {percent(runner[-1])} "
                             f"(outside the tasks {percent(outside[-1])}, tasks against "
                             f"direct {percent(inside[-1])}); whole command "
                             f"{timeline['exit']:.1f} s against {direct_wall:.1f} s "
                             f"({percent(command[-1])})")
                print(f'{line} (load {os.getloadavg()[0]:.2f})', flush=True)
        print(f'summary over {args.repeats} repeat(s), median (range):')
        for workers, values in rates.items():
            print(f'  {workers} worker(s): {statistics.median(values):.2f} missions/s '
                  f'({min(values):.2f}-{max(values):.2f})')
        for name, values in (('runner overhead (goal: under 5 %)', runner),
                             ('  outside the tasks', outside), ('  tasks against direct', inside),
                             ('whole command against the direct process', command)):
            if values:
                print(f'  {name}: {percent(statistics.median(values))} '
                      f'({percent(min(values))} to {percent(max(values))})')
        if split is not None:
            timeline, doc = split
            print(f"  last 1-worker run: launch to first line (imports, validation, cluster "
                  f"up) {timeline['first_line']:.2f} s; the run's wall time "
                  f"{doc['wall_time_s']:.2f} s (cluster start to stop), its tasks "
                  f"{doc['task_time_s']:.2f} s; launch to exit {timeline['exit']:.2f} s")
    return 0


if __name__ == '__main__':
    sys.exit(main())
