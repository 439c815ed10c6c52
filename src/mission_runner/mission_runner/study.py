"""
Run a study on Dask.

    study FILE.yaml [--scheduler ADDRESS] [--workers N] [--out DIR] [--resume]

The study file (:mod:`mission_runner.study_file`) names a base config, the seeds and the
axes; every cell is validated before anything flies. Without ``--scheduler`` the command
starts a local Dask cluster on 127.0.0.1 (one single-threaded worker process per core, or
``--workers N``) and stops it at the end; with it, the study runs on that cluster (workers
started with ``dask worker ADDRESS`` where ``scripts/setup_env.sh`` is sourced). The
dashboard's address is printed at start. Chunks are written to ``DIR/chunks/`` as they
finish (:mod:`mission_runner.study_runner`); at the end ``DIR`` receives study.parquet,
study.json, cells.md and the plots (:mod:`mission_runner.study_report`). Stopped (Ctrl-C,
SIGTERM, SIGKILL), the same command with ``--resume`` flies only the missing chunks.
Bad input: one line on stderr and exit 2; interrupted: exit 130.
"""

from __future__ import annotations

import argparse
from contextlib import contextmanager
import json
import logging
import os
from pathlib import Path
import signal
import sys
import time
from typing import Any, Iterator

from mission_runner.batch_loop import AXIS_METRICS, SCALAR_METRICS, WAYPOINT_METRICS
from mission_runner.study_file import load_study, StudyPlan
from mission_runner.study_report import write_outputs
from mission_runner.study_runner import CHUNK_DIR, chunk_size, done_seeds, Progress, run_chunks
from quad_common.params import ConfigError
from quad_common.run_output import run_output_dir

PROG = 'study'
INPUT_NAME = 'study_input.json'    # written before the first task: what --resume compares
# The per-mission metrics a table row holds: a study flown by a runner with others (an older
# version) cannot be continued into one table.
METRICS = sorted({*SCALAR_METRICS, *AXIS_METRICS, *WAYPOINT_METRICS})
# Dask's statistical profiler (on by default) samples each worker thread's stack every 10 ms,
# holding the GIL: with it, the one-worker tasks took 12-15 % longer than the same chunks
# flown directly on the 2-core VM; without it, 2 % in the median (docs/studies.md#benchmark).
PROFILE_KEY = 'distributed.worker.profile.enabled'


class OneLineParser(argparse.ArgumentParser):
    """Errors as one line, ``<prog>: error: ...``, and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f'{self.prog}: error: {message}\n')


def add_runner_options(parser: argparse.ArgumentParser) -> None:
    """Return the options every study-runner command shares (study, monte_carlo)."""
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='address of a running Dask scheduler, e.g. tcp://127.0.0.1:8786 '
                             '(default: start a local cluster)')
    parser.add_argument('--resume', action='store_true',
                        help='continue the study in --out: fly only the missing chunks')
    parser.add_argument('--chunk-size', type=int, default=None,
                        help='seeds per task (default: two tasks per worker, at most 500)')
    parser.add_argument('--dask-profile', action='store_true',
                        help="keep Dask's statistical profiler on in the local workers (the "
                             "dashboard's Profile page); off by default: it slows the chunks")


def check_runner_options(parser: argparse.ArgumentParser, args: argparse.Namespace,
                         workers_given: bool) -> None:
    """One line (``parser.error``) for a bad runner option."""
    if args.chunk_size is not None and args.chunk_size < 1:
        parser.error(f'--chunk-size: expected an integer >= 1, got {args.chunk_size}')
    if args.resume and args.out is None:
        parser.error('--resume: needs --out, the folder of the study to continue')
    if args.scheduler is not None and workers_given:
        parser.error('--workers: sets the local cluster; with --scheduler the cluster '
                     'has its own workers')
    if args.scheduler is not None and args.dask_profile:
        parser.error('--dask-profile: sets the local cluster; with --scheduler the workers '
                     'keep their own setting (distributed.worker.profile.enabled)')


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = OneLineParser(prog=PROG, description=__doc__.strip().splitlines()[0])
    parser.add_argument('study_file', type=Path, help='the study, YAML (config/studies/*.yaml)')
    parser.add_argument('--workers', type=int, default=None,
                        help='local worker processes (default: the number of CPU cores)')
    parser.add_argument('--out', type=Path, default=None,
                        help='output folder (default: runs/study_<time>_<name>)')
    add_runner_options(parser)
    args = parser.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        parser.error(f'--workers: expected an integer >= 1, got {args.workers}')
    check_runner_options(parser, args, args.workers is not None)
    return args


def prepare_output(plan: StudyPlan, out: Path | None, resume: bool, kind: str,
                   suffix: str) -> Path:
    """Return the output folder, new or (``resume``) the same study's; ConfigError if not."""
    if resume:
        record = out / INPUT_NAME
        try:
            held = json.loads(record.read_text())
        except (OSError, ValueError):
            raise ConfigError(f'--resume: {out} holds no study to continue (no readable '
                              f'{INPUT_NAME})') from None
        if held.get('digest') != plan.digest:
            raise ConfigError(f"--resume: {out} holds another study ({held.get('study_file')}"
                              f' or its base config differ from {plan.path}); use another '
                              f'--out')
        if held.get('metrics') != METRICS:
            other = held.get('metrics')
            detail = ('an older one, that listed none' if other is None else 'this one adds: '
                      + (', '.join(m for m in METRICS if m not in other) or 'none'))
            raise ConfigError(f'--resume: {out} was flown by a version of the study runner '
                              f'with other metrics ({detail}); its chunks cannot join one '
                              f'table: use another --out')
        return out
    if out is not None and ((out / INPUT_NAME).exists() or (out / CHUNK_DIR).exists()):
        raise ConfigError(f'--out {out}: already holds a study; add --resume to continue it '
                          'or choose another folder')
    out_dir = run_output_dir(out, kind, suffix)
    (out_dir / CHUNK_DIR).mkdir(exist_ok=True)
    (out_dir / INPUT_NAME).write_text(json.dumps(
        {'digest': plan.digest, 'study_file': str(plan.path), 'study_text': plan.text,
         'config': str(plan.config), 'metrics': METRICS}, indent=1) + '\n')
    return out_dir


@contextmanager
def dask_client(scheduler: str | None, workers: int, profile: bool = False) -> Iterator[Any]:
    """
    Yield a client of ``scheduler``, or of a local cluster of ``workers`` processes.

    The local cluster is stopped on exit; its workers run Dask's statistical profiler only
    with ``profile`` (:data:`PROFILE_KEY`). ConfigError (one line) if the scheduler cannot be
    reached.
    """
    import dask
    from distributed import Client, LocalCluster
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout='20s')
        except (OSError, TimeoutError, ValueError) as err:
            raise ConfigError(f'--scheduler {scheduler}: cannot reach a Dask scheduler '
                              f"({' '.join(str(err).split()) or type(err).__name__})") from None
        try:
            yield client
        finally:
            client.close()
        return
    with dask.config.set({PROFILE_KEY: profile}):  # the nannies pass it to their workers
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                               host='127.0.0.1', dashboard_address='127.0.0.1:0',
                               silence_logs=logging.ERROR)
    client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        cluster.close()


def cluster_workers(client: Any) -> int:
    """Worker threads the cluster has (waits for the first worker, up to a minute)."""
    client.wait_for_workers(1, timeout=60)
    return max(1, sum(client.nthreads().values()))


def raise_interrupt(signum: int, frame: Any) -> None:
    """SIGTERM handler: stop as Ctrl-C does (finished chunks are on disk already)."""
    raise KeyboardInterrupt


def execute(plan: StudyPlan, out_dir: Path, args: argparse.Namespace, workers: int | None,
            prog: str) -> dict[str, Any]:
    """Fly the missing chunks of ``plan`` into ``out_dir``; the run's record for study.json."""
    done = sum(len(s) for key, s in done_seeds(out_dir).items()
               if key in {c.key for c in plan.cells})
    signal.signal(signal.SIGTERM, raise_interrupt)
    started = time.perf_counter()
    scheduler = args.scheduler
    with dask_client(scheduler, workers or os.cpu_count() or 1, args.dask_profile) as client:
        threads = cluster_workers(client)
        size = args.chunk_size or chunk_size(plan.missions, threads)
        where = scheduler or f'local cluster, {threads} worker(s)'
        print(f'{prog}: {len(plan.cells)} cells x {len(plan.seeds)} seeds = {plan.missions} '
              f'missions ({done} done) on {where}, chunks of {size} seeds; dashboard '
              f'{client.dashboard_link}; writing {out_dir}', flush=True)
        progress = Progress(plan.missions, done)
        try:
            flown, task_s = run_chunks(client, plan, out_dir, size, progress)
        finally:
            progress.close()
    wall_s = time.perf_counter() - started
    return {'scheduler': scheduler or 'local', 'workers': threads, 'chunk_size': size,
            'dask_profile': None if scheduler else bool(args.dask_profile),
            'resumed_with': done, 'missions_flown': flown, 'wall_time_s': round(wall_s, 3),
            'task_time_s': round(task_s, 3),
            'missions_per_s': round(flown / wall_s, 3) if wall_s > 0 else None}


def run_study(plan: StudyPlan, args: argparse.Namespace, kind: str, suffix: str,
              workers: int | None, prog: str = PROG) -> tuple[int, Path | None, dict[str, Any]]:
    """
    Prepare the folder (``runs/<kind>_<time>_<suffix>`` by default) and fly every chunk.

    Return (exit status, folder, run record); errors and interruptions print one line.
    """
    out_dir = None
    try:
        out_dir = prepare_output(plan, args.out, args.resume, kind, suffix)
        run = execute(plan, out_dir, args, workers, prog)
    except ConfigError as err:
        print(f'{prog}: error: {err}', file=sys.stderr)
        return 2, None, {}
    except KeyboardInterrupt:
        out = args.out or 'DIR'
        print(f'{prog}: interrupted; the finished chunks are in {out_dir}; continue with '
              f'--resume --out {out}', file=sys.stderr)
        return 130, out_dir, {}
    return 0, out_dir, run


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    try:
        plan = load_study(args.study_file)
    except ConfigError as err:
        print(f'{PROG}: error: {err}', file=sys.stderr)
        return 2
    status, out_dir, run = run_study(plan, args, 'study', plan.path.stem, args.workers)
    if status:
        return status
    files = write_outputs(plan, out_dir, run)
    print(f"{PROG}: {plan.missions} missions in {run['wall_time_s']:.1f} s "
          f"({run['missions_flown']} flown now, {run['missions_per_s'] or 0:.1f} missions/s); "
          f"wrote {', '.join(p.name for p in files)} in {out_dir}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
