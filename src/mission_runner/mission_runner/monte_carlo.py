"""
Monte Carlo over wind seeds: ``monte_carlo --runs N --seed S [--workers W] [options]``.

A study of one cell on the study runner (:mod:`mission_runner.study`): flies N copies of a
mission with the wind seeds S .. S+N-1 on the vectorised closed loop
(:mod:`mission_runner.batch_loop`; mission i equals the offline runner's flight with
``--seed S+i`` bit for bit), in chunks of seeds on a local Dask cluster of W worker
processes (default: one per CPU core) or on ``--scheduler ADDRESS``'s cluster, with a
progress display and ``--resume`` after an interruption, and writes into ``--out`` (default
``runs/monte_carlo_<time>_seed<S>_n<N>/``) the study runner's outputs (``study.parquet``, one
row per mission; ``study.json``; ``cells.md``; ``chunks/``) and:

- ``monte_carlo.json``: the set-up, the success rate, the distribution of every metric and
  every mission's values (``per_mission``, mission order = seed order; JSON null = not
  defined, e.g. the mission time of a mission that did not complete);
- ``monte_carlo.md``: the same distribution as a markdown table;
- ``hist_<metric>.png``: a histogram per metric (per-axis metrics: one panel per axis).

The metrics are defined in :mod:`mission_runner.batch_loop`. Success = completed (the
waypoint manager's rule) within ``--max-duration``. Distribution of a metric over the
missions where it is defined (n of them): ``median``; ``p95``, the value that 95 % of those
missions do no worse than (the 95th percentile where larger is worse, the 5th where smaller
is worse: ``band_fraction``, ``band_fraction_true`` and ``thrust_min_n``); ``worst`` (the
maximum, or the minimum where smaller is worse); and ``mean``. Percentiles are numpy's
default (linear interpolation).

``--wind-scale X`` multiplies the plant's wind truncation bounds F^d_min, F^d_max by X and its
standard deviation by X (covariance by X^2); the guidance keeps its configured design bounds
(``disturbance_force_*``, so delta_d of the band is the design one). ``--wind-model`` replaces
the config's ``quad_sim_node.wind_model``, ``--controller`` its
``smc_guidance_node.controller`` (``smc``, the paper's law, or ``pid``, the cascaded PID
baseline of ``smc_guidance.cascaded_pid`` with the config's ``pid_*`` gains). Bad input:
one line on stderr and exit 2.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
import json
import math
from multiprocessing import get_context
from pathlib import Path
import sys
from typing import Any

from mission_runner.batch_loop import AXIS_METRICS, KERNELS, SCALAR_METRICS, WAYPOINT_METRICS
from mission_runner.mission_config import add_max_duration_option, check_max_duration_option
from mission_runner.mission_stats import distribution, smaller_is_worse
from mission_runner.study import (
    add_runner_options, check_runner_options, OneLineParser, run_study)
from mission_runner.study_cell import AXES, CONTROLLERS, fly, metric_columns, Study
from mission_runner.study_file import make_plan, StudyPlan
from mission_runner.study_report import TABLE_NAME, write_outputs
import numpy as np
import pyarrow.parquet as pq
from quad_common.params import ConfigError
from quad_common.run_output import describe_machine
from quad_sim.wind import WIND_MODELS

PROG = 'monte_carlo'
JSON_NAME, MARKDOWN_NAME = 'monte_carlo.json', 'monte_carlo.md'
TITLES = {
    'mission_time_s': 'Mission time (complete tick x T)',
    'final_hover_error_m': 'Final hover error |r - w_q|',
    'cross_track_max_m': 'Max cross-track error (distance to the active segment)',
    'cross_track_rms_m': 'RMS cross-track error (distance to the active segment)',
    'path_deviation_max_m': 'Max distance to the reference polyline (nearest segment)',
    'path_deviation_rms_m': 'RMS distance to the reference polyline (nearest segment)',
    'overshoot_max_m': 'Max overshoot past a waypoint along its segment',
    'max_tilt_deg': 'Max tilt of the body z axis from vertical',
    'thrust_min_n': 'Min thrust setpoint |F_bar|',
    'thrust_max_n': 'Max thrust setpoint |F_bar|',
    'control_effort': 'Control effort sum |u_k|^2 T',
    'band_fraction': 'Fraction of ticks with |s_i| <= delta_d_i once s_bar_i = 0 (guidance s)',
    'band_ratio_max': 'Max |s_i| / delta_d_i once s_bar_i = 0 (guidance s)',
    'band_fraction_true': 'Fraction of ticks with |s_i| <= delta_d_i once s_bar_i = 0 (true s)',
    'band_ratio_max_true': 'Max |s_i| / delta_d_i once s_bar_i = 0 (true s)',
    'u_total_variation': 'Total variation of u_i (chattering)',
}


def simulate(study: Study, seeds: list[int], workers: int) -> dict[str, np.ndarray]:
    """
    Fly ``seeds`` split into ``workers`` contiguous chunks, one process each.

    The first chunk is flown here, while the others' processes start (a spawned process
    pays about 1.5 s of CPU to import numpy and numba and load the compiled kernel).
    """
    chunks = [[int(s) for s in c]
              for c in np.array_split(np.asarray(seeds), min(workers, len(seeds)))]
    if len(chunks) == 1:
        return fly(study, chunks[0])
    with ProcessPoolExecutor(len(chunks) - 1, mp_context=get_context('spawn')) as pool:
        others = pool.map(fly, [study] * (len(chunks) - 1), chunks[1:])
        parts = [fly(study, chunks[0])] + list(others)
    return {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}


def report(study: Study, seeds: list[int], workers: int, results: dict[str, np.ndarray],
           wall_s: float) -> dict[str, Any]:
    """Return the JSON document: set-up, success rate, distributions and per-mission values."""
    columns = metric_columns(results)
    completed = results['completed']
    mission = study.mission()
    return {
        'tool': PROG,
        'config': str(study.config),
        'controller': study.controller_name(mission),
        'wind_model': mission.plant.wind_model,
        'wind_scale': study.wind_scale,
        'plant_wind_force_min_n': list(mission.plant.wind_force_min),
        'plant_wind_force_max_n': list(mission.plant.wind_force_max),
        'design_disturbance_force_min_n': mission.guidance.disturbance_force_min.tolist(),
        'design_disturbance_force_max_n': mission.guidance.disturbance_force_max.tolist(),
        'max_duration_s': study.duration_s(),
        'sampling_time_s': mission.guidance.sampling_time,
        'runs': len(seeds),
        'seeds': [seeds[0], seeds[-1]],
        'workers': workers,
        'wall_time_s': round(wall_s, 3),
        'missions_per_s': round(len(seeds) / wall_s, 3) if wall_s > 0 else None,
        'machine': describe_machine(),
        'completed': int(completed.sum()),
        'success_rate': float(completed.mean()),
        'metrics': {name: {'unit': unit, **distribution(values, name)}
                    for name, (values, unit) in columns.items()},
        'per_mission': {
            'seed': results['seed'].tolist(),
            'completed': completed.tolist(),
            **{name: [None if not math.isfinite(x) else x for x in values.tolist()]
               for name, (values, _) in columns.items()}},
    }


def markdown(doc: dict[str, Any]) -> str:
    """Return the distribution table of ``doc`` as markdown."""
    lines = [
        f"# Monte Carlo: {doc['runs']} missions, seeds {doc['seeds'][0]}..{doc['seeds'][1]}",
        '',
        f"Config `{doc['config']}`, controller {doc['controller']}, wind model "
        f"{doc['wind_model']} x{doc['wind_scale']:g} (plant bounds "
        f"{doc['plant_wind_force_min_n']} .. {doc['plant_wind_force_max_n']} N; design bounds "
        f"{doc['design_disturbance_force_min_n']} .. {doc['design_disturbance_force_max_n']} N), "
        f"max duration {doc['max_duration_s']:g} s.",
        '',
        f"**Success rate: {100.0 * doc['success_rate']:.1f} %** ({doc['completed']} of "
        f"{doc['runs']} completed within the max duration). {doc['wall_time_s']:.1f} s wall "
        f"time on {doc['workers']} worker(s), {doc['machine']}.",
        '',
        'p95: the value 95 % of the missions do no worse than; worst: the worst mission. '
        'Over the n missions where the metric is defined.',
        '',
        '| metric | unit | n | median | p95 | worst |',
        '|---|---|---|---|---|---|',
    ]

    def cell(x: float | None) -> str:
        return '-' if x is None else f'{x:.4g}'

    for name, d in doc['metrics'].items():
        lines.append(f"| `{name}` | {d['unit']} | {d['n']} | {cell(d['median'])} | "
                     f"{cell(d['p95'])} | {cell(d['worst'])} |")
    return '\n'.join(lines) + '\n'


def histogram_bins(values: np.ndarray, name: str, period: float
                   ) -> tuple[np.ndarray, int]:
    """
    Bin edges for ``values`` and how many values lie beyond the last edge (not drawn).

    Times of ticks get one bin per tick. A long tail (the worst mission more than 20 spreads
    of the middle 90 % above the 95th percentile) is cut at 2 spreads above it, so the bulk
    stays readable; the title counts the missions beyond.
    """
    low, high = float(values.min()), float(values.max())
    p95 = float(np.percentile(values, 95))
    spread = p95 - float(np.percentile(values, 5))
    top = high
    if spread > 0.0 and high > p95 + 20.0 * spread:
        top = p95 + 2.0 * spread
    beyond = int(np.count_nonzero(values > top))
    if name.startswith(('mission_time', 'detection_time')) and (top - low) / period < 200:
        edges = np.arange(low - 0.5 * period, top + period, period)
    else:
        edges = np.linspace(low, top if top > low else low + 1e-12, 41)
    return edges, beyond


def histograms(doc: dict[str, Any], results: dict[str, np.ndarray], out_dir: Path
               ) -> list[Path]:
    """One PNG per metric (per-axis metrics: three panels); returns the files written."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    setup = (f"{doc['runs']} missions, seeds {doc['seeds'][0]}..{doc['seeds'][1]}, "
             f"{doc['controller']}, {doc['wind_model']} wind x{doc['wind_scale']:g}")
    columns = metric_columns(results)
    groups = [(name, [name]) for name in SCALAR_METRICS]
    groups += [(name, [f'{name}_{a}' for a in AXES]) for name in AXIS_METRICS]
    written = []
    for name, members in groups:
        fig, axes = plt.subplots(1, len(members), figsize=(4.5 * len(members) + 1.5, 4.3),
                                 squeeze=False)
        for ax, member in zip(axes[0], members):
            values, unit = columns[member]
            finite = values[np.isfinite(values)]
            d = doc['metrics'][member]
            label = _label(member)
            title = f"{label}: {d['n']} of {doc['runs']} missions"
            if finite.size:
                edges, beyond = histogram_bins(finite, member, doc['sampling_time_s'])
                ax.hist(finite[finite <= edges[-1]], bins=edges, color='tab:blue', alpha=0.8)
                p95 = 'p95 (5th percentile)' if smaller_is_worse(member) else 'p95'
                for value, style, color, what in (
                        (d['median'], '--', 'black', 'median'),
                        (d['p95'], '-.', 'tab:orange', p95),
                        (d['worst'], ':', 'tab:red', 'worst')):
                    shown = value <= edges[-1]
                    ax.axvline(value if shown else edges[-1], color=color, linestyle=style,
                               label=f'{what} {value:.4g}' + ('' if shown else ' (off scale)'))
                ax.legend(fontsize=8, loc='best')   # named: a default 'best' warns past 1 s
                if beyond:
                    title += f'; {beyond} beyond the axis'
            else:
                ax.text(0.5, 0.5, 'not defined for any mission', ha='center',
                        transform=ax.transAxes)
            ax.set_xlabel(f'{label} ({unit})')
            ax.set_ylabel('missions')
            ax.set_title(title, fontsize=9)
        fig.suptitle(f'{TITLES[name]}\n{setup}', fontsize=10)
        fig.tight_layout()
        path = out_dir / f'hist_{name}.png'
        fig.savefig(path, dpi=100)
        plt.close(fig)
        written.append(path)
    return written


def _label(name: str) -> str:
    """``cross_track_max_m`` -> ``cross track max`` (the unit goes in brackets)."""
    for suffix in ('_s', '_m', '_n', '_deg'):
        if name.endswith(suffix):
            name = name[:-len(suffix)]
    return name.replace('_', ' ')


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = OneLineParser(prog=PROG, description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, required=True, help='number of missions N')
    parser.add_argument('--seed', type=int, default=0, help='first wind seed S (default 0)')
    parser.add_argument('--workers', type=int, default=None,
                        help='local worker processes (default: the number of CPU cores)')
    parser.add_argument('--config', type=Path, default=None,
                        help='ROS 2 parameter file (default: the installed paper_mission.yaml)')
    parser.add_argument('--out', type=Path, default=None, help='output folder')
    parser.add_argument('--wind-scale', type=float, default=1.0,
                        help="factor on the plant's wind bounds and standard deviation")
    parser.add_argument('--wind-model', choices=WIND_MODELS, default=None,
                        help="plant wind model (default: the config's wind_model)")
    add_max_duration_option(parser)
    parser.add_argument('--controller', choices=CONTROLLERS, default=None,
                        help='guidance law: smc (the paper) or pid (the cascaded baseline); '
                             "default: the config's smc_guidance_node.controller")
    parser.add_argument('--kernel', choices=KERNELS, default='compiled',
                        help='compiled (default: the attitude steps between two ticks in one '
                             'compiled call) or numpy (every step in numpy calls, the '
                             'reference; the same flights)')
    add_runner_options(parser)
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f'--runs: expected an integer >= 1, got {args.runs}')
    if args.seed < 0:
        parser.error(f'--seed: expected an integer >= 0, got {args.seed}')
    if args.workers is not None and args.workers < 1:
        parser.error(f'--workers: expected an integer >= 1, got {args.workers}')
    if not math.isfinite(args.wind_scale) or args.wind_scale <= 0.0:
        parser.error(f'--wind-scale: expected a positive number, got {args.wind_scale}')
    check_max_duration_option(parser, args.max_duration)
    check_runner_options(parser, args, args.workers is not None)
    return args


def default_config() -> Path:
    """Return the installed paper_mission.yaml (LookupError: mission_runner not installed)."""
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory('mission_runner')) / 'config' / 'paper_mission.yaml'


def one_cell_plan(args: argparse.Namespace, config: Path) -> StudyPlan:
    """Return the Monte Carlo as a study of one cell: the switches given are its axes."""
    axes: dict[str, list[Any]] = {'wind_scale': [args.wind_scale]}
    if args.wind_model is not None:
        axes['wind_model'] = [args.wind_model]
    if args.controller is not None:
        axes['controller'] = [args.controller]
    data = {'config': str(config.resolve()), 'seeds': {'start': args.seed, 'count': args.runs},
            'max_duration': args.max_duration, 'kernel': args.kernel, 'axes': axes}
    text = json.dumps(data, indent=1) + '\n'
    return make_plan(Path(str(config)), text, config, data)


def table_results(path: Path, q: int) -> dict[str, np.ndarray]:
    """Return a study table's rows as the batch loop's results (per-axis, per-waypoint arrays)."""
    table = pq.read_table(path)
    column = {name: table.column(name).to_numpy(zero_copy_only=False)
              for name in table.column_names}
    results = {'seed': column['seed'], 'completed': column['completed'].astype(bool)}
    results.update({name: column[name] for name in SCALAR_METRICS})
    for name in AXIS_METRICS:
        results[name] = np.stack([column[f'{name}_{a}'] for a in AXES], axis=1)
    for name in WAYPOINT_METRICS:
        results[name] = np.stack([column[f'{name}_w{j + 1}'] for j in range(q)], axis=1)
    return results


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        config = args.config or default_config()
    except LookupError as err:  # PackageNotFoundError
        print(f'{PROG}: error: --config not given and mission_runner is not installed ({err})',
              file=sys.stderr)
        return 2
    try:
        plan = one_cell_plan(args, config)
    except ConfigError as err:
        print(f'{PROG}: error: {str(err).removeprefix(f"{config}: axis ")}', file=sys.stderr)
        return 2
    status, out_dir, run = run_study(plan, args, 'monte_carlo',
                                     f'seed{args.seed}_n{args.runs}', args.workers, PROG)
    if status:
        return status
    write_outputs(plan, out_dir, run)
    study = plan.cells[0].study
    seeds = list(plan.seeds)
    results = table_results(out_dir / TABLE_NAME, len(study.mission().waypoints.waypoints))
    doc = report(study, seeds, run['workers'], results, run['wall_time_s'])
    (out_dir / JSON_NAME).write_text(json.dumps(doc, indent=1) + '\n')
    (out_dir / MARKDOWN_NAME).write_text(markdown(doc))
    pngs = histograms(doc, results, out_dir)
    m = doc['metrics']
    print(f"{PROG}: {doc['runs']} missions (seeds {seeds[0]}..{seeds[-1]}), "
          f"{doc['controller']}, {doc['wind_model']} wind x{study.wind_scale:g}: success "
          f"{100.0 * doc['success_rate']:.1f} %, {run['wall_time_s']:.1f} s wall on "
          f"{run['workers']} worker(s)")
    for name in ('mission_time_s', 'cross_track_max_m', 'band_fraction_z'):
        d = m[name]
        if d['n']:
            print(f"  {name}: median {d['median']:.4g}, p95 {d['p95']:.4g}, "
                  f"worst {d['worst']:.4g} (n = {d['n']})")
    print(f'  wrote {out_dir / JSON_NAME}, {out_dir / MARKDOWN_NAME}, {len(pngs)} PNGs and '
          f'the study table {out_dir / TABLE_NAME} (study.json, cells.md)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
