"""
The paper's figures (Figs. 3-8) and two more, for one flight, as PNG files (matplotlib).

Made with :class:`matplotlib.figure.Figure` directly (no pyplot, no GUI backend: the Agg
renderer writes the PNG), at 120 dpi. Units: m, m/s, m/s^2, N, s of sim time. Each function
takes the :class:`~mission_analysis.flight_record.FlightRecord` and the metrics dict of
:func:`mission_analysis.metrics.compute_metrics` and returns the figure;
:func:`write_figures` saves them all.

Truth and measurement: the states drawn (the path of Fig. 3, the phase planes) are the true
ones; with the simulator's measurement options on (what the guidance read differs from the
truth at some tick) Fig. 3 adds the positions the guidance read at the ticks, Figs. 4-6 the
states it read near w_j, and Fig. 7 and ``sliding_vs_reference`` the true state's s_k beside
the guidance's. A flight without measurement noise draws exactly as before.

Readable for any number of waypoints: up to :data:`LEGEND_MAX` reaching phases get one
colour and legend entry each; more are coloured by their index with a colour bar. Waypoint
names are written at most :data:`LABEL_MAX` times per figure, spread evenly.
"""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Callable

from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.colors import ListedColormap, Normalize
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator
from mission_analysis.control_metrics import true_sliding_surface
from mission_analysis.flight_record import FlightRecord
from mission_analysis.path_metrics import segment_of_states
from mpl_toolkits.mplot3d import proj3d
import numpy as np

DPI = 120
AXES = ('x', 'y', 'z')
AXIS_LABELS = ('$X_G$', '$Y_G$', '$Z_G$')
LEGEND_MAX = 10
"""Most reaching phases with a legend entry each (the tab10 colours); more: a colour bar."""
LABEL_MAX = 20
"""Most waypoint names along the time axis (the detection lines): 1/LABEL_MAX apart."""
NAME_CLEARANCE = (0.05, 0.03)
"""Fig. 3 names a waypoint only this far (x or y, fraction of the drawn box) from the names
already written: about a name's width and height at 9 pt on the 8 in figure."""
PHASE_MAP = ListedColormap(colormaps['viridis'](np.linspace(0.0, 0.9, 256)))
"""Colour by phase index beyond LEGEND_MAX phases (viridis without its pale yellow end)."""


def _seconds(t_ns: np.ndarray) -> np.ndarray:
    return np.asarray(t_ns, dtype=float) / 1e9


def _phase_colour(j: int, n: int) -> str | tuple:
    """Colour of the reaching phase towards w_{j+1} (j 0-based) of ``n`` phases."""
    return f'C{j}' if n <= LEGEND_MAX else PHASE_MAP(j / (n - 1))


def _phase_colourbar(fig: Figure, axes: list[Axes], n: int) -> None:
    """Draw the colour bar naming the phase colours of :func:`_phase_colour` (n > LEGEND_MAX)."""
    bar = fig.colorbar(ScalarMappable(Normalize(1, n), PHASE_MAP), ax=axes, aspect=40,
                       pad=0.01, ticks=MaxNLocator(nbins=10, integer=True))
    bar.set_label('reaching phase towards $w_j$: j', fontsize=9)


def _detection_lines(ax: Axes, metrics: dict, label: bool) -> None:
    """
    Dotted vertical lines at the waypoint detections; on the top axes.

    (``label``) some are named w_j, no two closer than 1/LABEL_MAX of the flight so that the names
    never touch.
    """
    detected = [w for w in metrics['waypoints'] if w['detected_time_s'] is not None]
    gap = metrics['duration_s'] / LABEL_MAX
    named = None
    for w in detected:
        t = w['detected_time_s']
        ax.axvline(t, color='0.6', linestyle=':', linewidth=1)
        if label and (named is None or t - named >= gap):
            named = t
            ax.annotate(f"w{w['index']}", (t, 1.0), xycoords=('data', 'axes fraction'),
                        xytext=(2, -10), textcoords='offset points', fontsize=8, color='0.35',
                        bbox={'facecolor': 'white', 'edgecolor': 'none', 'alpha': 0.8,
                              'pad': 0.5})


MIN_SPAN = 1.0
"""m, shortest axis range of Fig. 3 (an axis the flight hardly moves along: 2 lambda)."""
TICK_LABEL = (0.06, 0.03)
"""Width and height of an 8 pt tick label of Fig. 3, as a fraction of the drawn box."""
MIN_BOX = 0.2
"""Fig. 3 draws no axis shorter than this fraction of the longest (thinner ones stretched)."""


def _projected(ax: Axes, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``points`` (n, 3), m, as the 3D axes (limits, box and view set) project them (2D)."""
    x, y, _ = proj3d.proj_transform(*np.asarray(points).T, ax.get_proj())
    return x, y


def _projected_size(ax: Axes) -> np.ndarray:
    """Width and height of the 3D axes' box as projected (units of :func:`_projected`)."""
    corners = np.array(list(itertools.product(ax.get_xlim(), ax.get_ylim(), ax.get_zlim())))
    return np.ptp(np.vstack(_projected(ax, corners)), axis=1)


def _box_3d(ax: Axes, points: np.ndarray) -> str:
    """
    Limits, box and ticks of Fig. 3's axes (view set) for ``points`` (n, 3), m: true proportions.

    Except that each axis spans at least MIN_SPAN and is drawn at least MIN_BOX of the longest
    (stretched); a box that would project taller than matplotlib's default (4, 4, 3), which fits
    the axes, is shrunk to that height. Tick count by drawn length, so labels never crowd; the axis
    labels (m). Returns the note naming the stretched axes ('' if none).
    """
    low, high = points.min(axis=0), points.max(axis=0)
    span = np.maximum(high - low, MIN_SPAN)
    centre = (low + high) / 2.0
    box = np.maximum(span, MIN_BOX * span.max())
    for i in range(3):
        ax.set(**{f'{AXES[i]}lim': (centre[i] - 0.6 * span[i], centre[i] + 0.6 * span[i])})
    ax.tick_params(labelsize=8)
    ax.set_box_aspect((4.0, 4.0, 3.0))
    fits = _projected_size(ax)[1]
    ax.set_box_aspect(box)
    ax.set_box_aspect(box, zoom=min(1.0, fits / _projected_size(ax)[1]))
    size = _projected_size(ax).max()
    low = np.array([ax.get_xlim()[0], ax.get_ylim()[0], ax.get_zlim()[0]])
    for i, axis in enumerate((ax.xaxis, ax.yaxis, ax.zaxis)):
        ends = np.array([low, low])
        ends[1, i] += 1.2 * span[i]
        x, y = _projected(ax, ends)
        # room for a tick label along the axis as drawn: TICK_LABEL (width, height) apart
        room = abs(np.diff(x)[0]) / TICK_LABEL[0] + abs(np.diff(y)[0]) / TICK_LABEL[1]
        axis.set_major_locator(MaxNLocator(nbins=int(np.clip(room / size / 2.0, 2, 8)),
                                           steps=[1, 2, 2.5, 5, 10]))
    for i, set_label in enumerate((ax.set_xlabel, ax.set_ylabel, ax.set_zlabel)):
        # matplotlib moves an axis label off its tick labels along the axis its ticks point
        # along (y for x, x for y and z), by an amount that shrinks with that axis' share of
        # the box: pad (pt) in proportion, or the label lands on the tick labels
        share = box[(1, 0, 0)[i]] / np.linalg.norm(box)
        set_label(f'{AXES[i]} (m)', labelpad=max(4.0, 8.0 / share - 8.0))
    stretch = box / span / (box / span).min()
    return ', '.join(f'{AXES[i]} x{stretch[i]:.1f}' for i in range(3) if stretch[i] > 1.05)


def _clear_of_each_other(ax: Axes, points: np.ndarray) -> list[int]:
    """
    Return the indices of ``points`` (n, 3), m, whose names do not touch.

    Those whose names keep NAME_CLEARANCE from each other as the 3D axes project them: the last
    point, then the others in order.
    """
    x, y = _projected(ax, points)
    dx, dy = np.multiply(NAME_CLEARANCE, _projected_size(ax).max())
    named: list[int] = []
    for j in [len(points) - 1, *range(len(points) - 1)]:
        if all(abs(x[j] - x[k]) >= dx or abs(y[j] - y[k]) >= dy for k in named):
            named.append(j)
    return sorted(named)


def read_differs(record: FlightRecord) -> bool:
    """Whether the guidance read other than the true state at some tick (measurement on)."""
    return not (np.array_equal(record.measured_position, record.true_position)
                and np.array_equal(record.measured_velocity, record.true_velocity))


def fig3_path_3d(record: FlightRecord, metrics: dict) -> Figure:
    """
    Fig. 3: the 3D path flown (blue, the true one) against the reference polyline (dashed red).

    The waypoints as stars, the last one red, named where the names keep clear of each other;
    with measurement noise, the positions the guidance read at the ticks (grey dots).
    """
    m = record.mission
    n = len(m.waypoints)
    star = 180.0 * min(1.0, np.sqrt(LEGEND_MAX / n))   # pt^2: smaller when many
    fig = Figure(figsize=(8.0, 6.5), layout='constrained')
    ax = fig.add_subplot(projection='3d')
    reference = np.vstack([m.start_position, m.waypoints])
    noisy = read_differs(record)
    ax.plot(*record.position.T, color='tab:blue', linewidth=1.6,
            label='path flown (true)' if noisy else 'path flown')
    ax.plot(*reference.T, color='red', linestyle='--', linewidth=1.2,
            label='reference $\\bar{r}$ (segments)')
    if n > 1:
        ax.scatter(*m.waypoints[:-1].T, marker='*', s=star, color='tab:orange',
                   edgecolor='black', depthshade=False, label='waypoints $w_j$', zorder=5)
    ax.scatter(*m.waypoints[-1], marker='*', s=1.3 * star, color='red', edgecolor='black',
               depthshade=False, label=f'last waypoint $w_{{{n}}}$', zorder=5)
    ax.scatter(*m.start_position, marker='o', s=40, color='black', depthshade=False,
               label='start')
    if noisy:
        ax.scatter(*record.measured_position.T, marker='.', s=6, color='0.35',
                   depthshade=False, label='positions the guidance read (ticks)')
    ax.view_init(elev=22, azim=-62)
    stretched = _box_3d(ax, np.vstack([reference, record.position]))
    named = m.waypoints + [0.0, 0.0, 0.05 * np.diff(ax.get_zlim())[0]]
    for j in _clear_of_each_other(ax, named):
        ax.text(*named[j], f'w{j + 1}', fontsize=9)
    deviation = metrics['path_deviation']
    ax.set_title(f"Fig. 3: 3D path; distance to the reference RMS {deviation['rms_m']:.3f} m, "
                 f"max {deviation['max_m']:.3f} m; largest overshoot "
                 f"{metrics['max_overshoot_m'] or 0.0:.3f} m"
                 + (f'\naxes not to scale, drawn longer: {stretched}' if stretched else ''),
                 fontsize=10)
    ax.legend(loc='upper left', fontsize=8)
    return fig


def _sliding_line(ax: Axes, delta: float, band: bool) -> None:
    """Draw the line s = e + v = 0 across the axes' current limits, and the band |s| <= delta."""
    (low, high), y_limits = ax.get_xlim(), ax.get_ylim()
    e = np.array([low, high])
    ax.plot(e, -e, color='black', linestyle='--', linewidth=1.0,
            label='sliding line $s = 0$ ($v = -e$)')
    if band:
        ax.fill_between(e, -e - delta, -e + delta, color='0.5', alpha=0.3, linewidth=0,
                        label=f'band $|s| \\leq \\delta_d$ = {delta:.4f} m')
    ax.set_xlim(low, high)
    ax.set_ylim(*y_limits)


def phase_plane(record: FlightRecord, metrics: dict, axis: int) -> Figure:
    """
    Draw Figs. 4-6: the phase plane of one axis.

    Position error e = r^i - w_j^i (m) against the velocity v^i (m/s), one colour per reaching
    phase (segment to w_j; a legend up to LEGEND_MAX phases, else a colour bar), with the sliding
    line s^i = e + v = 0 (v = -e: in error coordinates the same line for every phase). Right: the
    states within 1.2 lambda of w_j, where they slide, with the band |s^i| <= delta_d^i. The
    states are the true ones; with measurement noise the right panel adds the states the
    guidance read at the ticks (grey dots: their s is the guidance's s_k).
    """
    fig = Figure(figsize=(12.0, 5.2), layout='constrained')
    whole, near = fig.subplots(1, 2, width_ratios=[1.5, 1.0])
    segment = segment_of_states(record)
    waypoints = record.mission.waypoints
    delta = record.mission.delta_d[axis]
    error = record.position[:, axis] - waypoints[segment, axis]
    velocity = record.velocity[:, axis]
    zoom = 1.2 * record.mission.detection_radius
    phases = len(waypoints)
    for ax in (whole, near):
        for j in np.unique(segment):
            mask = segment == j
            colour = _phase_colour(j, phases)
            ax.plot(error[mask], velocity[mask], color=colour, linewidth=1.3,
                    label=f'to w{j + 1}' if phases <= LEGEND_MAX else None)
            ax.plot(error[mask][0], velocity[mask][0], 'o', color=colour, markersize=5)
        ax.axhline(0.0, color='0.7', linewidth=0.8)
        ax.axvline(0.0, color='0.7', linewidth=0.8)
        ax.grid(True, alpha=0.4)
        ax.set_xlabel(f'position error $e = r^{axis + 1} - w_j^{axis + 1}$ (m)')
        ax.set_ylabel(f'velocity $v^{axis + 1}$ (m/s)')
    whole.margins(0.05)
    whole.autoscale_view()
    for limits, set_limits in ((whole.get_xlim(), whole.set_xlim),
                               (whole.get_ylim(), whole.set_ylim)):
        middle, half = np.mean(limits), max(np.ptp(limits), zoom) / 2.0   # no axis < zoom
        set_limits(middle - half, middle + half)
    _sliding_line(whole, delta, band=False)
    whole.legend(fontsize=8, loc='best', ncol=2 if phases > LEGEND_MAX // 2 else 1)
    whole.set_title('whole flight (o = start of a phase)', fontsize=10)
    close = np.abs(error) <= zoom
    v_close = velocity[close] if close.any() else np.zeros(1)
    near.set_xlim(-zoom, zoom)
    near.set_ylim(min(v_close.min(), -zoom) - 0.03, max(v_close.max(), zoom) + 0.03)
    _sliding_line(near, delta, band=True)
    shown = 2
    if read_differs(record):
        read_error = record.measured_position[:, axis] - record.active_waypoint[:, axis]
        near.plot(read_error, record.measured_velocity[:, axis], '.', color='0.35',
                  markersize=3, label='read by the guidance (ticks)')
        shown = 3
    handles, labels = near.get_legend_handles_labels()
    near.legend(handles[-shown:], labels[-shown:], fontsize=8, loc='upper right')
    near.set_title(f'within {zoom:.1f} m of $w_j$: sliding', fontsize=10)
    if phases > LEGEND_MAX:
        _phase_colourbar(fig, [whole, near], phases)
    fig.suptitle(f'Fig. {4 + axis}: phase plane, {AXIS_LABELS[axis]} direction')
    return fig


def fig7_landing_band(record: FlightRecord, metrics: dict) -> Figure:
    """
    Fig. 7: the landing (the reaching phase towards the last waypoint w_q, then the hover there).

    S^3 and s_bar^3 against time; right, the ticks after s_bar^3 reached 0 with the band s^3 =
    +-delta_d^3 (Section 4.2). s^3 is the guidance's (from what it read); with measurement
    noise the true state's s^3 is drawn too (blue).
    """
    delta = record.mission.delta_d[2]
    target = len(record.mission.waypoints)
    mask = record.active_index == target - 1
    t = _seconds(record.tick_t_ns[mask])
    s = record.sliding_surface[mask, 2]
    s_bar = record.reaching_reference[mask, 2]
    s_true = true_sliding_surface(record)[mask, 2] if read_differs(record) else None
    fig = Figure(figsize=(11.0, 4.8), layout='constrained')
    left, right = fig.subplots(1, 2)
    fig.suptitle('Fig. 7: landing detail, sliding variable $s^3$ and the band '
                 '$|s^3| \\leq \\delta_d^3$')
    if not mask.any():
        for ax in (left, right):
            ax.text(0.5, 0.5, f'the record ends before w{target} became active:\nno landing '
                    f'in it', transform=ax.transAxes, ha='center', va='center')
            ax.set_axis_off()
        return fig
    left.step(t, s, where='post', color='tab:red',
              label='$s^3_k$' if s_true is None else '$s^3_k$ the guidance computed')
    if s_true is not None:
        left.step(t, s_true, where='post', color='tab:blue', linewidth=0.9,
                  label='$s^3_k$ of the true state')
    left.step(t, s_bar, where='post', color='black', linestyle='--', label='$\\bar{s}^3_k$')
    left.set_title(f'landing phase towards w{target}: $s^3$ and its reference')
    settled = s_bar == 0.0
    if settled.any():
        left.axvspan(t[settled][0], t[-1], color='tab:green', alpha=0.12,
                     label='$\\bar{s}^3 = 0$ (right)')
        ts, ss = t[settled], s[settled]
        out = np.abs(ss) > delta
        right.plot(ts, ss, color='tab:red', linewidth=1.0)
        right.plot(ts[~out], ss[~out], 'o', color='tab:red', markersize=4,
                   label='$s^3_k$ inside the band')
        right.plot(ts[out], ss[out], 'x', color='black', markersize=6,
                   label=f'outside: {int(out.sum())} of {len(ss)} ticks')
        right.axhspan(-delta, delta, color='tab:green', alpha=0.15)
        for sign in (1.0, -1.0):
            right.axhline(sign * delta, color='black', linewidth=1.4,
                          label=(f'$\\pm\\delta_d^3$ = $\\pm${delta:.4f} m' if sign > 0
                                 else None))
        right.axhline(ss.mean(), color='tab:red', linestyle=':', linewidth=1.2,
                      label=f'mean {ss.mean():+.4f} m')
        title = (f'after $\\bar{{s}}^3$ reached 0: max $|s^3|/\\delta_d^3$ = '
                 f'{np.abs(ss).max() / delta:.2f}')
        if s_true is not None:
            true_settled = s_true[settled]
            right.plot(ts, true_settled, color='tab:blue', linewidth=0.9,
                       label=f'true state: outside {int((np.abs(true_settled) > delta).sum())}'
                             f' of {len(ss)} ticks')
            title += f'\nof the true state: {np.abs(true_settled).max() / delta:.2f}'
            ss = np.concatenate([ss, true_settled])   # the limits hold both
        span = max(np.abs(ss).max(), delta)
        right.set_ylim(min(ss.min(), -delta) - 0.15 * span, max(ss.max(), delta) + 0.45 * span)
        right.set_title(title)
        right.legend(fontsize=8, loc='upper center', ncol=2)
    else:
        right.text(0.5, 0.5, '$\\bar{s}^3$ never reached 0 in this phase',
                   transform=right.transAxes, ha='center')
    for ax in (left, right):
        ax.set_xlabel('time (s)')
        ax.set_ylabel('$s^3$ (m)')
        ax.grid(True, alpha=0.4)
    left.legend(fontsize=8, loc='best')
    return fig


def _three_axes(title: str, ylabel: str) -> tuple[Figure, np.ndarray]:
    fig = Figure(figsize=(10.0, 7.5), layout='constrained')
    axes = fig.subplots(3, 1, sharex=True)
    fig.suptitle(title)
    for i, ax in enumerate(axes):
        ax.set_ylabel(f'{ylabel.format(i=i + 1, axis=AXES[i])}')
        ax.grid(True, alpha=0.4)
    axes[-1].set_xlabel('time (s)')
    return fig, axes


def _figure_legend(fig: Figure, axes: np.ndarray) -> None:
    """One legend for the three axes, above the top one (each label once)."""
    labelled: dict[str, object] = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            labelled.setdefault(label, handle)
    axes[0].legend(list(labelled.values()), list(labelled), loc='lower center',
                   bbox_to_anchor=(0.5, 1.0), ncol=len(labelled), fontsize=9, frameon=False)


def fig8_control_inputs(record: FlightRecord, metrics: dict) -> Figure:
    """
    Fig. 8: u_k (eq. 23) per axis against time, the applied u where a limit changed it.

    And the configured bounds +-limit_i (black).
    """
    m = record.mission
    limited = metrics['limits']['any']['ticks']
    state = (f'ticks at a limit: {limited} of {len(record.tick_t_ns)}' if m.has_limits
             else 'no limits configured')
    fig, axes = _three_axes(f'Fig. 8: control inputs $u_k$ (eq. 23), {state}',
                            '$u^{i}$ {axis} (m/s$^2$)')
    t = _seconds(record.tick_t_ns)
    for i, ax in enumerate(axes):
        ax.step(t, record.control_input[:, i], where='post', color='tab:blue',
                label='$u_k$ (eq. 23)')
        if limited:
            ax.step(t, record.applied_control_input[:, i], where='post', color='tab:orange',
                    linestyle='--', label='applied (after limits)')
        if m.control_input_limit[i] > 0.0:
            for sign in (1.0, -1.0):
                ax.axhline(sign * m.control_input_limit[i], color='black', linewidth=1.4,
                           label=None if sign < 0 else 'configured bound $\\pm$limit$_i$')
        _detection_lines(ax, metrics, label=i == 0)
    _figure_legend(fig, axes)
    return fig


def sliding_vs_reference(record: FlightRecord, metrics: dict) -> Figure:
    """
    Plot s_k (eq. 12) and s_bar_k (eq. 21) per axis against time.

    The guidance's s_k; with measurement noise also the true state's (blue).
    """
    fig, axes = _three_axes('Sliding variable $s_k$ and its reaching reference '
                            '$\\bar{s}_k$ (eq. 21)', '$s^{i}$ {axis} (m)')
    t = _seconds(record.tick_t_ns)
    s_true = true_sliding_surface(record) if read_differs(record) else None
    for i, ax in enumerate(axes):
        ax.step(t, record.sliding_surface[:, i], where='post', color='tab:red',
                label=f'$s^{i + 1}_k$' + ('' if s_true is None else ' the guidance computed'))
        if s_true is not None:
            ax.step(t, s_true[:, i], where='post', color='tab:blue', linewidth=0.9,
                    label=f'$s^{i + 1}_k$ of the true state')
        ax.step(t, record.reaching_reference[:, i], where='post', color='black',
                linestyle='--', linewidth=1.0, label=f'$\\bar{{s}}^{i + 1}_k$')
        _detection_lines(ax, metrics, label=i == 0)
        ax.legend(fontsize=8, loc='lower right')
    return fig


def wind(record: FlightRecord, metrics: dict) -> Figure:
    """
    Plot the wind force F_G^d per axis (N) against time, with the plant's truncation bounds.

    And, when they differ, the bounds the guidance assumes (eq. 3).
    """
    m = record.mission
    fig, axes = _three_axes('Wind force $F_G^d$ and its bounds (eq. 3)', '$F^d$ {axis} (N)')
    t = _seconds(record.wind_t_ns)
    for i, ax in enumerate(axes):
        ax.step(t, record.wind_force[:, i], where='post', color='tab:blue', linewidth=0.9,
                label='$F_G^d$ (applied)')
        for k, bound in enumerate((m.wind_force_min[i], m.wind_force_max[i])):
            ax.axhline(bound, color='black', linewidth=1.4,
                       label='wind bounds (plant)' if k == 0 else None)
        if not (np.array_equal(m.wind_force_min, m.disturbance_force_min)
                and np.array_equal(m.wind_force_max, m.disturbance_force_max)):
            for k, bound in enumerate((m.disturbance_force_min[i], m.disturbance_force_max[i])):
                ax.axhline(bound, color='tab:gray', linestyle='--', linewidth=1.2,
                           label='bounds the guidance assumes' if k == 0 else None)
        ax.margins(y=0.12)
    _figure_legend(fig, axes)
    return fig


def _phase_plane_of(axis: int) -> Callable[[FlightRecord, dict], Figure]:
    return lambda record, metrics: phase_plane(record, metrics, axis)


FIGURES: dict[str, Callable[[FlightRecord, dict], Figure]] = {
    'fig3_path_3d.png': fig3_path_3d,
    'fig4_phase_plane_x.png': _phase_plane_of(0),
    'fig5_phase_plane_y.png': _phase_plane_of(1),
    'fig6_phase_plane_z.png': _phase_plane_of(2),
    'fig7_landing_band.png': fig7_landing_band,
    'fig8_control_inputs.png': fig8_control_inputs,
    'sliding_vs_reference.png': sliding_vs_reference,
    'wind.png': wind,
}
"""File name -> figure function, in the order of the report."""

CAPTIONS: dict[str, str] = {
    'fig3_path_3d.png': 'Fig. 3: path flown against the reference polyline',
    'fig4_phase_plane_x.png': 'Fig. 4: phase plane, x',
    'fig5_phase_plane_y.png': 'Fig. 5: phase plane, y',
    'fig6_phase_plane_z.png': 'Fig. 6: phase plane, z',
    'fig7_landing_band.png': 'Fig. 7: landing detail with the band +-delta_d^3',
    'fig8_control_inputs.png': 'Fig. 8: control inputs u_k',
    'sliding_vs_reference.png': 's_k against s_bar_k',
    'wind.png': 'wind force F_G^d',
}


def write_figures(record: FlightRecord, metrics: dict, out_dir: str | Path) -> list[Path]:
    """Save every figure of :data:`FIGURES` into ``out_dir``; the paths written."""
    out_dir = Path(out_dir)
    written = []
    for name, make in FIGURES.items():
        fig = make(record, metrics)
        fig.savefig(out_dir / name, dpi=DPI)
        written.append(out_dir / name)
    return written
