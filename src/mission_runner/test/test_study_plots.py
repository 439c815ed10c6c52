"""The study plots stay readable from 2 to 50 values per axis: tick labels never overlap."""

from __future__ import annotations

from pathlib import Path

from mission_runner import study_plots
from mission_runner.study_file import StudyPlan
import numpy as np
import pyarrow as pa
import pytest


def fake_plan(axes: dict, seeds: int, name: str = 'fake.yaml') -> StudyPlan:
    """Return a plan of ``axes`` whose cells are only counted (the plots read the table)."""
    cells = int(np.prod([len(v) for v in axes.values()]))
    return StudyPlan(Path(name), '', Path('base.yaml'), '', range(seeds), axes, [],
                     [None] * cells)


def fake_table(cells: int, seeds: int) -> pa.Table:
    """Made-up metrics per (cell, seed), some NaN (a metric not defined)."""
    rng = np.random.default_rng(1)
    n = cells * seeds
    data = {'cell': np.repeat(np.arange(cells, dtype=np.int32), seeds),
            'completed': rng.random(n) < 0.9}
    for name in study_plots.PLOTTED[1:] + tuple(study_plots.TRUE_BESIDE.values()):
        values = rng.random(n)
        values[rng.random(n) < 0.05] = np.nan
        data[name] = values
    return pa.table(data)


def tick_boxes_overlap(path: Path, figure) -> list[str]:
    """Names of the axes whose visible tick labels overlap each other."""
    figure.canvas.draw()
    renderer = figure.canvas.get_renderer()
    bad = []
    for ax in figure.axes:
        for which, labels in (('x', ax.get_xticklabels()), ('y', ax.get_yticklabels())):
            boxes = [t.get_window_extent(renderer) for t in labels if t.get_text()]
            for a, b in zip(boxes, boxes[1:]):
                if a.overlaps(b):
                    bad.append(f'{path.name} {ax.get_title()} {which}')
    return bad


@pytest.mark.parametrize('count', [2, 12, 50])
def test_one_axis_and_heatmap_labels_do_not_overlap(count, tmp_path, monkeypatch):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figures = []
    monkeypatch.setattr(plt, 'close', figures.append)   # keep them to measure the labels
    values = [[20 + i, 20 + i, 20 + i] for i in range(count)]
    one = fake_plan({'smc_guidance_node.convergence_steps': values}, 4)
    written = study_plots.plot_study(one, fake_table(count, 4), tmp_path)
    two = fake_plan({'quad_sim_node.mass': [0.5 + 0.01 * i for i in range(count)],
                     'wind_scale': [0.1 * (i + 1) for i in range(count)]}, 3)
    written += study_plots.plot_study(two, fake_table(count * count, 3), tmp_path)
    assert [p.name for p in written] == [
        'metrics_vs_smc_guidance_node-convergence_steps.png', 'heatmap_success_rate.png',
        'heatmap_band_fraction_z.png', 'heatmap_band_fraction_true_z.png']
    assert all(p.stat().st_size > 0 for p in written)
    overlaps = [o for p, f in zip(written, figures) for o in tick_boxes_overlap(p, f)]
    assert not overlaps, overlaps
    for figure in figures:
        for ax in figure.axes[:1]:
            assert 2 <= len([t for t in ax.get_xticklabels() if t.get_text()]) <= \
                study_plots.MAX_LABELS


def test_a_long_study_name_keeps_the_titles_inside_the_figure(tmp_path, monkeypatch):
    """Regression: the 5 x 3 heatmap of attitude_rate_x_wind_scale.yaml lost its title's ends."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    figures = []
    monkeypatch.setattr(plt, 'close', figures.append)   # keep them to measure the titles
    plan = fake_plan({'attitude_rate': [100.0, 200.0, 250.0, 500.0, 1000.0],
                      'wind_scale': [1.0, 2.0, 5.0]}, 3, 'attitude_rate_x_wind_scale.yaml')
    study_plots.plot_study(plan, fake_table(15, 3), tmp_path)
    assert len(figures) == len(study_plots.HEATMAPS)
    for figure in figures:
        figure.canvas.draw()
        renderer = figure.canvas.get_renderer()
        for ax in figure.axes:
            box = ax.title.get_window_extent(renderer)
            assert figure.bbox.x0 <= box.x0 and box.x1 <= figure.bbox.x1, ax.get_title()


def test_a_dimension_of_one_value_does_not_count(tmp_path):
    one_cell = fake_plan({'wind_scale': [1.0], 'wind_model': ['gust']}, 5)
    assert study_plots.plot_study(one_cell, fake_table(1, 5), tmp_path) == []
    line = fake_plan({'wind_scale': [1.0], 'quad_sim_node.mass': [0.9, 1.0, 1.1]}, 5)
    written = study_plots.plot_study(line, fake_table(3, 5), tmp_path)
    assert [p.name for p in written] == ['metrics_vs_quad_sim_node-mass.png']
