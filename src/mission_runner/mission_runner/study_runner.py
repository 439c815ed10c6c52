"""
Fly a study's chunks on Dask and write each finished chunk as a Parquet file at once.

A task is one chunk of seeds of one cell, flown by the batch loop in one call
(:func:`fly_chunk`, a pure function of the cell and the seeds). Its Dask key and its file,
``chunks/<cell key>_seeds<first>-<last>.parquet``, both come from (cell, seeds), so a
resumed study sees on disk what is done and sends only the missing seeds. A file appears
whole or not at all (written under a temporary name, then renamed): a study stopped at any
moment, even by SIGKILL, loses only the chunks that were in flight.

Chunk size: the batch loop's cost per mission falls steeply with the rows it flies at once
(numpy's work per step is spread over the rows), so chunks are as large as load balancing
allows: the study's missions spread over two tasks per worker, at most
:data:`MAX_CHUNK` seeds (a few seconds to tens of seconds a task on the 2-core machine,
far above Dask's overhead of about a millisecond a task), each cell's missing seeds cut into
equal chunks of at most that size.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import re
import sys
import time
from typing import Any, Iterator

from mission_runner.study_cell import fly, metric_columns, Study
from mission_runner.study_file import Cell, StudyPlan
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

MAX_CHUNK = 500
CHUNK_DIR = 'chunks'
CHUNK_NAME = re.compile(r'^(cell\d{4}-[0-9a-f]{10})_seeds(\d+)-(\d+)\.parquet$')
PROGRESS_PERIOD_S = 5.0     # a plain progress line this often when stderr is no terminal


def fly_chunk(study: Study, seeds: list[int]) -> dict[str, np.ndarray]:
    """Fly ``seeds`` of one cell (the task): seed, completed and every metric column."""
    results = fly(study, seeds)
    columns = {'seed': results['seed'].astype(np.int64),
               'completed': results['completed'].astype(bool)}
    columns.update({name: values for name, (values, _) in metric_columns(results).items()})
    return columns


def fly_task(study: Study, seeds: list[int]) -> tuple[dict[str, np.ndarray], float]:
    """Fly the chunk (the Dask task): :func:`fly_chunk`, and its wall time on the worker, s."""
    started = time.perf_counter()
    columns = fly_chunk(study, seeds)
    return columns, time.perf_counter() - started


def chunk_size(missions: int, workers: int) -> int:
    """Seeds per task: two tasks per worker over the study, at most MAX_CHUNK (docstring)."""
    return max(1, min(MAX_CHUNK, math.ceil(missions / (2 * max(workers, 1)))))


def done_seeds(out_dir: Path) -> dict[str, set[int]]:
    """Seeds already on disk, per cell key (from the chunk files' names)."""
    done: dict[str, set[int]] = {}
    for path in (out_dir / CHUNK_DIR).glob('*.parquet'):
        match = CHUNK_NAME.match(path.name)
        if match:
            done.setdefault(match[1], set()).update(range(int(match[2]), int(match[3]) + 1))
    return done


def runs(seeds: list[int]) -> Iterator[list[int]]:
    """Consecutive runs of the sorted ``seeds``."""
    start = 0
    for i in range(1, len(seeds) + 1):
        if i == len(seeds) or seeds[i] != seeds[i - 1] + 1:
            yield seeds[start:i]
            start = i


def missing_chunks(plan: StudyPlan, done: dict[str, set[int]], size: int
                   ) -> list[tuple[Cell, list[int]]]:
    """Return the chunks still to fly: each cell's missing seeds, in runs cut into equal chunks."""
    chunks = []
    for cell in plan.cells:
        have = done.get(cell.key, set())
        todo = [s for s in plan.seeds if s not in have]
        for run in runs(todo):
            parts = math.ceil(len(run) / size)
            chunks.extend((cell, [int(s) for s in part])
                          for part in np.array_split(np.asarray(run), parts))
    return chunks


def chunk_path(out_dir: Path, cell: Cell, seeds: list[int]) -> Path:
    """Where the chunk of ``seeds`` of ``cell`` is written."""
    return out_dir / CHUNK_DIR / f'{cell.key}_seeds{seeds[0]}-{seeds[-1]}.parquet'


def axis_types(plan: StudyPlan) -> dict[str, pa.DataType]:
    """Return the Arrow type of each axis column, from all its values (1 and 1.5 make a double)."""
    return {axis: pa.array(values).type for axis, values in plan.axes.items()}


def chunk_table(plan: StudyPlan, cell: Cell, columns: dict[str, np.ndarray]) -> pa.Table:
    """Return the chunk's rows: cell index, the cell's axis values, seed, completed, metrics."""
    n = len(columns['seed'])
    types = axis_types(plan)
    data: dict[str, Any] = {'cell': pa.array(np.full(n, cell.index, dtype=np.int32))}
    for axis, value in cell.values.items():
        data[axis] = pa.array([value] * n, type=types[axis])
    data.update({name: pa.array(values) for name, values in columns.items()})
    return pa.table(data)


def write_chunk(out_dir: Path, plan: StudyPlan, cell: Cell, seeds: list[int],
                columns: dict[str, np.ndarray]) -> None:
    """Write one finished chunk: whole under a temporary name, then renamed into place."""
    path = chunk_path(out_dir, cell, seeds)
    temporary = path.with_name(f'.{path.name}.{os.getpid()}.tmp')
    pq.write_table(chunk_table(plan, cell, columns), temporary)
    os.replace(temporary, path)


class Progress:
    """Missions done / total, rate and time left: a tqdm bar on a terminal, else a line."""

    def __init__(self, total: int, done: int, stream: Any = None) -> None:
        self.stream = stream or sys.stderr
        self.total, self.done, self.first = total, done, done
        self.started = self.last_line = time.monotonic()
        self.bar = None
        if self.stream.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=total, initial=done, unit='mission', file=self.stream,
                            smoothing=0.1, dynamic_ncols=True)

    def update(self, n: int) -> None:
        """Count ``n`` more missions done."""
        self.done += n
        if self.bar is not None:
            self.bar.update(n)
            return
        now = time.monotonic()
        if now - self.last_line >= PROGRESS_PERIOD_S or self.done == self.total:
            self.last_line = now
            print(self.line(now), file=self.stream, flush=True)

    def line(self, now: float) -> str:
        """``study: 120/600 missions (20.0 %), 35.2 missions/s, about 14 s left``."""
        rate = (self.done - self.first) / max(now - self.started, 1e-9)
        left = f'about {(self.total - self.done) / rate:.0f} s left' if rate > 0 else ''
        return (f'study: {self.done}/{self.total} missions '
                f'({100.0 * self.done / max(self.total, 1):.1f} %), {rate:.1f} missions/s'
                + (f', {left}' if left else ''))

    def close(self) -> None:
        """Close the bar (a terminal's last state stays on screen)."""
        if self.bar is not None:
            self.bar.close()


def run_chunks(client: Any, plan: StudyPlan, out_dir: Path, size: int,
               progress: Progress) -> tuple[int, float]:
    """
    Submit the missing chunks, write each as it finishes.

    Return the missions flown and the tasks' time on the workers, summed (s).
    """
    from distributed import as_completed

    chunks = missing_chunks(plan, done_seeds(out_dir), size)
    futures = {}
    for cell, seeds in chunks:
        key = f'fly_chunk-{plan.digest[:12]}-{cell.key}-{seeds[0]}-{seeds[-1]}'
        futures[client.submit(fly_task, cell.study, seeds, key=key, pure=False)] = (
            cell, seeds)
    flown, task_s = 0, 0.0
    for future in as_completed(futures):
        cell, seeds = futures.pop(future)
        columns, seconds = future.result()
        write_chunk(out_dir, plan, cell, seeds, columns)
        future.release()
        flown += len(seeds)
        task_s += seconds
        progress.update(len(seeds))
    return flown, task_s
