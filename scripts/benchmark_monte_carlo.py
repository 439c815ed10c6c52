#!/usr/bin/env python3
"""
Benchmark the vectorised Monte Carlo and the offline runner on the paper mission.

    python scripts/benchmark_monte_carlo.py [--runs N] [--workers W] [--sizes 1,10,...]
                                            [--reference | --no-reference] [--profile]

A benchmark, not a test: it prints figures of this machine (quote them with it and its load;
CPU time is printed too, so a busy machine shows as wall >> CPU / workers). In one run:

1. the first (cold) run: one mission in a fresh process with an empty numba cache, so every
   compiled function is compiled, then the same with the cache it left (what every later
   process pays);
2. missions per second of the compiled batch (``monte_carlo``'s path: one batch per worker
   process, default one per core) for each size of ``--sizes`` (default 1, 10, 100, 1000,
   10 000), with the success rate and the peak memory (largest resident set of a process);
3. N paper missions (``--runs``, default 1000, seeds 0 .. N-1) on today's path and on the
   numpy reference (``kernel='numpy'``, every attitude step in numpy calls), and the ratio;
   their metrics must agree (checked, printed);
4. the offline runner's loop (``ClosedLoop``, one vehicle): three flights of seed 0, in x
   real time;
5. ``--profile``: where the batch's time goes: cProfile of 500 missions in this process
   (the compiled steps against the Python at the ticks), then inside the compiled steps: CPU
   microseconds per attitude step of one kernel call of 50 steps on those 500 rows at 10 s
   of flight, with the per-step metrics and without (median of 15 alternated calls).
"""

from __future__ import annotations

import argparse
import cProfile
import os
from pathlib import Path
import pstats
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config' / 'paper_mission.yaml'
COLD_RUN = ('import time; t = time.perf_counter(); '
            'from mission_runner.batch_loop import BatchClosedLoop; '
            'from mission_runner.mission_config import MissionConfig; '
            f'BatchClosedLoop(MissionConfig.from_file({str(CONFIG)!r}), [0]).run(1.0); '
            'print(time.perf_counter() - t)')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=1000, help='missions of the comparison')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--sizes', default='1,10,100,1000,10000',
                        help='comma-separated batch sizes of the scaling table')
    parser.add_argument('--reference', action=argparse.BooleanOptionalAction, default=True,
                        help='also fly --runs missions on the numpy reference (default: yes)')
    parser.add_argument('--profile', action='store_true', help='profile 500 missions')
    args = parser.parse_args()
    try:
        sizes = [int(s) for s in args.sizes.split(',')]
    except ValueError:
        parser.error(f'--sizes: expected comma-separated integers, got {args.sizes!r}')
    if args.runs < 1 or args.workers < 1 or min(sizes) < 1:
        parser.error('expected --runs >= 1, --workers >= 1 and --sizes >= 1')
    try:
        from mission_runner.closed_loop import ClosedLoop
        from mission_runner.mission_config import MissionConfig
        from mission_runner.monte_carlo import Study, metric_columns, simulate
        from quad_common.run_output import describe_machine
    except ImportError as err:
        sys.exit(f'benchmark_monte_carlo: {err}: run it in `source scripts/setup_env.sh`')

    print(f'benchmark_monte_carlo: paper mission, {args.workers} worker(s); '
          f'{describe_machine()}; load average {os.getloadavg()[0]:.2f} at the start',
          flush=True)
    cold, warm = first_runs()
    print(f'  first run      {cold:.1f} s for one mission in a new process with an empty numba '
          f'cache (compiles); {warm:.1f} s with the cache it left', flush=True)

    simulate(Study(CONFIG), [0], 1)   # builds numba's cache here, if this checkout has none
    print('  batch size | wall (s) | missions/s | CPU (s) | success | peak memory (MB)')
    compiled = {}
    for n in sizes:
        results, wall, cpu = timed(simulate, Study(CONFIG), list(range(n)), args.workers)
        compiled[n] = (results, wall)
        print(f'  {n:10d} | {wall:8.2f} | {n / wall:10.1f} | {cpu:7.1f} | '
              f"{100.0 * results['completed'].mean():6.1f} % | {peak_memory_mb():.0f}",
              flush=True)

    if args.reference:
        seeds = list(range(args.runs))
        if args.runs in compiled:
            fast, fast_wall = compiled[args.runs]
        else:
            fast, fast_wall, _ = timed(simulate, Study(CONFIG), seeds, args.workers)
        slow, slow_wall, slow_cpu = timed(simulate, Study(CONFIG, kernel='numpy'), seeds,
                                          args.workers)
        worst = max_difference(metric_columns(fast), metric_columns(slow))
        print(f'  {args.runs} missions: compiled {fast_wall:.2f} s, numpy reference '
              f'{slow_wall:.2f} s ({slow_cpu:.1f} s CPU): {slow_wall / fast_wall:.1f}x faster; '
              f"success {100.0 * fast['completed'].mean():.1f} % and "
              f"{100.0 * slow['completed'].mean():.1f} %; largest metric difference "
              f'{worst:.3g}', flush=True)

    speeds = []
    for _ in range(3):
        single = ClosedLoop(MissionConfig.from_file(CONFIG, 0))
        started = time.perf_counter()
        single.run(Study(CONFIG).duration_s())
        speeds.append(single.time_ns / 1e9 / (time.perf_counter() - started))
    print(f'  offline runner ClosedLoop, seed 0 ({single.time_ns / 1e9:.1f} s sim): '
          f"{', '.join(f'{s:.0f}x' for s in speeds)} real time (median {np.median(speeds):.0f}x)")
    if args.profile:
        profile(Study(CONFIG))
    print(f'  load average {os.getloadavg()[0]:.2f} at the end')
    return 0


def first_runs() -> tuple[float, float]:
    """Wall seconds of one short mission in a new process: empty numba cache, then warm."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        times = []
        for _ in range(2):
            started = time.perf_counter()
            subprocess.run([sys.executable, '-c', COLD_RUN], env=env, check=True,
                           capture_output=True)
            times.append(time.perf_counter() - started)
    return times[0], times[1]


def timed(function, *args):
    """``function(*args)``, its wall time and the CPU time of this process and its children."""
    cpu_before = cpu_seconds()
    started = time.perf_counter()
    result = function(*args)
    return result, time.perf_counter() - started, cpu_seconds() - cpu_before


def cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def peak_memory_mb() -> float:
    """Return the largest resident set so far of this process or a finished worker (MB)."""
    return max(resource.getrusage(who).ru_maxrss
               for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)) / 1024.0


def max_difference(a: dict, b: dict) -> float:
    """Return the largest absolute difference between two runs' metric columns (NaN = NaN)."""
    worst = 0.0
    for name, (values, _) in a.items():
        other = b[name][0]
        if not np.array_equal(np.isnan(values), np.isnan(other)):
            return float('inf')
        finite = ~np.isnan(values)
        if finite.any():
            worst = max(worst, float(np.abs(values[finite] - other[finite]).max()))
    return worst


def profile(study) -> None:
    """Where 500 missions' time goes in one process: the compiled steps against Python."""
    from mission_runner.batch_loop import BatchClosedLoop
    loop = BatchClosedLoop(study.mission(), list(range(500)))
    profiler = cProfile.Profile()
    started = time.perf_counter()
    profiler.runcall(loop.run, study.duration_s())
    wall = time.perf_counter() - started
    stats = pstats.Stats(profiler)
    total = sum(row[2] for row in stats.stats.values())   # tottime of every function
    kernel = sum(row[2] for key, row in stats.stats.items()
                 if key[2] == 'fly' and key[0].endswith('flight_kernel.py'))
    print(f'  profile: 500 missions in one process, {wall:.1f} s wall under cProfile; '
          f'compiled steps {100.0 * kernel / total:.0f} %, Python at the ticks '
          f'{100.0 * (total - kernel) / total:.0f} %; the largest Python parts:')
    rows = sorted(((row[2], key) for key, row in stats.stats.items()), reverse=True)
    for seconds, (file, line, name) in rows[1:9]:
        print(f'    {100.0 * seconds / total:5.1f} %  {Path(file).name}:{line} {name}')
    with_metrics, without = kernel_split(study)
    print(f'  inside the compiled steps: {with_metrics:.3f} us of CPU per attitude step with the '
          f'per-step metrics, {without:.3f} us without (PD, allocation, two RK4 physics '
          f'steps): the metrics {with_metrics - without:.3f} us')


def kernel_split(study, rows: int = 500, steps: int = 50) -> tuple[float, float]:
    """CPU us per attitude step of one kernel call, with the per-step metrics and without."""
    from mission_runner.batch_loop import BatchClosedLoop
    from mission_runner.flight_kernel import FlightKernel
    loop = BatchClosedLoop(study.mission(), list(range(rows)))
    loop.run(10.0)   # mid-flight: between w2 and w3
    kernel = FlightKernel(study.mission())
    counts = np.full(rows, steps, dtype=np.int64)
    times = {True: [], False: []}
    for _ in range(16):
        for accounted in times:
            states = loop.state
            started = time.process_time()
            kernel.fly(states, counts, loop.thrust, loop.attitude_setpoint, loop.wind_force,
                       loop.metrics if accounted else None, loop.sequencer if accounted else None)
            times[accounted].append(time.process_time() - started)
    return tuple(1e6 * float(np.median(times[a][1:])) / (rows * steps) for a in (True, False))


if __name__ == '__main__':
    sys.exit(main())
