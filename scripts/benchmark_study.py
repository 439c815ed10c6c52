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
overhead, its wall time over the direct one, minus 1 (goal: under 5 %). Wall-clock figures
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


def run_study(executable: Path, study: Path, workers: int, out: Path) -> dict:
    """One run of the study command; its study.json."""
    result = subprocess.run([str(executable), str(study), '--workers', str(workers),
                             '--out', str(out)], capture_output=True, text=True)
    if result.returncode:
        sys.exit(f'benchmark_study: study failed:\n{result.stderr}')
    return json.loads((out / 'study.json').read_text())


def direct_wall_s(study: Path, chunk: int) -> tuple[float, int]:
    """Wall time of flying the study's chunks one after another in this process."""
    from mission_runner.study_file import load_study
    from mission_runner.study_runner import fly_chunk, missing_chunks
    plan = load_study(study)
    chunks = missing_chunks(plan, {}, chunk)
    started = time.perf_counter()
    for cell, seeds in chunks:
        fly_chunk(cell.study, seeds)
    return time.perf_counter() - started, plan.missions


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
        one = None
        for workers in args.workers:
            doc = run_study(executable / 'study', study, workers, Path(folder) / f'w{workers}')
            one = one or (doc if workers == 1 else None)
            print(f"  {workers} worker(s): {doc['missions']} missions in "
                  f"{doc['wall_time_s']:.1f} s = {doc['missions_per_s']:.2f} missions/s "
                  f"(chunks of {doc['chunk_size']})", flush=True)
        if one is not None:
            wall, missions = direct_wall_s(study, one['chunk_size'])
            print(f"  direct batch loop, the 1-worker chunks in this process: {wall:.1f} s = "
                  f"{missions / wall:.2f} missions/s; runner overhead "
                  f"{100.0 * (one['wall_time_s'] / wall - 1.0):+.1f} % "
                  f"(load now {os.getloadavg()[0]:.2f})")
    return 0


if __name__ == '__main__':
    sys.exit(main())
