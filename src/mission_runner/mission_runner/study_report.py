"""
A finished study's outputs: the Parquet table, study.json, cells.md and the plots.

``study.parquet`` holds one row per (cell, seed), sorted by cell then seed: ``cell`` (the
cell's index in the study's order), one column per axis with the cell's value (a list
column for a list parameter), ``seed``, ``completed`` and every per-mission metric of
``monte_carlo.json`` (per-axis metrics as ``_x/_y/_z``, per-waypoint ones as ``_w1`` ..;
NaN where not defined). The units are in the schema's metadata (``units``, JSON) and in
the names' suffixes. The table is the concatenation of the chunk files, so it is the same
whatever the workers, chunk size, scheduler or interruptions.
"""

from __future__ import annotations

from importlib import metadata
import json
import math
from pathlib import Path
import platform
from typing import Any

from mission_runner.batch_loop import AXIS_METRICS, SCALAR_METRICS, WAYPOINT_METRICS
from mission_runner.mission_stats import distribution
from mission_runner.study_file import StudyError, StudyPlan
from mission_runner.study_runner import CHUNK_DIR, CHUNK_NAME
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
from quad_common.run_output import describe_machine

TABLE_NAME, JSON_NAME, CELLS_NAME = 'study.parquet', 'study.json', 'cells.md'
MAIN_METRICS = ('mission_time_s', 'cross_track_max_m', 'band_fraction_z', 'band_ratio_max_z',
                'band_fraction_true_z', 'band_ratio_max_true_z', 'max_tilt_deg')
"""The metrics of cells.md and study.json's cells (``band_*_z`` of s_k as the guidance
computed it from what it read, ``band_*_true_z`` of the true state's s_k)."""
LIBRARIES = ('numpy', 'dask', 'distributed', 'pyarrow', 'PyYAML')


def units() -> dict[str, str]:
    """Return the unit of every metric column (per-axis and per-waypoint names by their prefix)."""
    out = dict(SCALAR_METRICS)
    out.update({f'{n}_{a}': u for n, u in AXIS_METRICS.items() for a in 'xyz'})
    out.update({f'{n}_w*': u for n, u in WAYPOINT_METRICS.items()})
    return out


def collect(plan: StudyPlan, out_dir: Path) -> pa.Table:
    """Every chunk of the study joined, sorted by (cell, seed); StudyError if one is missing."""
    keys = {cell.key for cell in plan.cells}
    paths = [p for p in sorted((out_dir / CHUNK_DIR).glob('*.parquet'))
             if CHUNK_NAME.match(p.name) and CHUNK_NAME.match(p.name)[1] in keys]
    table = pa.concat_tables([pq.read_table(p) for p in paths])
    table = table.sort_by([('cell', 'ascending'), ('seed', 'ascending')])
    expected = len(plan.cells) * len(plan.seeds)
    if table.num_rows != expected:
        raise StudyError(f'{out_dir}: {table.num_rows} missions on disk, expected {expected}')
    meta = {b'units': json.dumps(units()).encode(), b'study': str(plan.path).encode()}
    return table.replace_schema_metadata(meta)


def versions() -> dict[str, str]:
    """Python and the libraries that shape the results or the run."""
    out = {'python': platform.python_version()}
    for name in LIBRARIES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = 'not installed'
    return out


def cell_rows(plan: StudyPlan, table: pa.Table) -> list[dict[str, Any]]:
    """Per cell: its values, success rate and the distribution of each main metric."""
    cells = table.column('cell').to_numpy()
    completed = table.column('completed').to_numpy(zero_copy_only=False)
    rows = []
    for cell in plan.cells:
        mask = cells == cell.index
        row: dict[str, Any] = {'cell': cell.index, 'values': cell.values,
                               'missions': int(mask.sum()),
                               'success_rate': float(completed[mask].mean())}
        for name in MAIN_METRICS:
            values = table.column(name).to_numpy()[mask]
            row[name] = distribution(values, name)
        rows.append(row)
    return rows


def study_doc(plan: StudyPlan, rows: list[dict[str, Any]], run: dict[str, Any]
              ) -> dict[str, Any]:
    """study.json: the study file, the base config, versions, machine, the run, the cells."""
    return {'tool': 'study', 'study_file': str(plan.path), 'study_text': plan.text,
            'config': str(plan.config), 'config_text': plan.config_text,
            'seeds': [plan.seeds.start, plan.seeds.stop - 1], 'axes': plan.axes,
            'zip': plan.zipped, 'cells': len(plan.cells), 'missions': plan.missions,
            'versions': versions(), 'machine': describe_machine(), **run,
            'per_cell': rows}


def text_value(value: Any) -> str:
    """Return a cell value for a table or a tick label: ``0.5``, ``[20, 20, 20]``, ``gust``."""
    if isinstance(value, float):
        return f'{value:g}'
    if isinstance(value, list):
        return '[' + ', '.join(text_value(v) for v in value) + ']'
    return str(value)


def markdown(plan: StudyPlan, rows: list[dict[str, Any]], run: dict[str, Any]) -> str:
    """cells.md: one row per cell, success rate and median / p95 / worst of MAIN_METRICS."""
    def number(x: float | None) -> str:
        return '-' if x is None else f'{x:.4g}'

    lines = [f'# Study {plan.path.name}: {len(plan.cells)} cells x {len(plan.seeds)} seeds',
             '', f'Base config `{plan.config}`, seeds {plan.seeds.start}..'
             f"{plan.seeds.stop - 1}; {run['wall_time_s']:.1f} s wall time on "
             f"{run['workers']} worker(s) ({run['missions_per_s']:.1f} missions/s), "
             f'{describe_machine()}.', '',
             'Each metric: median / p95 / worst over the missions where it is defined (p95: '
             'the value 95 % of them do no worse than).', '']
    header = list(plan.axes) + ['success'] + list(MAIN_METRICS)
    lines.append('| ' + ' | '.join(f'`{h}`' if h != 'success' else h for h in header) + ' |')
    lines.append('|' + '---|' * len(header))
    for row in rows:
        parts = [text_value(row['values'][a]) for a in plan.axes]
        parts.append(f"{100.0 * row['success_rate']:.1f} %")
        for name in MAIN_METRICS:
            d = row[name]
            parts.append(f"{number(d['median'])} / {number(d['p95'])} / {number(d['worst'])}")
        lines.append('| ' + ' | '.join(parts) + ' |')
    return '\n'.join(lines) + '\n'


def write_outputs(plan: StudyPlan, out_dir: Path, run: dict[str, Any]) -> list[Path]:
    """Write study.parquet, study.json, cells.md and the plots; return the files."""
    from mission_runner.study_plots import plot_study
    table = collect(plan, out_dir)
    pq.write_table(table, out_dir / TABLE_NAME)
    rows = cell_rows(plan, table)
    (out_dir / JSON_NAME).write_text(json.dumps(study_doc(plan, rows, run), indent=1,
                                                default=_json_value) + '\n')
    (out_dir / CELLS_NAME).write_text(markdown(plan, rows, run))
    return [out_dir / n for n in (TABLE_NAME, JSON_NAME, CELLS_NAME)] + plot_study(
        plan, table, out_dir)


def _json_value(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f'not JSON: {value!r}')
