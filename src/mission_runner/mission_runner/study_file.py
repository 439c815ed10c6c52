"""
The study file: a base config, the seeds and the axes, expanded into validated cells.

A study file is YAML::

    config: ../paper_mission.yaml   # the base parameter file (relative to this file, or a
                                    # config shipped with mission_runner, e.g. lawnmower.yaml)
    seeds: {start: 0, count: 1000}  # wind seeds start .. start + count - 1, every cell
    max_duration: 120.0             # s of sim time (optional; default the config's)
    kernel: compiled                # optional: compiled (default) or numpy (the reference)
    axes:                           # each: a list of values
      smc_guidance_node.convergence_steps: [[20, 20, 20], [60, 60, 60]]
      wind_scale: [0.5, 1.0, 2.0]
    zip: [[axis, axis]]             # optional: groups of axes that vary together

An axis is a parameter ``node.param`` of one of the mission's four nodes (``/**.param`` or a
bare ``param`` for the shared section, which then governs every node), or a study switch:
``wind_scale`` (positive factor on the plant's wind bounds and standard deviation),
``wind_model`` or ``controller`` (:mod:`mission_runner.study_cell`). The cells are the grid
of the axes in file order (the last axis varies fastest); the axes of a ``zip`` group take
their i-th values together (equal lengths) and count as one axis of the grid, where its
first axis stands. Every cell is validated with the config's own rules
(:meth:`MissionConfig.from_nodes`) before anything flies: :class:`StudyError` names the axis
and the value.
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import itertools
import json
import math
from pathlib import Path
from typing import Any, Mapping

from mission_runner.batch_loop import KERNELS
from mission_runner.mission_config import NODE_PARAMETERS
from mission_runner.study_cell import CONTROLLERS, Study
from quad_common.params import ConfigError, load_params_file, WILDCARD_NODE
from quad_sim.wind import WIND_MODELS
import yaml

SWITCHES = ('wind_scale', 'wind_model', 'controller')
TOP_KEYS = ('config', 'seeds', 'max_duration', 'kernel', 'axes', 'zip')


class StudyError(ConfigError):
    """A study file is invalid; ``str(err)`` is one line naming the key, axis or value."""


@dataclasses.dataclass(frozen=True)
class Cell:
    """One point of the study: its index, its axis values and what it flies."""

    index: int
    values: dict[str, Any]      # axis name -> value, in axis order
    study: Study

    @property
    def key(self) -> str:
        """Return a name from the cell's values, the same for the same values (chunk files)."""
        text = json.dumps(self.values, sort_keys=True)
        return f'cell{self.index:04d}-{hashlib.sha256(text.encode()).hexdigest()[:10]}'


@dataclasses.dataclass(frozen=True)
class StudyPlan:
    """A validated study: its file, the base config, seeds, axes and cells."""

    path: Path
    text: str                   # the study file as read
    config: Path                # the base parameter file
    config_text: str
    seeds: range
    axes: dict[str, list[Any]]
    zipped: list[list[str]]
    cells: list[Cell]

    @property
    def digest(self) -> str:
        """SHA-256 of the study file and the base config: what ``--resume`` compares."""
        return hashlib.sha256((self.text + '\0' + self.config_text).encode()).hexdigest()

    @property
    def missions(self) -> int:
        """Missions of the whole study (cells x seeds)."""
        return len(self.cells) * len(self.seeds)


def shipped_config_dir() -> Path | None:
    """
    Return the installed ``share/mission_runner/config``.

    None: mission_runner is not installed.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('mission_runner')) / 'config'
    except (ImportError, LookupError):
        return None


def resolve_config(name: str, study_path: Path) -> Path:
    """
    Return the base config named ``name``.

    Relative to the study file, else a config shipped with the package.
    """
    candidate = Path(name).expanduser()
    if not candidate.is_absolute():
        candidate = study_path.parent / candidate
    if candidate.is_file():
        return candidate
    shipped = shipped_config_dir()
    if shipped is not None and (shipped / name).is_file():
        return shipped / name
    raise StudyError(f'{study_path}: config: no parameter file {name!r} (relative to the '
                     'study file, or shipped with mission_runner)')


def read_yaml(path: Path) -> dict[str, Any]:
    """Return the study file's mapping; StudyError (one line) if unreadable or not a mapping."""
    try:
        data = yaml.safe_load(path.read_text(encoding='utf-8'))
    except OSError as err:
        raise StudyError(f'{path}: cannot read the file ({err.strerror or err})') from None
    except (yaml.YAMLError, UnicodeDecodeError, ValueError):
        raise StudyError(f'{path}: malformed YAML') from None
    if not isinstance(data, dict):
        raise StudyError(f'{path}: expected a mapping with config, seeds and axes')
    for key in data:
        if key not in TOP_KEYS:
            near = difflib.get_close_matches(str(key), TOP_KEYS, n=1)
            hint = f' (did you mean {near[0]!r}?)' if near else ''
            raise StudyError(f"{path}: {key}: unknown key{hint}; expected {', '.join(TOP_KEYS)}")
    return data


def parse_seeds(path: Path, seeds: Any) -> range:
    """``seeds: {start, count}`` as a range; StudyError naming the bad field."""
    if not isinstance(seeds, dict) or set(seeds) != {'start', 'count'}:
        raise StudyError(f'{path}: seeds: expected {{start: S, count: N}}, got {seeds!r}')
    start, count = seeds['start'], seeds['count']
    if isinstance(start, bool) or not isinstance(start, int) or start < 0:
        raise StudyError(f'{path}: seeds.start: expected an integer >= 0, got {start!r}')
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise StudyError(f'{path}: seeds.count: expected an integer >= 1, got {count!r}')
    return range(start, start + count)


def split_axis(path: Path, axis: str) -> tuple[str, str]:
    """``node.param`` -> (node, param); bare ``param`` and ``/**.param``: the shared section."""
    node, _, param = axis.rpartition('.')
    node = node or WILDCARD_NODE
    if node == WILDCARD_NODE:
        known = frozenset().union(*NODE_PARAMETERS.values())
    elif node in NODE_PARAMETERS:
        known = NODE_PARAMETERS[node]
    else:
        candidates = list(NODE_PARAMETERS) + [f'{n}.{p}' for n, ps in NODE_PARAMETERS.items()
                                              for p in ps] + list(SWITCHES)
        near = difflib.get_close_matches(axis, candidates, n=1)
        hint = f' (did you mean {near[0]!r}?)' if near else ''
        raise StudyError(f'{path}: axis {axis}: unknown node {node!r}{hint}')
    if param not in known:
        near = difflib.get_close_matches(param, sorted(known) + list(SWITCHES), n=1)
        hint = f' (did you mean {near[0]!r}?)' if near else ''
        raise StudyError(f'{path}: axis {axis}: unknown parameter{hint}')
    return node, param


def override(nodes: Mapping[str, Mapping[str, Any]], node: str, param: str, value: Any
             ) -> dict[str, dict[str, Any]]:
    """
    Return a copy of ``nodes`` with ``node.param = value``.

    A shared parameter: every node's copy removed.
    """
    out = {name: dict(values) for name, values in copy.deepcopy(dict(nodes)).items()}
    if node == WILDCARD_NODE:
        for values in out.values():
            values.pop(param, None)
    out.setdefault(node, {})[param] = value
    return out


def parse_axes(path: Path, data: dict[str, Any]) -> tuple[dict[str, list[Any]], list[list[str]]]:
    """Return the axes and zip groups, each axis a non-empty list; StudyError naming the axis."""
    axes = data.get('axes')
    if not isinstance(axes, dict):
        raise StudyError(f'{path}: axes: expected a mapping of axis -> list of values, '
                         f'got {axes!r}')
    for axis, values in axes.items():
        if not isinstance(values, list) or not values:
            raise StudyError(f'{path}: axis {axis}: expected a non-empty list of values, '
                             f'got {values!r}')
    zipped = data.get('zip', [])
    if not isinstance(zipped, list) or any(not isinstance(g, list) or len(g) < 2
                                           for g in zipped):
        raise StudyError(f'{path}: zip: expected a list of groups of two or more axes, '
                         f'got {zipped!r}')
    seen: set[str] = set()
    for group in zipped:
        for axis in group:
            if axis not in axes:
                raise StudyError(f'{path}: zip: {axis!r} is not an axis')
            if axis in seen:
                raise StudyError(f'{path}: zip: axis {axis} is in two groups')
            seen.add(axis)
        lengths = {len(axes[a]) for a in group}
        if len(lengths) > 1:
            raise StudyError(f"{path}: zip: axes {', '.join(group)} have different numbers of "
                             f"values ({', '.join(str(len(axes[a])) for a in group)})")
    return {str(a): v for a, v in axes.items()}, zipped


def grid(axes: dict[str, list[Any]], zipped: list[list[str]]) -> list[dict[str, Any]]:
    """Every cell's axis values: the grid of the axes, zip groups moving together."""
    dimensions: list[list[str]] = []
    for axis in axes:
        group = next((g for g in zipped if axis in g), [axis])
        if group not in dimensions:
            dimensions.append(group)
    cells = []
    for picks in itertools.product(*(range(len(axes[g[0]])) for g in dimensions)):
        values = {}
        for group, i in zip(dimensions, picks):
            for axis in group:
                values[axis] = axes[axis][i]
        cells.append({axis: values[axis] for axis in axes})
    return cells


def check_switch(path: Path, axis: str, value: Any) -> None:
    """Raise StudyError unless ``value`` is a valid value of the switch ``axis``."""
    if axis == 'wind_scale':
        ok = (not isinstance(value, bool) and isinstance(value, (int, float))
              and math.isfinite(value) and value > 0)
        expected = 'a positive number'
    else:
        choices = WIND_MODELS if axis == 'wind_model' else CONTROLLERS
        ok, expected = value in choices, 'one of ' + ', '.join(choices)
    if not ok:
        raise StudyError(f'{path}: axis {axis}: value {value!r}: expected {expected}')


def make_cell(path: Path, config: Path, base: Mapping[str, Mapping[str, Any]], index: int,
              values: dict[str, Any], max_duration: float | None, kernel: str) -> Cell:
    """
    Return the cell of ``values``, validated as the nodes would (StudyError naming axis, value).

    The overrides are applied together, then checked once (zipped axes may need each other);
    the error names the axes whose parameter the config's rule names, else the whole cell.
    """
    nodes: Mapping[str, Mapping[str, Any]] = base
    switches: dict[str, Any] = {}
    params = {}
    for axis, value in values.items():
        if axis in SWITCHES:
            check_switch(path, axis, value)
            switches[axis] = value
        else:
            params[axis] = split_axis(path, axis)[1]
            nodes = override(nodes, *split_axis(path, axis), value)
    study = Study(config, switches.get('wind_model'), float(switches.get('wind_scale', 1.0)),
                  max_duration, switches.get('controller'), nodes, kernel)
    try:
        study.guidance(study.mission(), 1)
    except ConfigError as err:
        named = [a for a, p in params.items() if f'.{p}:' in str(err) or f'.{p} ' in str(err)]
        what = ', '.join(f'{a} = {values[a]!r}' for a in (named or values))
        reason = str(err).removeprefix(f'{config}: ')
        raise StudyError(f'{path}: axis {what}: {reason}') from None
    return Cell(index, values, study)


def load_study(path: Path) -> StudyPlan:
    """Read, expand and validate the study file ``path`` (StudyError, one line)."""
    data = read_yaml(path)
    if not isinstance(data.get('config'), str):
        raise StudyError(f'{path}: config: expected the name of a parameter file, '
                         f"got {data.get('config')!r}")
    return make_plan(path, path.read_text(encoding='utf-8'),
                     resolve_config(data['config'], path), data)


def make_plan(path: Path, text: str, config: Path, data: Mapping[str, Any]) -> StudyPlan:
    """Expand and validate a study (``data`` as a study file holds it, ``config`` resolved)."""
    base = load_params_file(config)
    Study(config, parameters=base).mission()    # the base config itself (ConfigError)
    seeds = parse_seeds(path, data.get('seeds'))
    max_duration = data.get('max_duration')
    if max_duration is not None and (isinstance(max_duration, bool)
                                     or not isinstance(max_duration, (int, float))
                                     or not math.isfinite(max_duration) or max_duration <= 0):
        raise StudyError(f'{path}: max_duration: expected a positive number of seconds, '
                         f'got {max_duration!r}')
    kernel = data.get('kernel', 'compiled')
    if kernel not in KERNELS:
        raise StudyError(f"{path}: kernel: expected one of {', '.join(KERNELS)}, "
                         f'got {kernel!r}')
    axes, zipped = parse_axes(path, dict(data))
    cells = [make_cell(path, config, base, i, values,
                       None if max_duration is None else float(max_duration), kernel)
             for i, values in enumerate(grid(axes, zipped))]
    return StudyPlan(path, text, config, config.read_text(encoding='utf-8'), seeds, axes,
                     zipped, cells)
