#!/usr/bin/env python3
"""
The SMC-vs-PID comparison table (markdown) from monte_carlo runs.

    python scripts/compare_controllers.py [--runs N] [--seed S] [--out DIR]
    python scripts/compare_controllers.py --from DIR    # tabulate runs made earlier

Runs ``monte_carlo`` for both controllers under the paper's wind scaled 1x, 2x and 5x (the
same N seeds everywhere; the controllers' design bounds stay the paper's), then prints the
median and worst of the headline metrics and the success rate, one row per study. The runs'
JSON, tables and histograms stay in DIR.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import subprocess
import sys
import tempfile

ROOT = Path(__file__).resolve().parent.parent
MONTE_CARLO = ROOT / 'install/mission_runner/lib/mission_runner/monte_carlo'
COLUMNS = (('mission_time_s', 'mission time (s)', '{:.1f}'),
           ('cross_track_rms_m', 'cross-track RMS (m)', '{:.3f}'),
           ('path_deviation_max_m', 'distance to the polyline, max (m)', '{:.3f}'),
           ('overshoot_max_m', 'overshoot (m)', '{:.3f}'),
           ('control_effort', 'control effort sum \\|u\\|^2 T (m^2/s^3)', '{:.2f}'),
           ('band_fraction_z', 'ticks in the z band', '{:.2f}'))
STUDIES = ((1.0, 'paper wind'), (2.0, 'wind 2x'), (5.0, 'wind 5x'))


def fly(controller: str, scale: float, runs: int, seed: int, out: Path) -> dict:
    folder = out / f'{controller}_x{scale:g}'
    subprocess.run([str(MONTE_CARLO), '--runs', str(runs), '--seed', str(seed),
                    '--controller', controller, '--wind-scale', str(scale),
                    '--out', str(folder)], check=True, stdout=subprocess.DEVNULL)
    return json.loads((folder / 'monte_carlo.json').read_text())


def cell(result: dict, key: str, fmt: str) -> str:
    stats = result['metrics'][key]
    worst = stats['worst']
    # A mission that diverged (no aerodynamic drag in the model) flies off to km scale.
    shown = fmt.format(worst) if abs(worst) < 1e3 else f'{worst:.1e}'
    return f"{fmt.format(stats['median'])} / {shown}"


def table(results: dict[tuple[str, float], dict]) -> str:
    head = ['study', 'controller', 'success'] + [title for _, title, _ in COLUMNS]
    lines = ['| ' + ' | '.join(head) + ' |', '|' + '---|' * len(head)]
    for scale, name in STUDIES:
        for controller in ('smc', 'pid'):
            r = results[(controller, scale)]
            cells = [name, controller.upper(), f"{100 * r['success_rate']:.1f} %"]
            cells += [cell(r, key, fmt) for key, _, fmt in COLUMNS]
            lines.append('| ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--runs', type=int, default=1000)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--out', type=Path, default=None)
    parser.add_argument('--from', dest='earlier', type=Path, default=None,
                        help='a DIR of an earlier run: read its results, fly nothing')
    args = parser.parse_args()
    if args.earlier is not None:
        out = args.earlier
        results = {(c, s): json.loads((out / f'{c}_x{s:g}' / 'monte_carlo.json').read_text())
                   for s, _ in STUDIES for c in ('smc', 'pid')}
    else:
        out = args.out or Path(tempfile.mkdtemp(prefix='compare_controllers_'))
        results = {(c, s): fly(c, s, args.runs, args.seed, out)
                   for s, _ in STUDIES for c in ('smc', 'pid')}
    any_run = next(iter(results.values()))
    seeds = any_run['seeds']
    print(f"{any_run['runs']} missions per row, seeds {seeds[0]}..{seeds[-1]}; median / worst "
          f"over all missions (mission time: over the completed ones); "
          f"{any_run['machine']}.\n")
    print(table(results))
    print(f'\nruns in {out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
