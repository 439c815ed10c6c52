"""
``analyze BAG [--out DIR] [--config FILE]``: the paper's figures and the metrics of a flight.

Also ``analyze --history NPZ --config FILE [--out DIR]`` for an offline runner's history.
Writes the figures (PNG), ``metrics.json`` and ``report.md`` into DIR (default: the run
folder, i.e. the bag's parent, or the history's folder). The config defaults to
``config.yaml`` in the run folder (``run_mission.sh`` keeps a copy of what flew there).
Bad input gives one line ``analyze: error: ...`` and exit 2. A truncated bag (recorder
killed) is analysed as far as it is readable, with a warning saying what was lost.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from mcap_bag.bag_format import BagFormatError
from mission_analysis.figures import CAPTIONS, write_figures
from mission_analysis.flight_record import FlightRecord, from_bag, from_history, RecordError
from mission_analysis.metrics import compute_metrics
from mission_analysis.report import write_report
from quad_common.params import ConfigError

PROG = 'analyze'


class UsageError(Exception):
    """A bad command line; the message is one line."""


class _Parser(argparse.ArgumentParser):

    def error(self, message: str) -> None:   # one line, no usage block
        raise UsageError(message)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = _Parser(prog=PROG, description=__doc__.strip().splitlines()[0])
    parser.add_argument('bag', nargs='?', type=Path,
                        help='bag directory written by run_mission.sh (or its .mcap file)')
    parser.add_argument('--history', type=Path, default=None,
                        help="offline runner's history.npz instead of a bag")
    parser.add_argument('--config', type=Path, default=None,
                        help='mission parameter file the flight flew (default: '
                             'config.yaml in the run folder)')
    parser.add_argument('--out', type=Path, default=None,
                        help='output folder (default: the run folder)')
    args = parser.parse_args(argv)
    if (args.bag is None) == (args.history is None):
        raise UsageError('give either a BAG or --history NPZ (one of them)')
    return args


def run_folder(args: argparse.Namespace) -> Path:
    """Return the folder of the run: the bag's parent, or the history's folder."""
    if args.history is not None:
        return args.history.resolve().parent
    bag = args.bag.resolve()
    if bag.is_file():           # runs/<run>/bag/bag_0.mcap
        bag = bag.parent
    return bag.parent


def load(args: argparse.Namespace, folder: Path) -> FlightRecord:
    source = args.history if args.history is not None else args.bag
    if not source.exists():
        raise UsageError(f'{source}: no such file or directory')
    config = args.config if args.config is not None else folder / 'config.yaml'
    if not config.is_file():
        raise UsageError(f'no config: {config} does not exist '
                         f'(give the mission parameter file with --config FILE)')
    if args.history is not None:
        return from_history(args.history, config)
    bag = args.bag.parent if args.bag.is_file() else args.bag
    return from_bag(bag, config)


def analyze(args: argparse.Namespace) -> int:
    folder = run_folder(args)
    record = load(args, folder)
    out = args.out if args.out is not None else folder
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise UsageError(f'--out {out}: cannot write there ({err.strerror or err})') from None
    metrics = compute_metrics(record)
    for problem in metrics['problems']:
        print(f'{PROG}: warning: {problem}', file=sys.stderr)
    if record.problems and not metrics['completed']:
        print(f"{PROG}: warning: the readable record ends at {metrics['duration_s']:.2f} s of "
              f'sim time; the metrics cover that part only', file=sys.stderr)
    figures = write_figures(record, metrics, out)
    metrics_path, report_path = write_report(
        metrics, [(p.name, CAPTIONS[p.name]) for p in figures], out)
    detected = sum(w['detected_time_s'] is not None for w in metrics['waypoints'])
    when = ('not completed' if metrics['mission_time_s'] is None
            else f"completed at {metrics['mission_time_s']:.2f} s")
    print(f"{PROG}: {record.source}: mission {when}, {detected} of "
          f"{len(metrics['waypoints'])} waypoints detected, cross-track RMS "
          f"{metrics['cross_track']['rms_m']:.3f} m")
    print(f'{PROG}: wrote {metrics_path}, {report_path} and {len(figures)} figures in {out}')
    return 0


def main(argv: list[str] | None = None) -> int:
    try:
        return analyze(parse_args(argv))
    except (UsageError, ConfigError, BagFormatError, RecordError, OSError) as err:
        message = str(err).strip().splitlines()
        print(f"{PROG}: error: {message[0] if message else type(err).__name__}",
              file=sys.stderr)
        return 2
    except Exception as err:   # unreadable input of a kind not foreseen: still one line
        print(f'{PROG}: error: cannot analyze this input ({type(err).__name__}: '
              f"{str(err).strip().splitlines()[0] if str(err).strip() else 'no message'})",
              file=sys.stderr)
        return 2


if __name__ == '__main__':
    sys.exit(main())
