#!/usr/bin/env python3
"""
Benchmark the study runner: missions/s by workers, and its overhead (a benchmark).

    flock -x /work/cpu.lock python scripts/benchmark_study.py [--study FILE] [--seeds N]
        [--workers 1 2 ...]

Runs the installed ``study`` command on one study (default
``config/studies/plant_mass_error.yaml`` cut to its first two cells and ``--seeds`` seeds,
default 200) once per worker count (default 1, 2 and every core), each a fresh local Dask
cluster from start to the last chunk written, and prints missions/s from its study.json.
Then it flies the same chunks of the one-worker run by calling the batch loop directly
(:func:`mission_runner.study_runner.fly_chunk`, one chunk after the other in this process:
what the one worker did, without Dask, Parquet or progress), and prints the runner's
overhead, its wall time over the direct one, minus 1 (goal: under 5 %). It splits the
one-worker run's wall time too: the start (command launched to its first line, the cluster
ready), each chunk (from when the chunk file before it appeared on disk to when its own did;
the files are polled every 20 ms) against the same chunk flown directly, and the end (last
chunk file to the process's exit: the cluster's stop and the outputs). Wall-clock figures
of this machine: quote them with it and the load (printed).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import threading
import time

import yaml

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_STUDY = ROOT / 'config' / 'studies' / 'plant_mass_error.yaml'


def cut_study(study: Path, seeds: int, folder: Path) -> Path:
    """Return the study with ``seeds`` seeds a cell and its first axis cut to two values."""
    data = yaml.safe_load(study.read_text())
    data['config'] = str((study.parent / data['config']).resolve())
    data['seeds'] = {'start': data['seeds']['start'], 'count': seeds}
    first = next(iter(data['axes']))
    data['axes'][first] = data['axes'][first][:2]
    path = folder / f'bench_{study.name}'
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


POLL_S = 0.02   # s between looks at the chunk folder (a chunk lasts seconds)


def run_study(executable: Path, study: Path, workers: int, out: Path) -> tuple[dict, dict]:
    """
    Run the study command once; return its study.json and its timeline (s since launch).

    The timeline: 'first_line' (the cluster ready), 'chunks' (when each chunk file
    appeared, in order), 'exit'.
    """
    from mission_runner.study_runner import CHUNK_DIR
    launched = time.perf_counter()
    proc = subprocess.Popen([str(executable), str(study), '--workers', str(workers), '--out',
                             str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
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


def direct_chunks_s(study: Path, chunk: int) -> tuple[list[float], int]:
    """Wall time of each of the study's chunks flown one after another in this process."""
    from mission_runner.study_file import load_study
    from mission_runner.study_runner import fly_chunk, missing_chunks
    plan = load_study(study)
    times = []
    for cell, seeds in missing_chunks(plan, {}, chunk):
        started = time.perf_counter()
        fly_chunk(cell.study, seeds)
        times.append(time.perf_counter() - started)
    return times, plan.missions


def print_split(timeline: dict, direct: list[float]) -> None:
    """Print the one-worker run's wall time: start, chunks against the direct ones, end."""
    marks = [timeline['first_line'], *timeline['chunks']]
    chunks = [b - a for a, b in zip(marks, marks[1:])]
    print(f"  1-worker run split: launch to first line (imports, cluster up) "
          f"{timeline['first_line']:.2f} s; last chunk file to exit (cluster stop, outputs) "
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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--study', type=Path, default=DEFAULT_STUDY)
    parser.add_argument('--seeds', type=int, default=200)
    parser.add_argument('--workers', type=int, nargs='+',
                        default=sorted({1, 2, os.cpu_count() or 1}))
    args = parser.parse_args()
    try:
        from ament_index_python.packages import get_package_prefix
        from quad_common.run_output import describe_machine
        executable = Path(get_package_prefix('mission_runner')) / 'lib' / 'mission_runner'
    except (ImportError, LookupError) as err:
        sys.exit(f'benchmark_study: {err}: run it in `source scripts/setup_env.sh`')
    print(f'benchmark_study: {describe_machine()}; load {os.getloadavg()[0]:.2f}', flush=True)
    with tempfile.TemporaryDirectory() as folder:
        study = cut_study(args.study, args.seeds, Path(folder))
        one = timeline = None
        for workers in args.workers:
            doc, times = run_study(executable / 'study', study, workers,
                                   Path(folder) / f'w{workers}')
            if workers == 1 and one is None:
                one, timeline = doc, times
            print(f"  {workers} worker(s): {doc['missions']} missions in "
                  f"{doc['wall_time_s']:.1f} s = {doc['missions_per_s']:.2f} missions/s "
                  f"(chunks of {doc['chunk_size']})", flush=True)
        if one is not None:
            direct, missions = direct_chunks_s(study, one['chunk_size'])
            wall = sum(direct)
            print(f"  direct batch loop, the 1-worker chunks in this process: {wall:.1f} s = "
                  f"{missions / wall:.2f} missions/s; runner overhead "
                  f"{100.0 * (one['wall_time_s'] / wall - 1.0):+.1f} % "
                  f"(load now {os.getloadavg()[0]:.2f})")
            print_split(timeline, direct)
    return 0


if __name__ == '__main__':
    sys.exit(main())
