"""
Declare a node's parameters from its :class:`ParamSpec` schema and keep them valid.

Every parameter gets a descriptor with its description, unit, source and range, so
``ros2 param describe`` documents it. The node's config is built once from the declared
values (the schema's checks plus the cross-parameter rules of ``build``); a bad value gives
a :class:`ConfigError` with one line naming it. A later ``ros2 param set`` goes through the
same checks: a bad value is refused with the reason and the old value stays in force.
"""

from __future__ import annotations

import math
from typing import Any, Callable, Generic, Mapping, Sequence, TypeVar

from quad_common.params import ConfigError, ParamSpec
from quad_common.shared_params import (
    ATTITUDE_RATE, GRAVITY, LOCKSTEP, PEER_TIMEOUT, SAMPLING_TIME)
from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType, SetParametersResult)
from rclpy.node import Node
from rclpy.parameter import Parameter

Config = TypeVar('Config')

SHARED_NAMES = frozenset(spec.name for spec in (
    SAMPLING_TIME, ATTITUDE_RATE, GRAVITY, LOCKSTEP, PEER_TIMEOUT)) | {'use_sim_time'}
"""Keys of the shared ``/**`` section that reach every node, declared by some of them."""


def undeclared_overrides(node: Node, declared: frozenset[str]) -> list[str]:
    """
    Return the names the node was given (params file, ``-p``) that it does not declare.

    The shared names and rclpy's ``qos_overrides.*`` are left out: every node receives the
    ``/**`` section, whichever of them declares a key. rclpy keeps the overrides in
    ``Node._parameter_overrides`` (no public accessor in Jazzy).
    """
    given = getattr(node, '_parameter_overrides', {})
    return sorted(name for name in given if name not in declared and name not in SHARED_NAMES
                  and not name.startswith('qos_overrides.'))


_TYPES = {(float, False): ParameterType.PARAMETER_DOUBLE,
          (float, True): ParameterType.PARAMETER_DOUBLE_ARRAY,
          (int, False): ParameterType.PARAMETER_INTEGER,
          (int, True): ParameterType.PARAMETER_INTEGER_ARRAY,
          (bool, False): ParameterType.PARAMETER_BOOL,
          (str, False): ParameterType.PARAMETER_STRING,
          (str, True): ParameterType.PARAMETER_STRING_ARRAY}


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """Return the ROS descriptor of ``spec``: description with unit and source, type, range."""
    text = spec.description
    if spec.unit:
        text += f' [{spec.unit}]'
    if spec.source:
        text += f' ({spec.source})'
    desc = ParameterDescriptor(description=text, dynamic_typing=True,
                               additional_constraints=f'expected {spec.expectation()}')
    if spec.length != 0:   # an empty default is a BYTE_ARRAY to rclpy: that type stays open
        desc.type = _TYPES[(spec.kind, spec.length is not None)]
    if spec.length is None and (spec.minimum is not None or spec.maximum is not None):
        low = -math.inf if spec.minimum is None else spec.minimum
        high = math.inf if spec.maximum is None else spec.maximum
        if spec.kind is float:
            desc.floating_point_range = [FloatingPointRange(
                from_value=max(low, -1.0e308), to_value=min(high, 1.0e308), step=0.0)]
        elif spec.kind is int:
            desc.integer_range = [IntegerRange(
                from_value=int(max(low, -2 ** 62)), to_value=int(min(high, 2 ** 62)), step=1)]
    return desc


def _value(spec: ParamSpec, value: Any) -> Any:
    """
    Return a parameter's value for ``spec.check``: an empty YAML list.

    (``[]``) reaches rclpy as a parameter without a value, which is the empty list of a list that
    may be empty.
    """
    return [] if value is None and spec.length == 0 else value


class ParameterBinding(Generic[Config]):
    """
    A node's declared parameters and the validated config built from them.

    ``build(values) -> Config`` validates (raising :class:`ConfigError`); ``on_change`` is
    called with a new config after an accepted ``ros2 param set``; ``fixed`` names the
    parameters that are validated on set but keep their start value.
    """

    def __init__(self, node: Node, specs: Sequence[ParamSpec],
                 build: Callable[[Mapping[str, Any]], Config],
                 on_change: Callable[[Config], None],
                 fixed: frozenset[str] = frozenset()) -> None:
        self._owner = node.get_name()
        self._fixed = fixed
        self._specs = {spec.name: spec for spec in specs}
        self._build = build
        self._on_change = on_change
        self._pending: Config | None = None
        self._candidate: dict[str, Any] = {}
        values = {}
        for spec in specs:
            declared = node.declare_parameter(
                spec.name, spec.default,
                ParameterDescriptor(description=spec.description, dynamic_typing=True))
            values[spec.name] = _value(spec, declared.value)
        self.values = values
        self.config: Config = build(values)
        for spec in specs:
            node.set_descriptor(spec.name, descriptor(spec))
        for name in undeclared_overrides(node, frozenset(self._specs)):
            node.get_logger().error(
                f'{self._owner}.{name}: unknown parameter (given in the params file or on the '
                f'command line, not declared by this node; ignored)')
        node.add_on_set_parameters_callback(self._check)
        node.add_post_set_parameters_callback(self._apply)

    def _check(self, parameters: list[Parameter]) -> SetParametersResult:
        candidate = dict(self.values)
        for parameter in parameters:
            if parameter.name in self._specs:
                candidate[parameter.name] = _value(self._specs[parameter.name], parameter.value)
        if candidate == self.values:
            return SetParametersResult(successful=True)
        try:
            self._pending = self._build(candidate)
        except ConfigError as err:
            return SetParametersResult(successful=False, reason=str(err))
        for name in sorted(self._fixed):
            if candidate.get(name) != self.values.get(name):
                self._pending = None
                return SetParametersResult(successful=False, reason=(
                    f'{self._owner}.{name}: fixed while the node runs (it sets up the run); '
                    f'set it in the params file and restart the node'))
        self._candidate = candidate
        return SetParametersResult(successful=True)

    def _apply(self, parameters: list[Parameter]) -> None:
        if self._pending is None:
            return
        self.values, self.config, self._pending = self._candidate, self._pending, None
        self._on_change(self.config)
