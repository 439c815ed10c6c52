#!/usr/bin/env python3
"""
The inner loop the paper assumes: attitude-rate study and Assumption 1 ablation (a study).

    python scripts/inner_loop_study.py rates [--runs N] [--rates 100 200 ...] [--winds 1 2 5]
    python scripts/inner_loop_study.py ablation [--runs N] [--rate R] [--rows I ...]
    python scripts/inner_loop_study.py merge [--out DIR] RUN_DIR ...   # runs flown apart

Both fly the paper mission (``config/paper_mission.yaml``, or ``--config``) over the wind
seeds 0 .. N-1 (default N = 1000) on the vectorised closed loop of ``monte_carlo``
(``mission_runner.batch_loop``; each mission equals the offline runner's flight of its seed),
one process per worker, and print a markdown table; ``--out`` (default
``runs/inner_loop_<mode>_<time>/``) receives the table (``<mode>.md``), every configuration's
per-mission values (``<mode>.json``), the configs flown and, for ``rates``, the plot of band
fraction against rate (``band_vs_rate.png``).

``rates`` flies every attitude rate of ``--rates`` (each a whole divisor of the physics rate
and of T's ticks) at every wind scale of ``--winds`` (``monte_carlo --wind-scale``: the plant's
wind bounds and standard deviation times X, the design bounds unchanged), and applies the
rule of the default rate: the lowest rate whose medians at wind x1 are within 3 percentage
points (band fraction) and 5 % (TV(u)) of the highest rate's, each axis.

``merge`` joins the rows of runs of one mode flown apart (e.g. one process per rate, each
with ``--rates R --workers 1``) into one table (and for ``rates`` the plot and the rule).

``ablation`` flies, at ``--rate`` (default: the config's), the full plant and then each
non-ideality switched off alone (``quad_sim.plant_params``: motor_time_constant 0,
ideal_attitude, ground_contact false; the wind period: the design model (eq. 11) holds F^d
constant over each T, which the default wind period T already does, so the wind row
redraws it every attitude step instead, to show what a wind varying inside a tick does), and
everything off at once (with the wind held over T, and redrawn every attitude step). With
everything off the plant is the design model: the band must hold on every counted tick.

Per mission (definitions of band, band ratio and TV(u): ``mission_runner.batch_loop``), plus
two measured on the attitude steps where the vehicle is airborne (z > 0, or any z without
ground contact) until the mission ends:
- torque sign-change rate per body axis: the fraction of consecutive airborne steps whose
  torque commands have opposite signs (the sampled PD's rate loop overshooting);
- thrust deficit: the mean of k_f sum w_i^2 (the plant's rotors at the step) minus the
  thrust command (N); not defined with ideal_attitude (its thrust is the command).
The tables give medians over the missions (band fraction: over those where it is defined)
and the success rate (completed within ``--max-duration``).
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import json
from multiprocessing import get_context
import os
from pathlib import Path
import sys
import time

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config' / 'paper_mission.yaml'
PROG = 'inner_loop_study'
AXES = ('x', 'y', 'z')
BAND_POINTS = 0.03     # the rule: band fraction within 3 percentage points of the top rate's
TV_RELATIVE = 0.05     # ... and TV(u) within 5 %, each axis, medians at wind x1
ABLATION = (
    ('full plant', {}),
    ('motor lag 0', {'motor_time_constant': 0.0}),
    ('ideal attitude response', {'ideal_attitude': True}),
    ('no ground contact', {'ground_contact': False}),
    ('wind redrawn every attitude step', {'wind_period': 'attitude step'}),
    ('all off (wind held over T)', {'motor_time_constant': 0.0, 'ideal_attitude': True,
                                    'ground_contact': False}),
    ('all off, wind redrawn every attitude step', {
        'motor_time_constant': 0.0, 'ideal_attitude': True, 'ground_contact': False,
        'wind_period': 'attitude step'}),
)


class InnerLoopProbe:
    """
    Stands in for the batch loop's attitude PD: same torques, plus the per-step metrics.

    Called once per attitude step by ``BatchClosedLoop.step`` (after the tick's setpoints
    are set); accumulates the sign changes of the torque command and the thrust deficit per
    mission on the airborne steps of the missions still flying.
    """

    def __init__(self, loop, ground_contact: bool) -> None:
        self.loop, self.pd = loop, loop.attitude
        self.kf = loop.mission.plant.thrust_coefficient
        self.ground_contact = ground_contact
        n = loop.n
        self.previous = np.zeros((n, 3))
        self.previous_airborne = np.zeros(n, dtype=bool)
        self.sign_changes = np.zeros((n, 3), dtype=np.int64)
        self.pairs = np.zeros(n, dtype=np.int64)
        self.airborne_steps = np.zeros(n, dtype=np.int64)
        self.deficit_sum = np.zeros(n)

    def torque(self, attitude: np.ndarray, body_rates: np.ndarray,
               setpoint: np.ndarray) -> np.ndarray:
        torque = self.pd.torque(attitude, body_rates, setpoint)
        loop = self.loop
        rows = loop.missions
        state = loop.measured_state[rows]
        airborne = ~loop.finished & ((state[:, 2] > 0.0) | (not self.ground_contact))
        rotors = state[:, 13:17]
        deficit = self.kf * (rotors * rotors).sum(axis=1) - loop.thrust
        pair = airborne & self.previous_airborne[rows]
        self.sign_changes[rows] += pair[:, None] & (torque * self.previous[rows] < 0.0)
        self.pairs[rows] += pair
        self.airborne_steps[rows] += airborne
        self.deficit_sum[rows] += np.where(airborne, deficit, 0.0)
        self.previous[rows] = torque
        self.previous_airborne[rows] = airborne
        return torque

    def results(self) -> dict[str, np.ndarray]:
        with np.errstate(invalid='ignore', divide='ignore'):
            return {'torque_sign_change_rate': self.sign_changes / self.pairs[:, None],
                    'thrust_deficit_n': self.deficit_sum / self.airborne_steps}


def fly(config: str, wind_scale: float, seeds: list[int], max_duration: float
        ) -> dict[str, np.ndarray]:
    """One worker: ``seeds`` of ``config`` as one batch; per-mission metrics (seed order)."""
    from mission_runner.batch_loop import BatchClosedLoop
    from mission_runner.monte_carlo import Study
    mission = Study(Path(config), wind_scale=wind_scale).mission()
    loop = BatchClosedLoop(mission, seeds, kernel='numpy')   # the probe needs every step
    probe = InnerLoopProbe(loop, mission.plant.ground_contact)
    loop.attitude = probe
    loop.run(max_duration)
    results = loop.results()
    out = {name: results[name] for name in (
        'completed', 'band_fraction', 'band_ratio_max', 'u_total_variation')}
    out.update(probe.results())
    if mission.plant.ideal_attitude:
        out['thrust_deficit_n'] = np.full(len(seeds), np.nan)
    return out


def simulate(config: Path, wind_scale: float, runs: int, workers: int, max_duration: float
             ) -> dict[str, np.ndarray]:
    """Seeds 0 .. runs-1 in ``workers`` contiguous chunks, one process each (1: here)."""
    chunks = [[int(s) for s in c] for c in np.array_split(np.arange(runs), min(workers, runs))]
    if len(chunks) == 1:
        return fly(str(config), wind_scale, chunks[0], max_duration)
    with ProcessPoolExecutor(len(chunks), mp_context=get_context('spawn')) as pool:
        parts = list(pool.map(fly, [str(config)] * len(chunks), [wind_scale] * len(chunks),
                              chunks, [max_duration] * len(chunks)))
    return {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}


def medians(results: dict[str, np.ndarray]) -> dict[str, list[float] | float]:
    """Medians over the missions where each metric is defined, and the success rate."""
    def median(values: np.ndarray) -> list[float] | float:
        with np.errstate(invalid='ignore'):
            m = np.nanmedian(values, axis=0) if np.isfinite(values).any() else np.nan
        return m.tolist() if np.ndim(m) else float(m)
    out = {name: median(values) for name, values in results.items() if name != 'completed'}
    out['success_rate'] = float(np.mean(results['completed']))
    band, ratio = results['band_fraction'], results['band_ratio_max']
    out['band_fraction_worst'] = np.nanmin(band, axis=0).tolist()
    out['band_ratio_max_worst'] = np.nanmax(ratio, axis=0).tolist()
    out['missions_outside_band'] = int(np.sum(np.nanmax(ratio, axis=1) > 1.0))
    return out


def write_config(base: Path, out_dir: Path, name: str, rate: float,
                 plant: dict[str, object]) -> Path:
    """
    Return ``base`` with the attitude rate and the plant switches set, as ``out_dir/name.yaml``.

    ``wind_period: 'attitude step'`` means one attitude step. Validated by loading it.
    """
    from mission_runner.mission_config import MissionConfig
    sections = yaml.safe_load(base.read_text())
    sections['/**']['ros__parameters']['attitude_rate'] = float(rate)
    values = dict(plant)
    if values.get('wind_period') == 'attitude step':
        values['wind_period'] = 1.0 / rate
    sections['quad_sim_node']['ros__parameters'].update(values)
    path = out_dir / f'{name}.yaml'
    path.write_text(yaml.safe_dump(sections, sort_keys=False))
    MissionConfig.from_file(path)
    return path


def cells(m: dict, name: str, digits: int = 3, percent: bool = False) -> str:
    values = m[name] if isinstance(m[name], list) else [m[name]]
    return ' / '.join('-' if not np.isfinite(v) else
                      (f'{100 * v:.1f}' if percent else f'{v:.{digits}g}') for v in values)


def rates_table(summary: dict) -> str:
    lines = [f"{summary['runs']} missions per row (seeds 0..{summary['runs'] - 1}), medians "
             'over the missions, per axis x / y / z; band = ticks with |s^i| <= delta_d^i once '
             's_bar^i = 0; sign changes and thrust deficit on the airborne attitude steps.',
             '',
             '| wind | attitude rate (Hz) | K_d h / J_xx | band (%) | max \\|s\\|/delta_d | '
             'torque sign changes (%) | thrust deficit (N) | TV(u) (m/s^2) | success |',
             '|---|---|---|---|---|---|---|---|---|']
    for row in summary['rows']:
        m = row['medians']
        lines.append(
            f"| x{row['wind_scale']:g} | {row['rate']:g} | {row['kd_h_over_j']:.3f} | "
            f"{cells(m, 'band_fraction', percent=True)} | {cells(m, 'band_ratio_max')} | "
            f"{cells(m, 'torque_sign_change_rate', percent=True)} | "
            f"{cells(m, 'thrust_deficit_n')} | {cells(m, 'u_total_variation')} | "
            f"{100 * m['success_rate']:.1f} % |")
    return '\n'.join(lines) + '\n'


def choose_rate(summary: dict) -> tuple[float | None, list[str]]:
    """
    Apply the rule (module docstring) at wind x1.

    Returns the rate and why each lower one failed.
    """
    rows = {r['rate']: r['medians'] for r in summary['rows'] if r['wind_scale'] == 1.0}
    top = max(rows)
    reference = rows[top]
    reasons = []
    for rate in sorted(rows):
        m = rows[rate]
        band_gap = [abs(a - b) for a, b in zip(m['band_fraction'], reference['band_fraction'])]
        tv_gap = [abs(a - b) / b for a, b in zip(m['u_total_variation'],
                                                 reference['u_total_variation'])]
        ok = max(band_gap) <= BAND_POINTS and max(tv_gap) <= TV_RELATIVE
        reasons.append(f"{rate:g} Hz: band off by {' / '.join(f'{100 * g:.1f}' for g in band_gap)}"
                       f" points, TV(u) by {' / '.join(f'{100 * g:.1f}' for g in tv_gap)} % of "
                       f"{top:g} Hz: {'meets' if ok else 'fails'} the rule")
        if ok:
            return rate, reasons
    return None, reasons


def plot(summary: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    for i, (ax, axis) in enumerate(zip(axes, AXES)):
        for scale in sorted({r['wind_scale'] for r in summary['rows']}):
            rows = [r for r in summary['rows'] if r['wind_scale'] == scale]
            ax.plot([r['rate'] for r in rows],
                    [100 * r['medians']['band_fraction'][i] for r in rows], 'o-',
                    label=f"wind x{scale:g} ({rows[0]['runs']} missions)")
        ax.set_xscale('log')
        ax.set_xticks([r['rate'] for r in rows], [f"{r['rate']:g}" for r in rows])
        ax.set_xlabel('attitude PD rate (Hz)')
        ax.set_title(f'{axis}: ticks with |s| <= delta_d once s_bar = 0')
        ax.grid(True, alpha=0.3)
    axes[0].set_ylabel('band fraction, median over the missions (%)')
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def ablation_table(summary: dict) -> str:
    lines = [f"{summary['runs']} missions per row (seeds 0..{summary['runs'] - 1}) at "
             f"{summary['rate']:g} Hz, wind x1; per axis x / y / z: the band's median and "
             'worst mission, the largest |s^i|/delta_d^i (median, worst), and how many missions '
             'left the band on some tick.',
             '',
             '| plant | missions | band, median (%) | band, worst mission (%) | '
             'max \\|s\\|/delta_d, median | max \\|s\\|/delta_d, worst | '
             'missions leaving the band | thrust deficit (N) |',
             '|---|---|---|---|---|---|---|---|']
    for row in summary['rows']:
        m = row['medians']
        lines.append(
            f"| {row['name']} | {row['runs']} | {cells(m, 'band_fraction', percent=True)} | "
            f"{cells(m, 'band_fraction_worst', percent=True)} | {cells(m, 'band_ratio_max')} | "
            f"{cells(m, 'band_ratio_max_worst', 4)} | {m['missions_outside_band']} | "
            f"{cells(m, 'thrust_deficit_n')} |")
    failed = [f"{row['name']} {100 * row['medians']['success_rate']:.1f} %"
              for row in summary['rows'] if row['medians']['success_rate'] < 1.0]
    lines.append('\nMissions completed: ' + '; '.join(failed) + '; every other row 100 %.'
                 if failed else '\nEvery mission completed in every row.')
    return '\n'.join(lines) + '\n'


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.strip().splitlines()[0])
    parser.add_argument('mode', choices=('rates', 'ablation', 'merge'))
    parser.add_argument('runs_to_merge', type=Path, nargs='*', help='merge: the run folders')
    parser.add_argument('--runs', type=int, default=1000, help='missions per row (seeds 0..N-1)')
    parser.add_argument('--rates', type=float, nargs='+', default=[100, 200, 250, 500, 1000],
                        help='attitude rates (Hz) of the rates study')
    parser.add_argument('--winds', type=float, nargs='+', default=[1.0, 2.0, 5.0],
                        help='wind scales of the rates study')
    parser.add_argument('--wind-runs', type=int, default=None,
                        help='missions per row at wind scales other than 1 (default --runs)')
    parser.add_argument('--rate', type=float, default=None,
                        help="attitude rate (Hz) of the ablation (default: the config's)")
    parser.add_argument('--rows', type=int, nargs='+', default=None,
                        help='ablation rows to fly, 0-based indices into the table (default all)')
    parser.add_argument('--config', type=Path, default=CONFIG)
    parser.add_argument('--out', type=Path, default=None)
    parser.add_argument('--workers', type=int, default=os.cpu_count() or 1)
    parser.add_argument('--max-duration', type=float, default=120.0)
    args = parser.parse_intermixed_args(argv)
    if args.runs < 1 or args.workers < 1 or (args.wind_runs is not None and args.wind_runs < 1):
        parser.error('expected --runs, --wind-runs and --workers >= 1')
    if min(args.rates) <= 0 or min(args.winds) <= 0 or (args.rate or 1.0) <= 0:
        parser.error('expected positive rates and wind scales')
    if (args.mode == 'merge') != bool(args.runs_to_merge):
        parser.error('expected run folders with merge, and only with merge')
    return args


def fly_rates(args: argparse.Namespace, base, out_dir: Path) -> list[dict]:
    rows = []
    for scale in args.winds:
        runs = args.runs if scale == 1.0 or args.wind_runs is None else args.wind_runs
        for rate in sorted(args.rates):
            path = write_config(args.config, out_dir, f'rate{rate:g}', rate, {})
            t0 = time.perf_counter()
            results = simulate(path, scale, runs, args.workers, args.max_duration)
            rows.append({'wind_scale': scale, 'rate': rate, 'runs': runs,
                         'kd_h_over_j': base.attitude.kd / rate / base.plant.inertia[0],
                         'wall_s': round(time.perf_counter() - t0, 1),
                         'medians': medians(results),
                         'per_mission': {k: v.tolist() for k, v in results.items()}})
            print(f"{PROG}: wind x{scale:g}, {rate:g} Hz, {runs} missions: band "
                  f"{cells(rows[-1]['medians'], 'band_fraction', percent=True)} %, "
                  f"{rows[-1]['wall_s']} s", flush=True)
    return rows


def fly_ablation(args: argparse.Namespace, rate: float, out_dir: Path) -> list[dict]:
    rows = []
    for i, (name, plant) in enumerate(ABLATION):
        if args.rows is not None and i not in args.rows:
            continue
        path = write_config(args.config, out_dir, f'ablation{i}', rate, plant)
        t0 = time.perf_counter()
        results = simulate(path, 1.0, args.runs, args.workers, args.max_duration)
        rows.append({'name': name, 'index': i, 'plant': plant, 'runs': args.runs,
                     'medians': medians(results), 'wall_s': round(time.perf_counter() - t0, 1),
                     'per_mission': {k: v.tolist() for k, v in results.items()}})
        print(f"{PROG}: {name}: band "
              f"{cells(rows[-1]['medians'], 'band_fraction', percent=True)} %, "
              f"{rows[-1]['wall_s']} s", flush=True)
    return rows


def merged(folders: list[Path]) -> dict:
    """
    Return the rows of several runs of one mode.

    (each folder's ``rates.json`` or ``ablation.json``), in table order.
    """
    docs = [json.loads(next(d.glob('*.json')).read_text()) for d in folders]
    modes = {d['mode'] for d in docs}
    if len(modes) != 1:
        raise ValueError(f'merge: expected runs of one mode, got {sorted(modes)}')
    summary = dict(docs[0])
    rows = [r for d in docs for r in d['rows']]
    key = ((lambda r: (r['wind_scale'], r['rate'])) if summary['mode'] == 'rates'
           else (lambda r: r['index']))
    summary['rows'] = sorted(rows, key=key)
    summary['runs'] = min(r['runs'] for r in rows)
    return summary


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        from quad_common.params import ConfigError
        from quad_common.run_output import describe_machine, run_output_dir
        from mission_runner.mission_config import MissionConfig
    except ImportError as err:
        sys.exit(f'{PROG}: {err}: run it in `source scripts/setup_env.sh`')
    started = time.perf_counter()
    try:
        base = MissionConfig.from_file(args.config)
        out_dir = run_output_dir(args.out, f'inner_loop_{args.mode}', f'n{args.runs}')
        if args.mode == 'merge':
            summary = merged(args.runs_to_merge)
        else:
            summary = {'mode': args.mode, 'config': str(args.config), 'runs': args.runs,
                       'machine': describe_machine()}
            if args.mode == 'rates':
                summary['rows'] = fly_rates(args, base, out_dir)
            else:
                summary['rate'] = args.rate or base.attitude.attitude_rate
                summary['rows'] = fly_ablation(args, summary['rate'], out_dir)
    except (ConfigError, ValueError, OSError, StopIteration) as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        return 2
    mode = summary['mode']
    if mode == 'rates':
        table = rates_table(summary)
        if any(r['wind_scale'] == 1.0 for r in summary['rows']):
            chosen, reasons = choose_rate(summary)
            summary['chosen_rate'] = chosen
            table += ('\nThe rule (wind x1): ' + '; '.join(reasons) + '.\nChosen: '
                      + (f'{chosen:g} Hz' if chosen else 'none') + '.\n')
        plot(summary, out_dir / 'band_vs_rate.png')
    else:
        table = ablation_table(summary)
    if args.mode == 'merge':   # the rows were flown apart: their own wall times
        walls = ' + '.join(f"{r['wall_s']:.0f}" for r in summary['rows'])
        table += f"\nRows flown apart, {walls} s of wall time, {summary['machine']}.\n"
    else:
        table += (f'\n{time.perf_counter() - started:.0f} s wall time on {args.workers} '
                  f"worker(s), {summary['machine']}.\n")
    (out_dir / f'{mode}.md').write_text(table)
    (out_dir / f'{mode}.json').write_text(json.dumps(summary) + '\n')
    print(table)
    print(f'{PROG}: wrote {out_dir}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
