#!/usr/bin/env python3
"""
Benchmark the node graph on the paper mission (a benchmark, not a test).

    python scripts/benchmark_graph.py [--runs N] [--seed S] [--attitude-rates 500 100]
                                      [--config FILE] [--compose inner-loop stack none]
    python scripts/benchmark_graph.py --realtime 1 2 [--seed S] [--config FILE]
                                      [--compose inner-loop stack none]

Lockstep (the default): for each attitude rate (the config's ``attitude_rate`` replaced,
everything else as in the config), flies the mission N times with scripts/run_mission.sh
(recorder on) and once with the offline runner, then prints, per run: the lockstep real-time
factor measured by quad_sim_node from step 0 to the last step, the state-to-wrench round
trip of the attitude loop (median and 95th percentile), the CPU seconds of every process
(where the time goes), the bag's size per second of sim time and whether bag_summary found
every stream complete. It ends with a README-ready table of the medians. ``--compose``
flies each rate once per way of composing the loop's nodes into processes (run_mission.sh's
option: ``inner-loop``, its default, ``stack``, ``none``), the ways alternated.

``--realtime F ...``: flies the config as it is at each real-time factor F and each
``--compose`` way (default ``inner-loop``, run_mission.sh's default), once on the
machine as it is and once with one core kept busy by a spinning process of this script,
and prints the attitude PD's setpoint latency summary of each run (median / p99 / max, sim
time) with the pace the simulator kept, as a README-ready table.

Figures are wall-clock measurements of this machine: quote them with it.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import re
import statistics
import subprocess
import sys
import tempfile

from quad_common.run_output import describe_machine
import yaml

ROOT = Path(__file__).resolve().parent.parent
PACE = re.compile(r'([\d.]+) s of sim time in ([\d.]+) s of wall time: ([\d.]+)x real time'
                  r'(?:; state-to-wrench round trip median ([\d.]+) ms, p95 ([\d.]+) ms)?')
LATENCY = re.compile(r'setpoint latency over (\d+) setpoints: median (\d+) ms, p99 (\d+) ms, '
                     r'max (\d+) ms of sim time; (\d+) above')
CPU = re.compile(r'([\d.]+) s of CPU time')
OFFLINE = re.compile(r'([\d.]+) s wall time, ([\d.]+)x real time')
PROCESSES = {'inner-loop': ('inner_loop', 'smc_guidance_node', 'waypoint_manager_node',
                            'mcap_recorder'),
             'stack': ('flight_stack', 'mcap_recorder'),
             'none': ('quad_sim_node', 'attitude_pd_node', 'smc_guidance_node',
                      'waypoint_manager_node', 'mcap_recorder')}
"""The processes of each ``--compose`` way, the simulator's first."""


def config_at(rate: float, base: Path, folder: Path) -> Path:
    """Return ``base`` with the shared ``attitude_rate`` set to ``rate`` (Hz)."""
    sections = yaml.safe_load(base.read_text())
    sections['/**']['ros__parameters']['attitude_rate'] = float(rate)
    path = folder / f'config_{rate:g}Hz.yaml'
    path.write_text(yaml.safe_dump(sections, sort_keys=False))
    return path


def fly(config: Path, out: Path, seed: int, compose: str,
        realtime: float | None = None) -> dict:
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)
    pace_args = [] if realtime is None else ['--realtime', f'{realtime:g}']
    result = subprocess.run([str(ROOT / 'scripts/run_mission.sh'), '--config', str(config),
                             '--seed', str(seed), '--out', str(out), '--compose', compose,
                             *pace_args], capture_output=True, text=True, env=env)
    complete = 'MISSING' not in result.stdout and 'GAPS' not in result.stdout
    if result.returncode != 0 and complete and realtime is None:  # a lost message: in the table
        sys.exit(f'benchmark_graph: run_mission.sh failed ({result.returncode}):\n'
                 f'{result.stdout}{result.stderr}')
    processes = PROCESSES[compose]
    texts = {process: (out / 'logs' / f'{process}.log').read_text() for process in processes}
    pace = PACE.search(texts[processes[0]])
    if pace is None:
        sys.exit(f'benchmark_graph: no pace line in {out}/logs/{processes[0]}.log')
    cpu = {}
    for process, text in texts.items():
        found = CPU.findall(text)
        cpu[process] = float(found[-1]) if found else float('nan')
    sim_s, wall_s, factor, median_ms, p95_ms = (float(g or 'nan') for g in pace.groups())
    bag_bytes = sum(f.stat().st_size for f in (out / 'bag').iterdir())
    # The PD's summary line, in whichever process's log it ran.
    latency = next(filter(None, (LATENCY.search(text) for text in texts.values())), None)
    return {'sim_s': sim_s, 'wall_s': wall_s, 'factor': factor, 'median_ms': median_ms,
            'p95_ms': p95_ms, 'cpu': cpu, 'kb_per_sim_s': bag_bytes / 1e3 / sim_s,
            'complete': complete, 'mission_ok': result.returncode == 0,
            'latency': None if latency is None else tuple(int(g) for g in latency.groups())}


def fly_realtime(config: Path, folder: Path, seed: int, factors: list[float],
                 ways: list[str]) -> int:
    """
    Return the real-time latency table: each factor and way.

    Idle and with one core kept busy.
    """
    rows = []
    for factor, compose in ((f, c) for f in factors for c in ways):
        row = []
        for busy in (False, True):
            spinner = (subprocess.Popen([sys.executable, '-c', 'while True: pass'])
                       if busy else None)
            try:
                run = fly(config, folder / f"x{factor:g}_{compose}_{'busy' if busy else 'idle'}",
                          seed, compose, factor)
            finally:
                if spinner is not None:
                    spinner.kill()
                    spinner.wait()
            if run['latency'] is None:
                sys.exit(f'benchmark_graph: no setpoint latency summary in the PD log '
                         f'(x{factor:g}, --compose {compose})')
            count, median, p99, worst, above = run['latency']
            row.append(f"{median} / {p99} / {worst} ({above} above 30 ms; "
                       f"{run['factor']:.2f}x; {'completed' if run['mission_ok'] else 'FAILED'})")
            print(f"x{factor:g} --compose {compose}, {'one core busy' if busy else 'as it is'}: "
                  f"latency over {count} setpoints median {median} ms, p99 {p99} ms, max "
                  f"{worst} ms; simulator at {run['factor']:.2f}x real time; run_mission.sh "
                  f"{'completed' if run['mission_ok'] else 'FAILED'}")
        rows.append((factor, compose, row))
    print('\n| `--realtime` | `--compose` | machine as it is: median / p99 / max (ms) '
          '| one core kept busy |')
    print('|---|---|---|---|')
    for factor, compose, (idle, busy) in rows:
        print(f'| {factor:g} | {compose} | {idle} | {busy} |')
    return 0


def offline_factor(config: Path, out: Path, seed: int) -> float:
    runner = ROOT / 'install/mission_runner/lib/mission_runner/offline_runner'
    result = subprocess.run([str(runner), '--config', str(config), '--seed', str(seed),
                             '--out', str(out)], capture_output=True, text=True, check=True)
    found = OFFLINE.search(result.stdout)
    if found is None:
        sys.exit(f'benchmark_graph: no pace line from the offline runner:\n{result.stdout}')
    return float(found.group(2))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=3, help='lockstep graph runs (default 3)')
    parser.add_argument('--seed', type=int, default=0, help='wind seed (default 0)')
    parser.add_argument('--attitude-rates', type=float, nargs='+', default=[500.0, 100.0],
                        help='attitude rates (Hz) to fly (default 500 100)')
    parser.add_argument('--config', type=Path, default=ROOT / 'config/paper_mission.yaml',
                        help='mission config (default config/paper_mission.yaml)')
    parser.add_argument('--compose', nargs='+', choices=tuple(PROCESSES),
                        help="run_mission.sh's --compose: the ways to fly (default its own, "
                             'inner-loop)')
    parser.add_argument('--realtime', type=float, nargs='+', metavar='F',
                        help='instead: real-time runs at these factors, idle and one core busy')
    args = parser.parse_args()
    if args.runs < 1:
        parser.error('--runs: expected an integer >= 1')
    if args.realtime and min(args.realtime) <= 0:
        parser.error('--realtime: expected factors > 0')
    machine = describe_machine()
    print(f'machine: {machine}')
    if args.realtime:
        with tempfile.TemporaryDirectory(prefix='benchmark_graph_') as tmp:
            return fly_realtime(args.config, Path(tmp), args.seed, args.realtime,
                                args.compose or ['inner-loop'])
    ways = args.compose or ['inner-loop']
    rows = []
    with tempfile.TemporaryDirectory(prefix='benchmark_graph_') as tmp:
        for rate in args.attitude_rates:
            config = config_at(rate, args.config, Path(tmp))
            runs: dict[str, list[dict]] = {compose: [] for compose in ways}
            for i in range(args.runs):       # the ways alternated: the same hour for each
                for compose in ways:
                    out = Path(tmp) / f'{rate:g}Hz_{compose}_run{i}'
                    runs[compose].append(fly(config, out, args.seed, compose))
            offline = offline_factor(config, Path(tmp) / f'{rate:g}Hz_offline', args.seed)
            for compose, flown in runs.items():
                print(f'\npaper mission, seed {args.seed}, attitude loop {rate:g} Hz, lockstep, '
                      f'recorder on, --compose {compose}, {args.runs} runs:')
                print('run | sim s | wall s | x real time | round trip median ms | p95 ms | '
                      'kB per sim s | streams complete | CPU s: ' + ', '.join(PROCESSES[compose]))
                for i, r in enumerate(flown):
                    cpu = ', '.join(f"{r['cpu'][n]:.2f}" for n in PROCESSES[compose])
                    print(f"{i + 1} | {r['sim_s']:.2f} | {r['wall_s']:.2f} | {r['factor']:.2f} | "
                          f"{r['median_ms']:.3f} | {r['p95_ms']:.3f} | {r['kb_per_sim_s']:.1f} | "
                          f"{'yes' if r['complete'] else 'NO'} | {cpu}")
                rows.append((rate, compose, flown, offline))
            print(f'offline runner: {offline:.1f}x real time')
    print(f'\nREADME table (medians of {args.runs} runs; {machine}):\n')
    print('| attitude loop | `--compose` | graph x real time | round trip median / p95 (ms) | '
          'CPU s of each process | bag kB per sim s | every stream complete '
          '| offline runner x real time |')
    print('|---|---|---|---|---|---|---|---|')
    for rate, compose, flown, offline in rows:
        med = {key: statistics.median(r[key] for r in flown)
               for key in ('factor', 'median_ms', 'p95_ms', 'kb_per_sim_s')}
        cpu = ', '.join(f"{n} {statistics.median(r['cpu'][n] for r in flown):.2f}"
                        for n in PROCESSES[compose])
        complete = 'yes' if all(r['complete'] for r in flown) else 'NO'
        print(f"| {rate:g} Hz | {compose} | {med['factor']:.2f} | {med['median_ms']:.2f} / "
              f"{med['p95_ms']:.2f} | {cpu} | {med['kb_per_sim_s']:.0f} | {complete} | "
              f'{offline:.1f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
