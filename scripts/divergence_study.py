#!/usr/bin/env python3
"""
Why a few SMC missions fly away at 5x the design wind: flight records and ablations.

    python scripts/divergence_study.py find --seeds 5000-5299 [--wind-scale 5]
    python scripts/divergence_study.py record --seed 5007 [--wind-scale 5] [--variant V]
        [--out DIR]
    python scripts/divergence_study.py ablate --seeds 5007,5168,5184 [--wind-scale 5]
        [--variants paper,ideal_attitude,...] [--workers W]

``find`` flies the seeds on the batch loop (as ``monte_carlo`` does) and prints the ones that
did not complete. ``record`` flies one seed on the offline runner's closed loop with the wind
scaled, keeps its ``history.npz`` (the offline runner's names) in DIR, and prints the half
seconds before and after the tilt first passes 30 deg: the setpoint tilt the guidance asked,
the tilt flown, the attitude error, how much of the time the PD's torque sat at its limit
and the allocation asked a rotor for less than zero speed (the rotor floor, where it clips),
and |u| per axis. ``ablate`` flies the seeds once
per variant (``VARIANTS``: the paper's set-up with one thing switched off, or a limit of the
guidance switched on) and prints one markdown row per variant: success, the seeds that did
not complete, those that flipped (tilt above 90 deg: a crashed vehicle may come to rest in
the last waypoint's sphere, w5 = [6, 3, 0] is on the ground, and count as completed),
mission time, the z and x band fractions and the worst tilt. Every table is
headed by the date, the machine and the command. ``--wind-scale`` scales the plant's wind as
``monte_carlo --wind-scale`` does (the guidance keeps the paper's design bounds). Long runs:
``flock -s /work/cpu.lock python scripts/divergence_study.py ...``.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import dataclasses
import datetime
import math
from multiprocessing import get_context
from pathlib import Path
import sys
import tempfile

from mission_analysis.control_metrics import band_counts
from mission_runner.closed_loop import ClosedLoop
from mission_runner.monte_carlo import simulate, Study
import numpy as np
from quad_common.run_output import describe_machine
from quad_sim.rotor_allocation import RotorAllocation
import yaml

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config/paper_mission.yaml'
TILT_ONSET_DEG = 30.0   # deg: no completed 1x mission tilts past 25 deg (docs/divergence.md)
VARIANTS: dict[str, dict[str, dict]] = {
    'paper': {},
    'ideal_attitude': {'quad_sim_node': {'ideal_attitude': True}},
    'no_motor_lag': {'quad_sim_node': {'motor_time_constant': 0.0}},
    'rotor_speed_x1.5': {'quad_sim_node': {'max_rotor_speed': 15000.0}},
    'torque_limit_x10': {'attitude_pd_node': {'torque_limit': [10.0, 10.0, 1.0]}},
    'torque_authority_x2': {'quad_sim_node': {'arm_length': 0.4},
                            'attitude_pd_node': {'torque_limit': [2.0, 2.0, 0.2]}},
    'max_tilt_15deg': {'smc_guidance_node': {'max_tilt': math.radians(15.0)}},
    'max_tilt_20deg': {'smc_guidance_node': {'max_tilt': math.radians(20.0)}},
    'max_tilt_30deg': {'smc_guidance_node': {'max_tilt': math.radians(30.0)}},
    'thrust_0.5-1.5mg': {'smc_guidance_node': {'thrust_min': 4.905, 'thrust_max': 14.715}},
}
"""Name -> {node: {parameter: value}} over config/paper_mission.yaml (units as there)."""


def variant_config(name: str, folder: Path) -> Path:
    """Write config/paper_mission.yaml with the overrides of VARIANTS[name] into folder."""
    nodes = yaml.safe_load(CONFIG.read_text())
    for node, values in VARIANTS[name].items():
        nodes[node]['ros__parameters'].update(values)
    path = folder / f'{name}.yaml'
    path.write_text(yaml.safe_dump(nodes, sort_keys=False))
    return path


def parse_seeds(text: str) -> list[int]:
    """Return the seeds of '5000-5299' or '5007,5168' (or both, comma-separated)."""
    seeds: list[int] = []
    for part in text.split(','):
        first, _, last = part.partition('-')
        seeds += list(range(int(first), int(last or first) + 1))
    return seeds


def header(args: argparse.Namespace) -> str:
    """Return the date, machine and command: the first line of every printed table."""
    now = datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M UTC')
    command = ' '.join(['python', f'scripts/{Path(__file__).name}', *args.argv])
    return f'{now}; {describe_machine()}; `{command}`'


def tilt_deg(q: np.ndarray) -> np.ndarray:
    """Return the angle (deg) between body and world z axes of quaternions [x, y, z, w]."""
    return np.degrees(2.0 * np.arctan2(np.hypot(q[..., 0], q[..., 1]),
                                       np.hypot(q[..., 2], q[..., 3])))


def record(args: argparse.Namespace) -> int:
    """Fly one seed on the closed loop, keep its history, print the onset table."""
    with tempfile.TemporaryDirectory() as folder:
        study = Study(variant_config(args.variant, Path(folder)), wind_scale=args.wind_scale)
        mission, duration = study.mission(), study.duration_s()
    mission = dataclasses.replace(mission, plant=dataclasses.replace(mission.plant,
                                                                     seed=args.seed))
    loop = ClosedLoop(mission)
    completed = loop.run(duration)
    h = loop.history.arrays()
    out = args.out or Path(tempfile.mkdtemp(prefix=f'divergence_{args.seed}_'))
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / 'history.npz', **h)
    t = h['step_time_ns'] / 1e9
    tilt = tilt_deg(h['step_quaternion'])
    tick_of_step = h['step_time_ns'] // mission.sampling_period_ns
    setpoint = h['tick_attitude_setpoint'][tick_of_step]
    error = np.degrees(2.0 * np.arccos(np.clip(np.abs(np.sum(
        setpoint * h['step_quaternion'], axis=-1)), 0.0, 1.0)))
    limit = mission.attitude.torque_limit
    saturated = np.abs(h['step_torque_command']) >= limit * (1.0 - 1e-9)
    wrench = np.column_stack([h['step_thrust_command'], h['step_torque_command']])
    squares = np.linalg.solve(RotorAllocation(mission.plant).matrix, wrench.T).T
    floor = np.any(squares < 0.0, axis=-1)   # the allocation clips a rotor command to 0
    u = np.abs(h['tick_control_input'])[tick_of_step]
    print(header(args))
    print(f'seed {args.seed}, variant {args.variant}, wind x{args.wind_scale:g}: '
          f"{'completed' if completed else 'NOT completed'}; history in {out / 'history.npz'}")
    whole = 100.0 * saturated.mean(axis=0)
    print(f'whole flight: torque at limit x / y {whole[0]:.0f} / {whole[1]:.0f} % of steps, '
          f'a rotor commanded below 0 {100.0 * floor.mean():.0f} %, max tilt {tilt.max():.1f} '
          'deg')
    over = np.flatnonzero(tilt > TILT_ONSET_DEG)
    onset = t[over[0]] if over.size else t[-1]
    print(f'tilt first above {TILT_ONSET_DEG:g} deg at t = {onset:.2f} s'
          if over.size else f'tilt never above {TILT_ONSET_DEG:g} deg')
    print('| t (s) | segment | max setpoint tilt (deg) | max tilt (deg) | max attitude error '
          '(deg) | torque at limit x / y (% of steps) | a rotor commanded below 0 (% of steps) | '
          'max \\|u\\| x / y / z (m/s^2) |')
    print('|---|---|---|---|---|---|---|---|')
    for start in np.arange(max(0.0, onset - args.before), onset + 0.5, 0.5):
        m = (t >= start) & (t < start + 0.5)
        if not m.any():
            continue
        segment = int(h['tick_active_index'][tick_of_step[m][-1]]) + 1
        sat = 100.0 * saturated[m].mean(axis=0)
        print(f'| {start:.1f} | w{segment} | {tilt_deg(setpoint[m]).max():.1f} | '
              f'{tilt[m].max():.1f} | {error[m].max():.1f} | {sat[0]:.0f} / {sat[1]:.0f} | '
              f'{100.0 * floor[m].mean():.0f} | '
              + ' / '.join(f'{v:.2f}' for v in u[m].max(axis=0)) + ' |')
    return 0


def find(args: argparse.Namespace) -> int:
    """Fly the seeds on the batch loop; print those that did not complete."""
    results = simulate(Study(CONFIG, wind_scale=args.wind_scale), args.seeds, args.workers)
    failed = [int(s) for s, ok in zip(results['seed'], results['completed']) if not ok]
    print(header(args))
    print(f'{len(failed)} of {len(args.seeds)} not completed at wind x{args.wind_scale:g}: '
          f'seeds {failed}')
    return 0


def fly_single(config: Path, wind_scale: float, seed: int) -> dict[str, np.ndarray]:
    """Fly one seed on the offline runner's closed loop; return the metrics ``ablate`` prints."""
    study = Study(config, wind_scale=wind_scale)
    mission = study.mission()
    mission = dataclasses.replace(mission, plant=dataclasses.replace(mission.plant, seed=seed))
    loop = ClosedLoop(mission)
    completed = loop.run(study.duration_s())
    h = loop.history.arrays()
    bounds = loop.guidance.bounds
    band = band_counts(h['tick_sliding_surface'], h['tick_reaching_reference'], bounds.delta_d)
    period = mission.guidance.sampling_time
    return {'seed': np.array(seed), 'completed': np.array(completed),
            'mission_time_s': np.array(loop.sequencer.complete_tick * period
                                       if completed else np.nan),
            'band_fraction': np.array([np.nan if band[a]['fraction_inside'] is None
                                       else band[a]['fraction_inside'] for a in 'xyz']),
            'max_tilt_deg': np.array(tilt_deg(h['step_quaternion']).max())}


def fly_variant(config: Path, args: argparse.Namespace) -> dict[str, np.ndarray]:
    """Fly the seeds of ``args`` under ``config``: the batch loop, or one closed loop a seed."""
    if args.engine == 'batch':
        return simulate(Study(config, wind_scale=args.wind_scale), args.seeds, args.workers)
    with ProcessPoolExecutor(args.workers, mp_context=get_context('spawn')) as pool:
        runs = list(pool.map(fly_single, [config] * len(args.seeds),
                             [args.wind_scale] * len(args.seeds), args.seeds))
    return {name: np.stack([r[name] for r in runs]) for name in runs[0]}


def listed(seeds: list[int]) -> str:
    """Return a table cell: the seeds, their count when there are many, '-' when none."""
    return str(seeds) if 0 < len(seeds) <= 6 else (f'{len(seeds)} seeds' if seeds else '-')


def ablate(args: argparse.Namespace) -> int:
    """Print one markdown row per variant over the same seeds."""
    print(header(args))
    print(f'{len(args.seeds)} seeds ({args.seeds[0]}..{args.seeds[-1]}), wind '
          f'x{args.wind_scale:g}; mission time over the completed missions, band and tilt over '
          'all')
    print('| variant | success | not completed (seeds) | flipped: tilt > 90 deg (seeds) | '
          'mission time median / max (s) | z band median (%) | x band median (%) | '
          'max tilt, worst (deg) |')
    print('|---|---|---|---|---|---|---|---|', flush=True)
    with tempfile.TemporaryDirectory() as folder:
        for name in args.variants:
            r = fly_variant(variant_config(name, Path(folder)), args)
            ok = r['completed']
            failed = [int(s) for s, done in zip(r['seed'], ok) if not done]
            times = r['mission_time_s'][ok]
            time_cell = (f'{np.median(times):.1f} / {times.max():.1f}' if times.size
                         else '-')
            band = np.nanmedian(r['band_fraction'], axis=0) * 100.0
            flipped = [int(s) for s, tilt in zip(r['seed'], r['max_tilt_deg']) if tilt > 90.0]
            print(f'| {name} | {100.0 * ok.mean():.1f} % | {listed(failed)} | '
                  f'{listed(flipped)} | {time_cell} | '
                  f"{band[2]:.0f} | {band[0]:.0f} | {r['max_tilt_deg'].max():.0f} |",
                  flush=True)
    return 0


def parse_args(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)
    for name in ('find', 'record', 'ablate'):
        p = sub.add_parser(name)
        p.add_argument('--wind-scale', type=float, default=5.0,
                       help='factor on the plant wind bounds and deviation (default 5)')
        if name == 'record':
            p.add_argument('--seed', type=int, required=True, help='wind seed')
            p.add_argument('--out', type=Path, default=None, help='folder of history.npz')
            p.add_argument('--before', type=float, default=4.0,
                           help='s of flight shown before the onset (default 4)')
            p.add_argument('--variant', choices=list(VARIANTS), default='paper',
                           help='the set-up flown (default paper)')
        else:
            p.add_argument('--seeds', type=parse_seeds, required=True,
                           help="'5000-5299' or '5007,5168,5184'")
            p.add_argument('--workers', type=int, default=2, help='processes (default 2)')
        if name == 'ablate':
            p.add_argument('--engine', choices=('batch', 'single'), default='batch',
                           help='batch: the vectorised loop (fast for many seeds); single: '
                                "one offline runner's closed loop a seed (fast for a few)")
            p.add_argument('--variants', type=lambda s: s.split(','),
                           default=list(VARIANTS), help='comma-separated names of VARIANTS')
    args = parser.parse_args(argv)
    if args.wind_scale <= 0.0:
        parser.error(f'--wind-scale: expected a positive factor, got {args.wind_scale}')
    seeds = getattr(args, 'seeds', [0])
    if not seeds or min(seeds) < 0:
        parser.error(f'--seeds: expected seeds >= 0, first <= last, got {seeds}')
    unknown = [v for v in getattr(args, 'variants', []) if v not in VARIANTS]
    if unknown:
        parser.error(f'--variants: unknown {unknown}; expected names of {list(VARIANTS)}')
    args.argv = argv
    return args


def main(argv: list[str] | None = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    return {'find': find, 'record': record, 'ablate': ablate}[args.command](args)


if __name__ == '__main__':
    sys.exit(main())
