#!/usr/bin/env python3
"""Benchmark the lockstep node graph on the paper mission (a benchmark, not a test).

    python scripts/benchmark_graph.py [--runs N] [--seed S]

Flies the mission N times with scripts/run_mission.sh (recorder on) and once with the
offline runner, then prints, per run: the lockstep real-time factor measured by
quad_sim_node from step 0 to the last step, the state-to-wrench round trip of the attitude
loop (median and 95th percentile), and the CPU seconds of every node, which shows where the
time goes. Figures are wall-clock measurements of this machine: quote them with it.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from quad_common.run_output import describe_machine

ROOT = Path(__file__).resolve().parent.parent
PACE = re.compile(r'([\d.]+) s of sim time in ([\d.]+) s of wall time: ([\d.]+)x real time'
                  r'; state-to-wrench round trip median ([\d.]+) ms, p95 ([\d.]+) ms')
CPU = re.compile(r'([\d.]+) s of CPU time')
NODES = ('quad_sim_node', 'attitude_pd_node', 'smc_guidance_node', 'waypoint_manager_node',
         'mcap_recorder')


def fly(out: Path, seed: int) -> dict:
    env = dict(os.environ)
    env.pop('ROS_DOMAIN_ID', None)
    result = subprocess.run([str(ROOT / 'scripts/run_mission.sh'), '--seed', str(seed),
                             '--out', str(out)], capture_output=True, text=True, env=env)
    if result.returncode != 0:
        sys.exit(f'benchmark_graph: run_mission.sh failed ({result.returncode}):\n'
                 f'{result.stdout}{result.stderr}')
    sim_log = (out / 'logs/quad_sim_node.log').read_text()
    pace = PACE.search(sim_log)
    if pace is None:
        sys.exit(f'benchmark_graph: no pace line in {out}/logs/quad_sim_node.log')
    cpu = {}
    for node in NODES:
        found = CPU.findall((out / 'logs' / f'{node}.log').read_text())
        cpu[node] = float(found[-1]) if found else float('nan')
    sim_s, wall_s, factor, median_ms, p95_ms = (float(g) for g in pace.groups())
    return {'sim_s': sim_s, 'wall_s': wall_s, 'factor': factor, 'median_ms': median_ms,
            'p95_ms': p95_ms, 'cpu': cpu}


def offline_factor(out: Path, seed: int) -> str:
    runner = ROOT / 'install/mission_runner/lib/mission_runner/offline_runner'
    result = subprocess.run([str(runner), '--config', str(ROOT / 'config/paper_mission.yaml'),
                             '--seed', str(seed), '--out', str(out)],
                            capture_output=True, text=True, check=True)
    return result.stdout.strip().splitlines()[-1].strip()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--runs', type=int, default=3, help='lockstep graph runs (default 3)')
    parser.add_argument('--seed', type=int, default=0, help='wind seed (default 0)')
    args = parser.parse_args()
    if args.runs < 1:
        parser.error('--runs: expected an integer >= 1')
    print(f'machine: {describe_machine()}')
    with tempfile.TemporaryDirectory(prefix='benchmark_graph_') as tmp:
        runs = [fly(Path(tmp) / f'run{i}', args.seed) for i in range(args.runs)]
        offline = offline_factor(Path(tmp) / 'offline', args.seed)
    print(f'paper mission, seed {args.seed}, lockstep, recorder on, {args.runs} runs:')
    print('run | sim s | wall s | x real time | round trip median ms | p95 ms | CPU s: '
          + ', '.join(NODES))
    for i, r in enumerate(runs):
        cpu = ', '.join(f"{r['cpu'][n]:.2f}" for n in NODES)
        print(f"{i + 1} | {r['sim_s']:.2f} | {r['wall_s']:.2f} | {r['factor']:.2f} | "
              f"{r['median_ms']:.3f} | {r['p95_ms']:.3f} | {cpu}")
    print(f"median real-time factor: {statistics.median(r['factor'] for r in runs):.2f}x")
    print(f'offline runner, same mission: {offline}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
