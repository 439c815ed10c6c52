#!/usr/bin/env python3
"""
How much setpoint latency the SMC law of eq. 23 tolerates on the paper mission (a study).

    python scripts/latency_margin.py [--seeds N] [--max-steps D] [--workers W]

Flies the paper mission offline (``ClosedLoop``, seeds 0..N-1) with the setpoints of every
tick reaching the attitude PD d = 0..D attitude steps late (1 / attitude_rate each: 2 ms at
the 500 Hz default), as they do in the real-time graph (``attitude_pd_node`` measures its
latency there), and prints per latency how many missions completed within
``--max-duration`` of sim time and their mission times. The figures are sim-time results,
the same on any machine.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import os
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config' / 'paper_mission.yaml'


def fly(seed: int, delay_steps: int, max_duration: float) -> float | None:
    """Mission time (s) of seed ``seed`` with ``delay_steps`` of latency; None: not completed."""
    from mission_runner.closed_loop import ClosedLoop
    from mission_runner.mission_config import MissionConfig
    mission = MissionConfig.from_file(CONFIG, seed)
    loop = ClosedLoop(mission, setpoint_delay_steps=delay_steps)
    if not loop.run(max_duration):
        return None
    return loop.sequencer.complete_tick * mission.guidance.sampling_time


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--seeds', type=int, default=10)
    parser.add_argument('--max-steps', type=int, default=8)
    parser.add_argument('--max-duration', type=float, default=60.0,
                        help='sim time (s) after which a mission counts as failed')
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    args = parser.parse_args()
    if args.seeds < 1 or args.max_steps < 0 or args.workers < 1 or args.max_duration <= 0:
        parser.error('expected --seeds >= 1, --max-steps >= 0, --workers >= 1 and '
                     '--max-duration > 0')
    try:
        from mission_runner.mission_config import MissionConfig
        step_ms = MissionConfig.from_file(CONFIG).plant.attitude_step_ns / 1e6
    except ImportError as err:
        sys.exit(f'latency_margin: {err}: run it in `source scripts/setup_env.sh`')
    delays = range(args.max_steps + 1)
    seeds = range(args.seeds)
    with ProcessPoolExecutor(args.workers) as pool:
        times = {d: list(pool.map(fly, seeds, [d] * len(seeds),
                                  [args.max_duration] * len(seeds))) for d in delays}
    print(f'latency_margin: paper mission, seeds 0..{args.seeds - 1}, completed within '
          f'{args.max_duration:g} s of sim time')
    print('| setpoint latency (ms of sim time) | completed | mission time, min / max (s) |')
    print('|---|---|---|')
    for d in delays:
        done = [t for t in times[d] if t is not None]
        span = f'{min(done):.2f} / {max(done):.2f}' if done else '-'
        print(f'| {d * step_ms:g} | {len(done)} of {len(seeds)} | {span} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
