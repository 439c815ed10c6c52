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
direct loop's time leaves out its imports (the worker's count in the study's). It also
prints the whole command's time (launch to exit: imports, validation, the report and its
plots) against the direct process's, and splits the last one-worker run: the start (launch
to the first line, the cluster ready), each chunk (from when the chunk file before it
appeared to when its own did; polled every 20 ms) against the same chunk flown directly,
and the end (the last chunk file to the exit: the cluster's stop and the report). Wall-clock
figures of this machine: quote them with it and the load (printed).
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
import threading
import time

import yaml

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_STUDY = ROOT / 'config' / 'studies' / 'plant_mass_error.yaml'
POLL_S = 0.02   # s between looks at the chunk folder (a chunk lasts seconds)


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
    Run the study command once; return its study.json and its timeline (s since launch).

    The timeline: 'first_line' (the cluster ready), 'chunks' (when each chunk file
    appeared, in order), 'exit'.
    """
    from mission_runner.study_runner import CHUNK_DIR
    launched = time.perf_counter()
    proc = subprocess.Popen([str(executable), str(study), '--workers', str(workers), '--out',
                             str(out), *extra], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    first_line = []
    reader = threading.Thread(target=lambda: first_line.append(
        (proc.stdout.readline(), time.perf_counter() - launched)), daemon=True)
    reader.start()
    seen: dict[str, float] = {}
    while proc.poll() is None:
        for path in (out / CHUNK_DIR).glob('*.parquet') if (out / CHUNK_DIR).is_dir() else ():
            seen.setdefault(path.name, time.perf_counter() - launched)
        time.sleep(POLL_S)
    ended = time.perf_counter() - launched
    stdout, stderr = proc.communicate()
    if proc.returncode:
        sys.exit(f'benchmark_study: study failed:\n{stderr}')
    reader.join()
    timeline = {'first_line': first_line[0][1] if first_line else float('nan'),
                'chunks': sorted(seen.values()), 'exit': ended}
    return json.loads((out / 'study.json').read_text()), timeline


def fly_direct(study: Path, chunk: int) -> None:
    """Fly the study's chunks one after another here; print each one's wall time as JSON."""
    from mission_runner.study_file import load_study
    from mission_runner.study_runner import fly_chunk, missing_chunks
    times = []
    for cell, seeds in missing_chunks(load_study(study), {}, chunk):
        started = time.perf_counter()
        fly_chunk(cell.study, seeds)
        times.append(time.perf_counter() - started)
    print(json.dumps(times))


def run_direct(study: Path, chunk: int) -> tuple[list[float], float]:
    """Fly the chunks in a fresh process (:func:`fly_direct`); its chunk times and its wall."""
    launched = time.perf_counter()
    result = subprocess.run([sys.executable, __file__, '--fly-direct', str(study),
                             '--chunk', str(chunk)], capture_output=True, text=True)
    wall = time.perf_counter() - launched
    if result.returncode:
        sys.exit(f'benchmark_study: direct loop failed:\n{result.stderr}')
    return json.loads(result.stdout.splitlines()[-1]), wall


def print_split(timeline: dict, direct: list[float]) -> None:
    """Print the one-worker run's wall time: start, chunks against the direct ones, end."""
    marks = [timeline['first_line'], *timeline['chunks']]
    chunks = [b - a for a, b in zip(marks, marks[1:])]
    print(f"  last 1-worker run split: launch to first line (imports, cluster up) "
          f"{timeline['first_line']:.2f} s; last chunk file to exit (cluster stop, report) "
          f"{timeline['exit'] - marks[-1]:.2f} s")
    if len(chunks) != len(direct):
        print(f'  (chunk files seen {len(chunks)}, direct chunks {len(direct)}: not split)')
        return
    for i, (study_s, direct_s) in enumerate(zip(chunks, direct)):
        print(f'    chunk {i + 1}: {study_s:.2f} s in the study, {direct_s:.2f} s direct '
              f'({100.0 * (study_s / direct_s - 1.0):+.1f} %)')
    if len(chunks) > 1:
        later, alone = sum(chunks[1:]), sum(direct[1:])
        print(f'    chunks 2..{len(chunks)}: {later:.2f} s against {alone:.2f} s direct '
              f'({100.0 * (later / alone - 1.0):+.1f} %)')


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
    runner, command, split = [], [], None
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
                    split = timeline, direct
                    runner.append(doc['wall_time_s'] / sum(direct))
                    command.append(timeline['exit'] / direct_wall)
                    line += (f'; direct loop {sum(direct):.1f} s: runner overhead '
                             f'{percent(runner[-1])}; whole command {timeline["exit"]:.1f} s '
                             f'against {direct_wall:.1f} s ({percent(command[-1])})')
                print(f'{line} (load {os.getloadavg()[0]:.2f})', flush=True)
        print(f'summary over {args.repeats} repeat(s), median (range):')
        for workers, values in rates.items():
            print(f'  {workers} worker(s): {statistics.median(values):.2f} missions/s '
                  f'({min(values):.2f}-{max(values):.2f})')
        if runner:
            print(f'  runner overhead {percent(statistics.median(runner))} '
                  f'({percent(min(runner))} to {percent(max(runner))}); whole command '
                  f'{percent(statistics.median(command))} ({percent(min(command))} to '
                  f'{percent(max(command))}) (goal: runner overhead under 5 %)')
            print_split(*split)
    return 0


if __name__ == '__main__':
    sys.exit(main())
