"""
Plots of a finished study, from its table.

One grid dimension (an axis, or a zip group): each main metric and the success rate
against it, the median of the cell with its 5-95 % range shaded (``metrics_vs_<axis>.png``,
one file with a panel per metric; the z band panels also draw the band of the true state's
s_k, orange, :data:`TRUE_BESIDE`). Two dimensions: heatmaps of the success rate and of the
median z band fraction, of the guidance's s_k and of the true state's
(``heatmap_success_rate.png``, ``heatmap_band_fraction_z.png``,
``heatmap_band_fraction_true_z.png``).
Tick labels are thinned to at most :data:`MAX_LABELS` per axis, and further until no two
overlap as drawn, so 2 to 50 values per axis stay readable; heatmap cells carry their
number up to 15 x 15 cells. Studies of more dimensions get cells.md only.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from mission_runner.study_file import StudyPlan
import numpy as np
import pyarrow as pa

MAX_LABELS = 16
ANNOTATE_UP_TO = 15
PLOTTED = ('success_rate', 'mission_time_s', 'cross_track_max_m', 'band_fraction_z',
           'band_ratio_max_z', 'max_tilt_deg')
TRUE_BESIDE = {'band_fraction_z': 'band_fraction_true_z',
               'band_ratio_max_z': 'band_ratio_max_true_z'}
"""A band panel's metric (the guidance's s_k) -> the same of the true state, drawn with it
(in a table that has it: tables from before the measurement model do not)."""
HEATMAPS = ('success_rate', 'band_fraction_z', 'band_fraction_true_z')


def dimensions(plan: StudyPlan) -> list[list[str]]:
    """Return the grid's dimensions in order: each a zip group or a single axis."""
    out: list[list[str]] = []
    for axis in plan.axes:
        group = next((g for g in plan.zipped if axis in g), [axis])
        if group not in out:
            out.append(group)
    return out


def labels(plan: StudyPlan, group: list[str]) -> list[str]:
    """Tick labels of a dimension's values (a zip group's values joined by ' / ')."""
    from mission_runner.study_report import text_value
    count = len(plan.axes[group[0]])
    return [' / '.join(text_value(plan.axes[a][i]) for a in group) for i in range(count)]


def numeric(plan: StudyPlan, group: list[str]) -> np.ndarray | None:
    """Return the first axis's values as numbers (a plain number line), or None (categories)."""
    values = plan.axes[group[0]]
    if len(group) == 1 and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                               for v in values):
        return np.asarray(values, dtype=float)
    return None


def set_ticks(ax: Any, which: str, positions: np.ndarray, texts: list[str], step: int) -> None:
    """Every ``step``-th tick labelled; long or many x labels slanted."""
    picked = list(range(0, len(texts), step))
    if which == 'x':
        ax.set_xticks(positions[picked])
        slant = len(picked) > 8 or max(len(t) for t in texts) > 6
        ax.set_xticklabels([texts[i] for i in picked], rotation=40 if slant else 0,
                           ha='right' if slant else 'center', fontsize=8)
    else:
        ax.set_yticks(positions[picked])
        ax.set_yticklabels([texts[i] for i in picked], fontsize=8)


def first_step(texts: list[str]) -> int:
    """Label every n-th tick so that at most MAX_LABELS are labelled."""
    return max(1, math.ceil(len(texts) / MAX_LABELS))


def labels_overlap(ax: Any, which: str, renderer: Any) -> bool:
    """Whether two neighbouring tick labels of ``ax``'s ``which`` axis overlap as drawn."""
    texts = ax.get_xticklabels() if which == 'x' else ax.get_yticklabels()
    boxes = [t.get_window_extent(renderer) for t in texts if t.get_text()]
    return any(a.overlaps(b) for a, b in zip(boxes, boxes[1:]))


def fit_ticks(fig: Any, ticks: list[tuple[Any, str, np.ndarray, list[str]]]) -> None:
    """
    Label at most MAX_LABELS ticks per axis, fewer until no two labels overlap as drawn.

    Call it after the layout is final.
    """
    steps = [first_step(texts) for _, _, _, texts in ticks]
    pending = list(range(len(ticks)))
    while pending:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        pending = [i for i in pending if steps[i] < len(ticks[i][3])
                   and labels_overlap(ticks[i][0], ticks[i][1], renderer)]
        for i in pending:
            steps[i] += 1
            set_ticks(*ticks[i], steps[i])


def cell_values(table: pa.Table, name: str, cells: int) -> list[np.ndarray]:
    """Per cell index: the metric's defined values (success rate: completed as 0/1)."""
    index = table.column('cell').to_numpy()
    source = 'completed' if name == 'success_rate' else name
    values = table.column(source).to_numpy(zero_copy_only=False).astype(float)
    return [values[(index == c) & np.isfinite(values)] for c in range(cells)]


def plot_one_axis(plan: StudyPlan, table: pa.Table, group: list[str], out_dir: Path) -> Path:
    """Each PLOTTED metric against the one dimension: median and 5-95 % range."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    texts = labels(plan, group)
    x = numeric(plan, group)
    positions = x if x is not None else np.arange(len(texts), dtype=float)
    fig, axes = plt.subplots(2, 3, figsize=(15, 8.5), squeeze=False)
    ticks = []
    for ax, name in zip(axes.flat, PLOTTED):
        per_cell = cell_values(table, name, len(plan.cells))
        if name == 'success_rate':
            ax.plot(positions, [100.0 * v.mean() if v.size else np.nan for v in per_cell],
                    'o-', color='tab:green')
            ax.set_ylabel('success rate (%)')
        else:
            median, low, high = (np.array([np.percentile(v, q) if v.size else np.nan
                                           for v in per_cell]) for q in (50, 5, 95))
            ax.fill_between(positions, low, high, color='tab:blue', alpha=0.25,
                            label='5-95 % of missions')
            ax.plot(positions, median, 'o-', color='tab:blue', label='median')
            true = TRUE_BESIDE.get(name)
            if true in table.column_names:
                ax.plot(positions, [np.median(v) if v.size else np.nan
                                    for v in cell_values(table, true, len(plan.cells))],
                        's--', color='tab:orange', label='median, true state')
            ax.set_ylabel(name)
            ax.legend(fontsize=8)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel(' / '.join(group), fontsize=9)
        ax.grid(alpha=0.3)
        ticks.append((ax, 'x', positions, texts))
        set_ticks(ax, 'x', positions, texts, first_step(texts))
    fig.suptitle(f'{plan.path.name}: {len(plan.seeds)} seeds a cell', fontsize=11)
    return save(fig, ticks, out_dir / f"metrics_vs_{'_'.join(group).replace('.', '-')}.png")


def plot_heatmap(plan: StudyPlan, table: pa.Table, rows: list[str], columns: list[str],
                 name: str, out_dir: Path) -> Path:
    """Return a heatmap of ``name`` (success rate in %, else the median) over two dimensions."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    row_texts, column_texts = labels(plan, rows), labels(plan, columns)
    per_cell = cell_values(table, name, len(plan.cells))
    if name == 'success_rate':
        values = [100.0 * v.mean() if v.size else np.nan for v in per_cell]
        what = 'success rate (%)'
    else:
        values = [float(np.median(v)) if v.size else np.nan for v in per_cell]
        what = f'median {name}'
    grid = np.asarray(values).reshape(len(row_texts), len(column_texts))
    width = min(16.0, 4.0 + 0.35 * len(column_texts))
    height = min(12.0, 3.0 + 0.3 * len(row_texts))
    fig, ax = plt.subplots(figsize=(width, height))
    image = ax.imshow(grid, origin='lower', aspect='auto', cmap='viridis')
    fig.colorbar(image, ax=ax, label=what)
    if len(row_texts) <= ANNOTATE_UP_TO and len(column_texts) <= ANNOTATE_UP_TO:
        middle = np.nanmean(grid) if np.isfinite(grid).any() else 0.0
        for (i, j), value in np.ndenumerate(grid):
            ax.text(j, i, '-' if not np.isfinite(value) else f'{value:.3g}', ha='center',
                    va='center', fontsize=7, color='white' if value < middle else 'black')
    ticks = [(ax, 'x', np.arange(len(column_texts), dtype=float), column_texts),
             (ax, 'y', np.arange(len(row_texts), dtype=float), row_texts)]
    for tick in ticks:
        set_ticks(*tick, first_step(tick[3]))
    ax.set_xlabel(' / '.join(columns))
    ax.set_ylabel(' / '.join(rows))
    # two lines: the study's name alone can be as wide as a few-column heatmap
    ax.set_title(f'{plan.path.name}\n{what}, {len(plan.seeds)} seeds a cell', fontsize=10)
    return save(fig, ticks, out_dir / f'heatmap_{name}.png')


def save(fig: Any, ticks: list[tuple[Any, str, np.ndarray, list[str]]], path: Path) -> Path:
    """Lay ``fig`` out, fit its tick labels, write it to ``path`` and close it."""
    import matplotlib.pyplot as plt
    fig.tight_layout()
    fit_ticks(fig, ticks)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def plot_study(plan: StudyPlan, table: pa.Table, out_dir: Path) -> list[Path]:
    """
    Return the plots the study's number of dimensions calls for (module docstring).

    A dimension of one value does not count (monte_carlo's one cell gets none).
    """
    dims = [group for group in dimensions(plan) if len(plan.axes[group[0]]) > 1]
    if len(dims) == 1:
        return [plot_one_axis(plan, table, dims[0], out_dir)]
    if len(dims) == 2:
        return [plot_heatmap(plan, table, dims[0], dims[1], name, out_dir)
                for name in HEATMAPS if name == 'success_rate' or name in table.column_names]
    return []
