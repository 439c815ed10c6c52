"""
Parameter schemas, ROS 2 parameter-file loading and validation, with no rclpy import.

Every node's parameters are declared once, as a tuple of :class:`ParamSpec`, in its
package's core. The same schema serves three users: the offline runner (which reads the
ROS 2 ``--params-file`` YAML with :func:`load_params_file`), the rclpy nodes (which turn each
spec into a ``ParameterDescriptor``), and the tests. A value that breaks a spec raises
:class:`ConfigError` whose message is one line naming the parameter and what was expected.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import yaml

WILDCARD_NODE = '/**'


class ConfigError(ValueError):
    """A parameter or configuration file is invalid; ``str(err)`` is a one-line message."""


@dataclass(frozen=True)
class ParamSpec:
    """
    One ROS parameter: name, type, default, unit, where its value comes from, and its range.

    ``kind`` is ``float``, ``int``, ``bool`` or ``str``. ``length`` is ``None`` for a scalar,
    a positive int for a list of exactly that many elements, ``-1`` for a list of any
    non-zero length (``length_multiple`` then constrains it) or ``0`` for a list that may be
    empty. ``minimum``/``maximum`` bound every element; ``exclusive_minimum`` makes the lower
    bound strict (``> minimum``). ``choices`` lists the accepted values of a ``str``
    parameter (``None``: any string).
    """

    name: str
    default: Any
    unit: str
    description: str
    source: str = ''
    kind: type = float
    length: int | None = None
    length_multiple: int = 1
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    choices: tuple[str, ...] | None = None

    def expectation(self) -> str:
        """Human description of an accepted value, used in error messages and docs."""
        what = {float: 'number', int: 'integer', bool: 'boolean', str: 'string'}[self.kind]
        if self.choices is not None and self.length is None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        if self.kind in (float, int):
            what = 'finite ' + what
        if self.length is None:
            text = f'a {what}'
        elif self.length == -1:
            text = f'a non-empty list of {what}s'
            if self.length_multiple > 1:
                text += f' whose length is a multiple of {self.length_multiple}'
        elif self.length == 0:
            text = f'a list of {what}s, possibly empty'
        else:
            text = f'a list of {self.length} {what}s'
        bounds = []
        if self.minimum is not None:
            bounds.append(f"{'>' if self.exclusive_minimum else '>='} {self.minimum:g}")
        if self.maximum is not None:
            bounds.append(f'<= {self.maximum:g}')
        if bounds:
            text += (' each ' if self.length is not None else ' ') + ' and '.join(bounds)
        if self.unit:
            text += f' ({self.unit})'
        return text

    def check(self, value: Any, owner: str) -> Any:
        """Return ``value`` coerced to this spec's type, or raise :class:`ConfigError`."""
        label = f'{owner}.{self.name}' if owner else self.name
        if self.length is None:
            return self._check_scalar(value, label, value)
        if isinstance(value, (str, bytes)) or not isinstance(value, Sequence):
            raise ConfigError(f'{label}: expected {self.expectation()}, got {value!r}')
        items = list(value)
        if self.length == -1:
            if not items or len(items) % self.length_multiple:
                raise ConfigError(f'{label}: expected {self.expectation()}, got {value!r}')
        elif self.length and len(items) != self.length:
            raise ConfigError(f'{label}: expected {self.expectation()}, got {value!r}')
        return [self._check_scalar(item, label, value) for item in items]

    def _check_scalar(self, item: Any, label: str, whole: Any) -> Any:
        def fail() -> ConfigError:
            return ConfigError(f'{label}: expected {self.expectation()}, got {whole!r}')

        if self.kind is bool:
            if not isinstance(item, bool):
                raise fail()
            return item
        if self.kind is str:
            if not isinstance(item, str) or (self.choices is not None
                                             and item not in self.choices):
                raise fail()
            return item
        if isinstance(item, bool) or not isinstance(item, (int, float)):
            raise fail()
        try:
            number = float(item)
        except OverflowError:  # an int beyond the float range is no finite number either
            raise fail() from None
        if not math.isfinite(number) or (self.kind is int and not number.is_integer()):
            raise fail()
        if self.minimum is not None and (
                number < self.minimum or (self.exclusive_minimum and number == self.minimum)):
            raise fail()
        if self.maximum is not None and number > self.maximum:
            raise fail()
        if self.kind is int:
            return item if isinstance(item, int) else int(number)  # exact beyond 2^53
        return number


def resolve(specs: Sequence[ParamSpec], values: Mapping[str, Any], owner: str) -> dict[str, Any]:
    """
    Validate ``values`` against ``specs``, filling defaults; return name -> checked value.

    Names in ``values`` that no spec declares are ignored, as a ROS node ignores overrides of
    parameters it does not declare (``use_sim_time`` and the shared ``/**`` entries of the
    other nodes).
    """
    resolved = {}
    for spec in specs:
        raw = values.get(spec.name, spec.default)
        if raw is None:
            raise ConfigError(f'{owner}.{spec.name}: expected {spec.expectation()}, got nothing')
        resolved[spec.name] = spec.check(raw, owner)
    return resolved


def load_params_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """
    Read a ROS 2 parameter file into ``{node_name: {parameter: value}}``.

    Accepts the layout ``ros2 run ... --ros-args --params-file`` takes: top-level keys are
    node names (``name``, ``/name`` or the wildcard ``/**``), each holding a
    ``ros__parameters`` mapping. Raises :class:`ConfigError` naming the file on any problem.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as err:
        raise ConfigError(f'{path}: cannot read the file ({err.strerror or err})') from None
    except UnicodeDecodeError as err:
        raise ConfigError(f'{path}: expected UTF-8 text, got byte '
                          f'{err.object[err.start]:#04x} at offset {err.start}') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, 'problem_mark', None)
        where = f' at line {mark.line + 1}' if mark is not None else ''
        raise ConfigError(f'{path}: malformed YAML{where}') from None
    except RecursionError:
        raise ConfigError(f'{path}: malformed YAML (nested too deeply)') from None
    except (ValueError, TypeError, AttributeError) as err:
        # PyYAML's scalar constructors raise these, not a YAMLError, on some malformed values:
        # ValueError for a date 2001-13-45 or `!!int abc` (its message names the problem),
        # AttributeError for `!!timestamp x`
        reason = (' '.join(str(err).split()) if isinstance(err, ValueError)  # on one line
                  else 'a tagged value it cannot construct')
        raise ConfigError(f'{path}: malformed YAML value ({reason})') from None
    if not isinstance(data, dict) or not data:
        raise ConfigError(f'{path}: expected a mapping of node names to ros__parameters')
    nodes: dict[str, dict[str, Any]] = {}
    for key, section in data.items():
        name = str(key)
        if name != WILDCARD_NODE:
            name = name.lstrip('/')
        if not isinstance(section, dict) or not isinstance(section.get('ros__parameters'), dict):
            raise ConfigError(f'{path}: node {key!r} must hold a ros__parameters mapping')
        nodes[name] = dict(section['ros__parameters'])
    return nodes


def node_values(params_file: Mapping[str, Mapping[str, Any]], node: str) -> dict[str, Any]:
    """Parameters one node receives from a loaded file: the ``/**`` entries, then its own."""
    merged = dict(params_file.get(WILDCARD_NODE, {}))
    merged.update(params_file.get(node, {}))
    return merged


def seconds_to_ns(seconds: float) -> int:
    """Seconds to integer nanoseconds, rounded to the nearest nanosecond."""
    return int(round(seconds * 1e9))


def require_multiple(label: str, period_ns: int, base_label: str, base_ns: int) -> None:
    """Raise :class:`ConfigError` unless ``period_ns`` is a whole multiple of ``base_ns``."""
    if period_ns < base_ns or period_ns % base_ns:
        raise ConfigError(f'{label}: expected a whole multiple of {base_label} '
                          f'({base_ns / 1e9:g} s), got {period_ns / 1e9:g} s')
