"""
Write ``metrics.json`` and ``report.md`` for one flight.

``metrics.json`` is the metrics dict (indent 2); ``report.md`` a markdown report: a short
summary first, then the mission, the metrics, the per-waypoint table, condition (22) per
segment and the figures. The band is reported for s_k as the guidance computed it (from
what it read) and for s_k of the true state (``sliding_band``, ``sliding_band_true``).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterable

AXES = ('x', 'y', 'z')


def _num(value: Any, digits: int = 3, unit: str = '') -> str:
    if value is None:
        return '-'
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_num(v, digits) for v in value) + ']' + (f' {unit}' if unit else '')
    if isinstance(value, float):
        text = (f'{value:.{digits}f}' if abs(value) >= 10 ** -digits or value == 0
                else f'{value:.3g}')
    else:
        text = str(value)
    return f'{text} {unit}' if unit else text


def _percent(value: float | None) -> str:
    return '-' if value is None else f'{100.0 * value:.1f} %'


def _per_axis(metrics_by_axis: dict, key: str, fmt=_num) -> str:
    return ' / '.join(fmt(metrics_by_axis[a][key]) for a in AXES)


def _limit_text(limits: dict) -> str:
    configured = limits['configured']
    parts = []
    if any(v is not None for v in configured['control_input_limit_m_s2']):
        parts.append(f"|u_i| <= {_num(configured['control_input_limit_m_s2'], 2)} m/s^2")
    if configured['max_tilt_deg'] is not None:
        parts.append(f"tilt <= {configured['max_tilt_deg']:.1f} deg")
    if configured['thrust_min_n'] is not None or configured['thrust_max_n'] is not None:
        parts.append(f"|F_bar| in [{_num(configured['thrust_min_n'], 2)}, "
                     f"{_num(configured['thrust_max_n'], 2)}] N")
    return '; '.join(parts) if parts else 'none configured'


BAND_OF = (('sliding_band', "the guidance's s_k (from what it read)"),
           ('sliding_band_true', 's_k of the true state'))
"""The two bands' keys and what each counts, in the order the report gives them."""


def _band_rows(m: dict) -> list[str]:
    rows = []
    for key, of in BAND_OF:
        band = m[key]
        rows += [f"| ticks with \\|s^i\\| <= delta_d^i once s_bar^i = 0, {of}, x / y / z | "
                 f"{_per_axis(band, 'fraction_inside', _percent)} "
                 f"(of {_per_axis(band, 'ticks')} ticks) |",
                 f"| largest \\|s^i\\| / delta_d^i once s_bar^i = 0, {of}, x / y / z | "
                 f"{_per_axis(band, 'max_ratio', lambda v: _num(v, 2))} |"]
    return rows


def metrics_table(m: dict) -> list[str]:
    """Return the headline metrics as markdown table rows (the path ones on the true path)."""
    limits, tv = m['limits'], m['chattering']['u']
    mission_time = ('not completed' if m['mission_time_s'] is None
                    else f"{m['mission_time_s']:.2f} s ({m['completion_source']})")
    limit_rows = [f"| time at any limit | {limits['any']['ticks']} ticks, "
                  f"{_percent(limits['any']['fraction'])}, {limits['any']['seconds']:.1f} s |"]
    for name, entry in limits.items():
        if name not in ('configured', 'any'):
            limit_rows.append(f"| at limit `{name}` | {entry['ticks']} ticks, "
                              f"{_percent(entry['fraction'])}, {entry['seconds']:.1f} s |")
    return [
        '| metric | value |', '|---|---|',
        f'| mission time | {mission_time} |',
        f"| cross-track error to the segment flown, RMS / max | "
        f"{_num(m['cross_track']['rms_m'])} / {_num(m['cross_track']['max_m'])} m |",
        f"| distance to the reference polyline, RMS / max | "
        f"{_num(m['path_deviation']['rms_m'])} / {_num(m['path_deviation']['max_m'])} m |",
        f"| largest overshoot past a waypoint | {_num(m['max_overshoot_m'])} m |",
        *_band_rows(m),
        f"| max tilt, vehicle / setpoint | {m['tilt_deg']['vehicle_max']:.2f} / "
        f"{m['tilt_deg']['setpoint_max']:.2f} deg |",
        f"| thrust \\|F_bar\\| range | {m['thrust_n']['min']:.3f} .. "
        f"{m['thrust_n']['max']:.3f} N |",
        f'| configured limits | {_limit_text(limits)} |',
        *limit_rows,
        f"| final hover error (distance to w_q at the end) | "
        f"{_num(m['final_hover_error_m'], 4)} m |",
        f"| total variation of u (eq. 23), x / y / z | {_per_axis(tv, 'total_m_s2', _num)} "
        f"m/s^2 ({_per_axis(tv, 'per_second_m_s3', _num)} m/s^2 per s) |",
    ]


def _segment_name(segment: dict) -> str:
    """``segment 3 (w2 -> w3)``; w0 is the start position."""
    j = segment['segment']
    return f'segment {j} (w{j - 1} -> w{j})'


def summary(m: dict) -> list[str]:
    """
    Return the short summary the report leads with, as markdown bullet lines.

    Completion and mission time, the worst cross-track error and its segment (on the true path),
    the band per axis of the guidance's s_k and of the true state's, and the worst segment (the
    largest cross-track RMS).
    """
    detected = sum(w['detected_time_s'] is not None for w in m['waypoints'])
    count = f"{detected} of {len(m['waypoints'])} waypoints detected"
    if m['completed']:
        done = (f"**Completed** at {m['mission_time_s']:.2f} s of sim time "
                f"({m['completion_source']}); {count}.")
    else:
        done = f"**Not completed** within the {m['duration_s']:.2f} s recorded; {count}."
    lines = [f'- {done}']
    flown = [s for s in m['cross_track']['segments'] if s['states'] > 0]
    if flown:
        worst_max = max(flown, key=lambda s: s['max_m'])
        worst_rms = max(flown, key=lambda s: s['rms_m'])
        lines.append(f"- Worst cross-track error {_num(worst_max['max_m'])} m, on "
                     f"{_segment_name(worst_max)}; RMS over the flight "
                     f"{_num(m['cross_track']['rms_m'])} m.")
    for key, of in BAND_OF:
        band = m[key]
        lines.append(f"- Band \\|s^i\\| <= delta_d^i once s_bar^i = 0, {of}, x / y / z: "
                     f"{_per_axis(band, 'fraction_inside', _percent)} of the ticks; largest "
                     f"\\|s^i\\| / delta_d^i "
                     f"{_per_axis(band, 'max_ratio', lambda v: _num(v, 2))}.")
    if flown:
        overshoot = m['overshoot'][worst_rms['segment'] - 1]['overshoot_m']
        lines.append(f"- Worst segment (largest cross-track RMS): {_segment_name(worst_rms)}, "
                     f"RMS {_num(worst_rms['rms_m'])} m, max {_num(worst_rms['max_m'])} m, "
                     f"overshoot past w{worst_rms['segment']} {_num(overshoot, 4)} m.")
    return lines


def report_markdown(m: dict, figures: Iterable[tuple[str, str]]) -> str:
    """Return the report; ``figures`` are (file name relative to the report, caption) pairs."""
    mission = m['mission']
    lines = [f"# Mission analysis: `{m['source']}`", '',
             f"{m['states']} states and {m['ticks']} guidance ticks over {m['duration_s']:.2f} s "
             f"of sim time. Equation and figure numbers are the paper's.", '', '## Summary', '',
             *summary(m), '', '## Mission', '',
             f"{len(m['waypoints'])} waypoints. Detection radius lambda = "
             f"{mission['detection_radius_m']} m, T = "
             f"{mission['sampling_time_s']} s, tau = {mission['convergence_steps']} samples, "
             f"delta_d = {_num(mission['delta_d_m'], 5)} m, d_0 = {_num(mission['d_0_m'], 5)} m, "
             f"start w_0 = {mission['start_position_m']} m.", '',
             '## Metrics', '', *metrics_table(m), '', '## Per waypoint', '',
             '| waypoint | position (m) | detected at (s) | overshoot (m) | cross-track RMS / '
             'max on the way to it (m) |', '|---|---|---|---|---|']
    for w, o, seg in zip(m['waypoints'], m['overshoot'], m['cross_track']['segments']):
        lines.append(f"| w{w['index']} | {w['position_m']} | {_num(w['detected_time_s'], 2)} | "
                     f"{_num(o['overshoot_m'], 4)} | {_num(seg['rms_m'])} / "
                     f"{_num(seg['max_m'])} |")
    lines += ['', '## Condition (22) per segment', '',
              'tau^i < |s_0^i| / (2 delta_d^i), with s_0 = s at the first tick of the segment.',
              '',
              '| segment | towards | k_start | s_0 (m) | \\|s_0\\| / (2 delta_d) | x | y | z |',
              '|---|---|---|---|---|---|---|---|']
    for c in m['condition_22']:
        lines.append(f"| {c['segment']} | {c['waypoint_m']} | {c['k_start']} | "
                     f"{_num(c['s_0_m'], 4)} | {_num(c['bound_samples'], 1)} | "
                     + ' | '.join(c['verdict']) + ' |')
    if m['problems']:
        lines += ['', '## What could not be read', ''] + [f'- {p}' for p in m['problems']]
    lines += ['', '## Figures', '']
    for name, caption in figures:
        lines += [f'![{caption}]({name})', '', f'*{caption}*', '']
    return '\n'.join(lines).rstrip() + '\n'


def write_report(m: dict, figures: Iterable[tuple[str, str]], out_dir: str | Path
                 ) -> tuple[Path, Path]:
    """Write ``metrics.json`` and ``report.md`` into ``out_dir``; their paths."""
    out_dir = Path(out_dir)
    metrics_path = out_dir / 'metrics.json'
    report_path = out_dir / 'report.md'
    metrics_path.write_text(json.dumps(m, indent=2) + '\n')
    report_path.write_text(report_markdown(m, figures))
    return metrics_path, report_path
