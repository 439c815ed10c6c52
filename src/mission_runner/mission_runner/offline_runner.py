"""
Fly a mission in one process (the fast path): ``offline_runner [--config F] [--seed N] ...``.

Writes ``history.npz`` (the time history, names in
:class:`mission_runner.closed_loop.FlightHistory`) and ``summary.json`` (waypoint detection
times, final position, condition (22) per segment) into the output folder, prints the
summary, and exits 0 only when the mission completed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time

from mission_runner.closed_loop import ClosedLoop
from mission_runner.mission_config import (add_max_duration_option, check_max_duration_option,
                                           config_max_duration_s, MissionConfig)
import numpy as np
from quad_common.params import ConfigError
from quad_common.run_output import run_output_dir

PROG = 'offline_runner'


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.strip().splitlines()[0])
    parser.add_argument('--config', type=Path, required=True,
                        help='ROS 2 parameter file of the mission, e.g. config/paper_mission.yaml')
    parser.add_argument('--seed', type=int, default=None,
                        help="wind seed; overrides quad_sim_node's seed parameter")
    parser.add_argument('--out', type=Path, default=None,
                        help='output folder (default: runs/offline_<time>_seed<N>)')
    parser.add_argument('--check', action='store_true',
                        help='only validate the config (all four nodes) and exit: 0 valid, 2 not')
    add_max_duration_option(parser)
    args = parser.parse_args(argv)
    if args.seed is not None and args.seed < 0:
        parser.error(f'--seed: expected an integer >= 0, got {args.seed}')
    check_max_duration_option(parser, args.max_duration)
    return args


def summarize(loop: ClosedLoop, completed: bool, config_path: Path) -> dict:
    """Return the flight's summary: what a user checks first, all from sim time."""
    mission, seq = loop.mission, loop.sequencer
    period = mission.guidance.sampling_time
    waypoints = []
    for j, w in enumerate(mission.waypoints.waypoints):
        tick = seq.detection_ticks[j] if j < len(seq.detection_ticks) else None
        waypoints.append({'index': j + 1, 'position_m': w.tolist(),
                          'detected_tick': tick,
                          'detected_time_s': None if tick is None else round(tick * period, 9)})
    final = loop.history.last(loop.history.step, 'position')
    return {
        'config': str(config_path), 'seed': mission.plant.seed, 'completed': completed,
        'mission_time_s': (None if seq.complete_tick is None
                           else round(seq.complete_tick * period, 9)),
        'sim_time_s': loop.time_ns / 1e9,
        'waypoints': waypoints,
        'final_position_m': final.tolist(),
        'final_distance_to_last_waypoint_m': float(
            np.linalg.norm(final - mission.waypoints.waypoints[-1])),
        'reaching_phases': [
            {'k_start': p.k_start, 'waypoint_m': p.waypoint.tolist(), 's_0_m': p.s_0.tolist(),
             'condition_22': [c.value for c in p.condition_22]}
            for p in loop.guidance.phases],
    }


def print_summary(summary: dict, out_dir: Path, wall_s: float) -> None:
    print(f"mission {'COMPLETED' if summary['completed'] else 'NOT completed'} "
          f"(seed {summary['seed']}, {summary['sim_time_s']:.2f} s sim time)")
    for w in summary['waypoints']:
        when = 'not reached' if w['detected_time_s'] is None else f"{w['detected_time_s']:7.2f} s"
        print(f"  w{w['index']} {w['position_m']}: detected at {when}")
    x, y, z = summary['final_position_m']
    print(f'  final position [{x:.3f}, {y:.3f}, {z:.3f}] m, '
          f"{summary['final_distance_to_last_waypoint_m']:.3f} m from the last waypoint")
    print(f"  wrote {out_dir / 'history.npz'} and {out_dir / 'summary.json'}")
    print(f"  {wall_s:.2f} s wall time, {summary['sim_time_s'] / wall_s:.1f}x real time")


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        mission = MissionConfig.from_file(args.config, args.seed)
    except ConfigError as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        return 2
    if args.check:
        print(f'{args.config}: valid mission configuration')
        return 0
    try:
        out_dir = run_output_dir(args.out, 'offline', f'seed{mission.plant.seed}')
    except ConfigError as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        return 2
    max_duration = args.max_duration
    if max_duration is None:   # the file validated above, so this cannot fail
        max_duration = config_max_duration_s(args.config)
    loop = ClosedLoop(mission)
    started = time.perf_counter()
    completed = loop.run(max_duration)
    wall_s = time.perf_counter() - started
    summary = summarize(loop, completed, args.config)
    np.savez_compressed(out_dir / 'history.npz', **loop.history.arrays())
    (out_dir / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    print_summary(summary, out_dir, wall_s)
    return 0 if completed else 1


if __name__ == '__main__':
    sys.exit(main())
