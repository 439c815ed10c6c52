#!/usr/bin/env python3
"""
Benchmark the vectorised Monte Carlo on the paper mission (a benchmark, not a test).

    python scripts/benchmark_monte_carlo.py [--runs N] [--seed S] [--workers W]

Flies N paper missions (default 1000, seeds S .. S+N-1) exactly as ``monte_carlo`` does
(vectorised batches, one per worker process, default one per core), then one mission with
the single-mission ``ClosedLoop`` of the offline runner, and prints the wall time, missions
per second, the speed-up over flying them one by one, the success rate and the machine.
Wall-clock figures of this machine: quote them with it (and with its load: CPU time is
printed too, so a busy machine shows as wall >> CPU / workers).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import resource
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config' / 'paper_mission.yaml'


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=1000)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    if args.runs < 1 or args.workers < 1 or args.seed < 0:
        parser.error('expected --runs >= 1, --workers >= 1 and --seed >= 0')
    try:
        from mission_runner.monte_carlo import Study, simulate
        from quad_common.run_output import describe_machine
        from mission_runner.closed_loop import ClosedLoop
        from mission_runner.mission_config import MissionConfig
    except ImportError as err:
        sys.exit(f'benchmark_monte_carlo: {err}: run it in `source scripts/setup_env.sh`')

    study = Study(CONFIG)
    seeds = list(range(args.seed, args.seed + args.runs))
    workers = min(args.workers, args.runs)
    print(f'benchmark_monte_carlo: {args.runs} paper missions, seeds {seeds[0]}..{seeds[-1]}, '
          f'{workers} worker(s)', flush=True)
    cpu_before = _cpu_seconds()
    started = time.perf_counter()
    results = simulate(study, seeds, workers)
    wall = time.perf_counter() - started
    cpu = _cpu_seconds() - cpu_before
    sim = float(results['sim_time_s'].sum())

    single = ClosedLoop(MissionConfig.from_file(CONFIG, seeds[0]))
    single_started = time.perf_counter()
    single.run(study.duration_s())
    single_wall = time.perf_counter() - single_started
    single_sim = single.time_ns / 1e9

    print(f'  wall time      {wall:.1f} s for {args.runs} missions '
          f'({args.runs / wall:.1f} missions/s; {sim:.0f} s of sim time, '
          f'{sim / wall:.0f}x real time); goal: 1000 in under 60 s')
    print(f'  CPU time       {cpu:.1f} s in the worker processes and this one '
          f'({cpu / wall:.2f} cores busy on average)')
    print(f'  one by one     {single_wall:.2f} s for one mission with ClosedLoop '
          f'({single_sim:.1f} s sim): {args.runs} would take ~{single_wall * args.runs:.0f} s; '
          f'speed-up {single_wall * args.runs / wall:.1f}x')
    print(f"  success rate   {100.0 * results['completed'].mean():.1f} % "
          f"({int(results['completed'].sum())} of {args.runs})")
    print(f'  machine        {describe_machine()}, load average {os.getloadavg()[0]:.2f} now')
    return 0


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


if __name__ == '__main__':
    sys.exit(main())
