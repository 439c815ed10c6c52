"""
Every figure of ``analyze`` and of ``monte_carlo`` renders readably for any waypoint count.

Synthetic flights of 1, 5 and 100 waypoints: no matplotlib warning (turned into errors, so a
collapsed constrained layout fails), the PNG of the size its figsize and dpi give, not blank, and
no overlap among the tick and axis labels of an axes or among the names written in a plot.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
import warnings

from matplotlib.figure import Figure
from matplotlib.text import Text
from matplotlib.transforms import Bbox
from mission_analysis.figures import FIGURES
from mission_analysis.metrics import compute_metrics
from mission_runner.batch_loop import AXIS_METRICS, SCALAR_METRICS, WAYPOINT_METRICS
from mission_runner.monte_carlo import histograms, report, Study
import numpy as np
from PIL import Image
import pytest
from synthetic_flights import make_mission, make_record, PAPER_MISSION, polyline_path

# Pixel size (width, height) = figsize (in) x dpi, from the figure functions' figsize and the
# 120 dpi of analyze (figures.py) and 100 dpi of monte_carlo's histograms.
FIGURE_PIXELS = {
    'fig3_path_3d.png': (960, 780),               # 8.0 x 6.5 in
    'fig4_phase_plane_x.png': (1440, 624),        # 12.0 x 5.2 in
    'fig5_phase_plane_y.png': (1440, 624),
    'fig6_phase_plane_z.png': (1440, 624),
    'fig7_landing_band.png': (1320, 576),         # 11.0 x 4.8 in
    'fig8_control_inputs.png': (1200, 900),       # 10.0 x 7.5 in
    'sliding_vs_reference.png': (1200, 900),
    'wind.png': (1200, 900),
}
HISTOGRAM_PIXELS = {1: (600, 430), 3: (1500, 430)}   # (4.5 panels + 1.5) x 4.3 in
PAPER_WAYPOINTS = [[0, 0, 3], [3, 0, 3], [3, 3, 3], [6, 3, 3], [6, 3, 0]]


def lawnmower(n: int) -> list[list[float]]:
    """``n`` >= 3 waypoints: take off to 3 m, 3 m legs alternately along x and y, land."""
    points, y = [[0.0, 0.0, 3.0]], 0.0
    for leg in range(n - 2):
        x = points[-1][0] + (3.0 if leg % 2 == 0 else 0.0)
        y = y if leg % 2 == 0 else 3.0 - y
        points.append([x, y, 3.0])
    return points + [[points[-1][0], points[-1][1], 0.0]]


MISSIONS = {1: [[0.0, 0.0, 3.0]], 5: PAPER_WAYPOINTS, 100: lawnmower(100)}


def flight(waypoints: list[list[float]]):
    """
    Return a flight along the waypoints at 1.5 m/s (2 s per 3 m leg), then 3 s of hover.

    With a seeded wind, u and s = e + v (eq. 12 with sigma = [I I]^T) so every panel has data.
    """
    mission = make_mission(waypoints)
    positions = polyline_path([[0.0, 0.0, 0.0], *waypoints], 2.0)
    positions = np.vstack([positions, np.repeat(positions[-1:], 300, axis=0)])
    record = make_record(mission, positions)
    rng = np.random.default_rng(13)
    ticks = len(record.tick_t_ns)
    error = record.position[::10] - record.active_waypoint
    limit = np.array([0.2, 0.2, 0.15])                       # N, Table 2 bounds
    return make_record(
        mission, positions, sliding_surface=error + record.velocity[::10],
        control_input=rng.normal(0.0, 0.3, (ticks, 3)),
        applied_control_input=np.zeros((ticks, 3)),
        wind_force=np.clip(rng.normal(0.0, 0.1, (ticks, 3)), -limit, limit))


def render(make, *args) -> Figure:
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        return make(*args)


def assert_readable_png(path: Path, size: tuple[int, int]) -> None:
    image = np.asarray(Image.open(path).convert('RGB'))
    assert (image.shape[1], image.shape[0]) == size, path.name
    ink = np.any(image < 250, axis=2).mean()
    colours = len(np.unique(image.reshape(-1, 3), axis=0))
    # A blank figure has 1 colour and no ink; the sparsest figures here measure about 9 %
    # ink and 270 colours, text and axes alone (no data drawn) about 3 % and 150.
    assert ink > 0.02 and colours > 100, f'{path.name}: ink {ink:.3f}, {colours} colours'


def overlapping_texts(fig: Figure, drawn: list[tuple[Text, Bbox]]) -> list[str]:
    """
    Pairs of drawn texts that overlap within one group.

    The tick labels and axis labels of one axes, or the names an axes writes into its plot
    (ax.text, ax.annotate), as text.
    """
    group = {}
    for ax in fig.axes:
        for text in ax.texts:
            group[text] = ('names', id(ax))
        for axis in (getattr(ax, f'{a}axis') for a in 'xyz' if hasattr(ax, f'{a}axis')):
            group[axis.label] = ('axes', id(ax))
            for tick in axis.majorTicks + axis.minorTicks:
                group[tick.label1] = group[tick.label2] = ('axes', id(ax))
    found = set()
    for i, (text, box) in enumerate(drawn):
        for other, other_box in drawn[i + 1:]:
            if (text is not other and text in group and group[text] == group.get(other)
                    and box.overlaps(other_box)):
                found.add(' / '.join(sorted([repr(text.get_text()), repr(other.get_text())])))
    return sorted(found)


def save(fig: Figure, path: Path, monkeypatch) -> list[str]:
    """
    Save ``fig`` at analyze's 120 dpi with warnings as errors.

    The overlapping texts of that drawing (each text's box recorded as it is drawn: a 3D axis moves
    its tick labels while it draws).
    """
    drawn: list[tuple[Text, Bbox]] = []
    draw_text = Text.draw

    def recording_draw(text: Text, renderer) -> None:
        draw_text(text, renderer)
        if text.get_visible() and text.get_text():
            drawn.append((text, text.get_window_extent(renderer)))

    with monkeypatch.context() as patch, warnings.catch_warnings():
        patch.setattr(Text, 'draw', recording_draw)
        warnings.simplefilter('error')
        fig.savefig(path, dpi=120)
    return overlapping_texts(fig, drawn)


@pytest.fixture(scope='module', params=sorted(MISSIONS), ids=lambda n: f'{n}_waypoints')
def analysed(request):
    record = flight(MISSIONS[request.param])
    return record, compute_metrics(record)


@pytest.mark.parametrize('name', sorted(FIGURE_PIXELS))
def test_analyze_figure_renders_without_warnings_at_its_size_and_not_blank(
        analysed, name, tmp_path, monkeypatch):
    record, metrics = analysed
    assert set(FIGURES) == set(FIGURE_PIXELS)     # a new figure needs its size here
    fig = render(FIGURES[name], record, metrics)
    overlaps = save(fig, tmp_path / name, monkeypatch)
    assert_readable_png(tmp_path / name, FIGURE_PIXELS[name])
    assert overlaps == []


def test_the_100_waypoint_phase_plane_has_a_colour_bar_not_100_legend_entries(analysed):
    record, metrics = analysed
    fig = render(FIGURES['fig4_phase_plane_x.png'], record, metrics)
    whole = fig.axes[0]
    entries = len(whole.get_legend().get_texts())
    n = len(record.mission.waypoints)
    if n == 100:
        assert entries == 1 and len(fig.axes) == 3          # sliding line; two panels + bar
    else:
        assert entries == n + 1 and len(fig.axes) == 2      # to w1..wn and the sliding line


@pytest.mark.parametrize('waypoints', [1, 100], ids=lambda n: f'{n}_waypoints')
def test_monte_carlo_histograms_render_without_warnings_at_their_size(waypoints, tmp_path):
    """
    Check the histograms of 20 synthetic missions of the given waypoint count.

    One metric equal in every mission (a degenerate histogram) and some missions without a mission
    time. (The paper's 5 waypoints: test_monte_carlo.py, on real flights.)
    """
    text = PAPER_MISSION.read_text()
    paper = ('waypoints: [0.0, 0.0, 3.0,  3.0, 0.0, 3.0,  3.0, 3.0, 3.0,  '
             '6.0, 3.0, 3.0,  6.0, 3.0, 0.0]')
    assert paper in text
    flat = ', '.join(f'{c:.1f}' for w in MISSIONS[waypoints] for c in w)
    config = tmp_path / 'mission.yaml'
    config.write_text(text.replace(paper, f'waypoints: [{flat}]'))
    rng = np.random.default_rng(waypoints)
    runs = 20
    results = {name: rng.gamma(4.0, 0.05, runs) for name in SCALAR_METRICS}
    results['mission_time_s'] = np.round(rng.normal(33.0, 0.3, runs), 1)
    results['mission_time_s'][:3] = np.nan                      # not completed
    results['overshoot_max_m'] = np.zeros(runs)                 # the same in every mission
    results.update({name: rng.uniform(0.5, 1.0, (runs, 3)) for name in AXIS_METRICS})
    results.update({name: rng.uniform(0.0, 1.0, (runs, waypoints)) for name in WAYPOINT_METRICS})
    results['completed'] = np.isfinite(results['mission_time_s'])
    results['seed'] = np.arange(runs)
    doc = report(Study(config), list(range(runs)), 1, results, 1.0)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        pngs = histograms(doc, results, tmp_path)
    assert {p.name for p in pngs} == {f'hist_{n}.png' for n in [*SCALAR_METRICS, *AXIS_METRICS]}
    for png in pngs:
        panels = 3 if png.stem[len('hist_'):] in AXIS_METRICS else 1
        assert_readable_png(png, HISTOGRAM_PIXELS[panels])


def noisy(record):
    """Return the same flight, the guidance having read its ticks' states with 1 cm noise."""
    rng = np.random.default_rng(27)
    read_p = record.true_position + rng.normal(0.0, 0.01, record.true_position.shape)
    read_v = record.true_velocity + rng.normal(0.0, 0.01, record.true_velocity.shape)
    return dataclasses.replace(record, measured_position=read_p, measured_velocity=read_v,
                               sliding_surface=read_p - record.active_waypoint + read_v)


def labels_of(fig: Figure) -> set[str]:
    return {text for ax in fig.axes for text in ax.get_legend_handles_labels()[1]}


@pytest.mark.parametrize('name, added', [
    ('fig3_path_3d.png', 'positions the guidance read (ticks)'),
    ('fig6_phase_plane_z.png', 'read by the guidance (ticks)'),
    ('fig7_landing_band.png', '$s^3_k$ of the true state'),
    ('sliding_vs_reference.png', '$s^3_k$ of the true state')])
def test_a_noisy_flight_draws_truth_and_measurement(name, added, tmp_path, monkeypatch):
    record = flight(PAPER_WAYPOINTS)
    read = noisy(record)
    metrics = compute_metrics(read)
    assert added not in labels_of(render(FIGURES[name], record, compute_metrics(record)))
    fig = render(FIGURES[name], read, metrics)
    assert added in labels_of(fig)
    overlaps = save(fig, tmp_path / name, monkeypatch)
    assert_readable_png(tmp_path / name, FIGURE_PIXELS[name])
    assert overlaps == []
