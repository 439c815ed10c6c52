"""
Fuzz tests of the parameter validation: nonsense is refused with one line, valid input never.

Random config files (text, bytes, edited copies of the paper config, random structures) go
through ``load_params_file``, every node's builders and ``MissionConfig.from_file`` (what
``offline_runner --check`` runs); random values of every type go to every parameter of every
node: the only exception allowed is :class:`ConfigError`, and its message is one line. Values
drawn from a parameter's own spec (kind, length, range, choices) pass that spec's check, and
whole configs valid by construction pass every builder.

Bounded and deterministic: ``derandomize=True`` (the same examples on every run), no example
database, at most 200 examples a test (30 for each parameter's own) and no deadline (a
loaded 2-core machine).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from typing import Any, Callable

from hypothesis import assume, given, settings, strategies as st
from mission_runner.mission_config import (ATTITUDE_NODE, GUIDANCE_NODE, MissionConfig, PLANT_NODE,
                                           WAYPOINT_NODE)
import pytest
from quad_common.params import ConfigError, load_params_file, node_values, ParamSpec
from quad_common.shared_params import (
    ATTITUDE_RATE, GRAVITY, LOCKSTEP, PEER_TIMEOUT, SAMPLING_TIME)
from quad_sim.measurement_params import MeasurementConfig
from quad_sim.plant_params import MAX_PHYSICS_RATE, MIN_PHYSICS_RATE, PlantConfig, RPM_TO_RAD_PER_S
from quad_sim.sim_run_params import SIM_NODE_PARAMS, SimRunConfig
from smc_guidance.attitude_pd import ATTITUDE_NODE_PARAMS, AttitudeNodeConfig
from smc_guidance.guidance_factory import GUIDANCE_NODE_PARAMS, GuidanceSetup
from waypoint_manager.waypoint_sequence import WAYPOINT_PARAMS, WaypointConfig
import yaml

FUZZ = settings(max_examples=200, deadline=None, derandomize=True, database=None)
WILDCARD = '/**'

NODES: dict[str, tuple[tuple[ParamSpec, ...], tuple[Callable[..., Any], ...]]] = {
    PLANT_NODE: (SIM_NODE_PARAMS, (PlantConfig.from_params, MeasurementConfig.from_params,
                                   SimRunConfig.from_params)),
    WAYPOINT_NODE: (WAYPOINT_PARAMS, (WaypointConfig.from_params,)),
    GUIDANCE_NODE: (GUIDANCE_NODE_PARAMS, (GuidanceSetup.from_params,)),
    ATTITUDE_NODE: (ATTITUDE_NODE_PARAMS, (AttitudeNodeConfig.from_params,)),
}
"""Each node: its parameter schema and the builders its node validates the values with."""

SHARED = {spec.name: spec for spec in (SAMPLING_TIME, ATTITUDE_RATE, GRAVITY, LOCKSTEP,
                                       PEER_TIMEOUT)}
"""The parameters of the config's ``/**`` section, one value for every node."""

# --- Strategies ----------------------------------------------------------------------------

numbers = (st.floats() | st.integers()
           | st.integers(min_value=-(10 ** 400), max_value=10 ** 400))  # beyond the floats
scalars = st.none() | st.booleans() | numbers | st.text(max_size=8)
any_values = st.recursive(
    scalars | st.lists(numbers, max_size=16),
    lambda inner: st.lists(inner, max_size=5) | st.dictionaries(st.text(max_size=4), inner,
                                                                max_size=3),
    max_leaves=12)
"""Values of every type a YAML file or ``ros2 param set`` can carry: floats with nan, inf
and extremes, ints past the float range, bools, strings, None, mixed and nested lists, maps."""


def edge_floats(low: float | None, high: float | None, strict: bool) -> list[float]:
    """
    Return the ends of the range, the largest floats.

    (where conversions overflow) and their neighbours, as far as they lie inside the range.
    """
    ends = [x for x in (low, high, sys.float_info.max, 1e300) if x is not None]
    ends += [-x for x in ends]
    near = ends + [math.nextafter(x, side) for x in ends for side in (-math.inf, math.inf)]

    def inside(x: float) -> bool:
        return (math.isfinite(x) and (low is None or x > low or (x == low and not strict))
                and (high is None or x <= high))
    return sorted({x for x in near if inside(x)})


def valid_elements(spec: ParamSpec) -> st.SearchStrategy:
    """One element that ``spec`` accepts: of its kind, inside its range, one of its choices."""
    if spec.kind is bool:
        return st.booleans()
    if spec.kind is str:
        return st.text(max_size=12) if spec.choices is None else st.sampled_from(spec.choices)
    low, strict = spec.minimum, spec.exclusive_minimum
    high = None if spec.maximum is None or math.isinf(spec.maximum) else spec.maximum
    int_low = None if low is None else math.floor(low) + 1 if strict else math.ceil(low)
    int_high = None if high is None else math.floor(high)
    integers = st.integers(int_low, int_high)
    if spec.kind is int:  # whole floats count as integers (YAML `60.0`)
        whole_high = 2 ** 53 if int_high is None else min(int_high, 2 ** 53)
        return integers | st.integers(int_low, whole_high).map(float)
    floats = st.floats(low, high, exclude_min=strict and low is not None,
                       allow_nan=False, allow_infinity=False)
    floats |= st.sampled_from(edge_floats(low, high, strict))
    if int_low is not None and int_high is not None and int_low > int_high:
        return floats  # no integer in the range
    return floats | integers  # ints count as numbers (YAML `1`)


def valid_values(spec: ParamSpec) -> st.SearchStrategy:
    """
    Values ``spec`` accepts, from its own fields: kind, length, length_multiple, minimum, maximum.

    Exclusive_minimum, choices.
    """
    element = valid_elements(spec)
    if spec.length is None:
        return element
    if spec.length == -1:
        return st.integers(1, 8).flatmap(lambda n: st.lists(
            element, min_size=n * spec.length_multiple, max_size=n * spec.length_multiple))
    if spec.length == 0:
        return st.lists(element, max_size=8)
    return st.lists(element, min_size=spec.length, max_size=spec.length)


def narrowed(spec: ParamSpec, **fields: Any) -> ParamSpec:
    """``spec`` with a narrower range, for a cross-parameter rule; only ever narrower."""
    if spec.minimum is not None and fields.get('minimum', math.inf) < spec.minimum:
        fields['minimum'] = spec.minimum
    if spec.maximum is not None and fields.get('maximum', -math.inf) > spec.maximum:
        fields['maximum'] = spec.maximum
    return dataclasses.replace(spec, **fields)


def spec_of(node: str, name: str) -> ParamSpec:
    """Return the spec of parameter ``name`` of ``node``."""
    return next(spec for spec in NODES[node][0] if spec.name == name)


@st.composite
def timing(draw) -> dict[str, int]:
    """
    Integer-ns steps meeting the plant's timing rules.

    The attitude step a whole number of physics steps; the observation, clock and wind periods
    whole numbers of attitude steps; T a whole number of observation periods (the loops run on one
    integer clock), each inside its parameter's range.
    """
    physics_ns = 1000 * draw(st.integers(round(1e6 / MAX_PHYSICS_RATE),
                                         round(1e6 / MIN_PHYSICS_RATE)))
    attitude_ns = physics_ns * draw(st.integers(
        -(-round(1e9 / ATTITUDE_RATE.maximum) // physics_ns),
        round(1e9 / ATTITUDE_RATE.minimum) // physics_ns))
    observation_ns = attitude_ns * draw(st.integers(1, round(SAMPLING_TIME.maximum * 1e9)
                                                    // attitude_ns))
    sampling_ns = observation_ns * draw(st.integers(1, round(SAMPLING_TIME.maximum * 1e9)
                                                    // observation_ns))
    clock_ns = attitude_ns * draw(st.integers(1, round(
        1e9 / spec_of(PLANT_NODE, 'clock_rate').minimum) // attitude_ns))
    wind_ns = attitude_ns * draw(st.integers(1, round(
        spec_of(PLANT_NODE, 'wind_period').maximum * 1e9) // attitude_ns))
    return {'physics': physics_ns, 'attitude': attitude_ns, 'sampling': sampling_ns,
            'wind': wind_ns, 'observation': observation_ns, 'clock': clock_ns}


PARAMETERS = [(node, spec) for node, (specs, _) in NODES.items() for spec in specs]
VALID = {(node, spec.name): valid_values(spec) for node, spec in PARAMETERS}
"""Each parameter's valid values, from its own spec (built once)."""


@st.composite
def valid_configs(draw) -> dict[str, dict[str, Any]]:
    """
    Return a whole config, ``{node: parameters}`` with ``/**`` holding the shared ones.

    Valid by construction: each value from its own spec, and every cross-parameter rule met by how
    the values are drawn (each rule is physical or a timing one, named where it is met).
    """
    steps = draw(timing())
    shared = {'sampling_time': steps['sampling'] / 1e9, 'attitude_rate': 1e9 / steps['attitude'],
              'gravity': draw(VALID[PLANT_NODE, GRAVITY.name]), 'lockstep': draw(st.booleans()),
              'peer_timeout': draw(VALID[PLANT_NODE, PEER_TIMEOUT.name])}
    period = shared['sampling_time']
    narrower = {
        # a missing node is named (after peer_timeout) before the run gives up on it
        (PLANT_NODE, 'peer_grace_period'): {'minimum': shared['peer_timeout'],
                                            'exclusive_minimum': False},
        # setpoints come once a tick: the PD's failsafe waits longer than T
        (ATTITUDE_NODE, 'setpoint_timeout'): {'minimum': period, 'exclusive_minimum': True},
        # the PID's velocity loop is unstable for gains >= 2/T (with room for rounding)
        (GUIDANCE_NODE, 'pid_xy_vel_p'): {'maximum': 1.99 / period},
        (GUIDANCE_NODE, 'pid_z_vel_p'): {'maximum': 1.99 / period},
        # the RK4 motor lag needs tau >= the physics step (tau = 0, no lag, is left out here)
        (PLANT_NODE, 'motor_time_constant'): {'minimum': steps['physics'] / 1e9,
                                              'exclusive_minimum': False},
    }
    strategies = {**VALID, **{key: valid_values(narrowed(spec_of(*key), **fields))
                              for key, fields in narrower.items()}}
    # the simulator waits for nodes by name: ROS node names (rcl's rules)
    strategies[PLANT_NODE, 'wait_for_nodes'] = st.lists(
        st.from_regex(r'[A-Za-z_][A-Za-z0-9_]{0,11}', fullmatch=True), min_size=1, max_size=4)
    derived = {(PLANT_NODE, 'physics_rate'), (PLANT_NODE, 'wind_period'), (PLANT_NODE, 'mass'),
               (PLANT_NODE, 'observation_rate'), (PLANT_NODE, 'clock_rate')}
    config = {WILDCARD: shared}
    for node, (specs, _) in NODES.items():
        config[node] = {spec.name: draw(strategies[node, spec.name], label=f'{node}.{spec.name}')
                        for spec in specs
                        if spec.name not in SHARED and (node, spec.name) not in derived}
    plant, guidance = config[PLANT_NODE], config[GUIDANCE_NODE]
    # the loops run on one integer-ns clock (timing())
    plant['physics_rate'] = 1e9 / steps['physics']
    plant['wind_period'] = steps['wind'] / 1e9
    plant['observation_rate'] = 1e9 / steps['observation']
    plant['clock_rate'] = 1e9 / steps['clock']
    # the wind is zero-mean: F^d_min <= 0 <= F^d_max per axis; the start is above the ground
    plant['wind_force_min'] = [-abs(f) for f in plant['wind_force_min']]
    plant['wind_force_max'] = [abs(f) for f in plant['wind_force_max']]
    plant['initial_position'][2] = abs(plant['initial_position'][2])
    # the rotors can lift the vehicle: m g < 4 k_f omega_max^2, with m g finite
    omega = plant['max_rotor_speed'] * RPM_TO_RAD_PER_S
    lift = 4.0 * plant['thrust_coefficient'] * omega * omega
    assume(lift > 1e-300)  # a subnormal lift leaves no mass to draw
    max_mass = 0.99 * min(lift, sys.float_info.max) / shared['gravity']
    plant['mass'] = draw(valid_values(narrowed(spec_of(PLANT_NODE, 'mass'), maximum=max_mass)))
    # bounds come as (min, max) pairs: each min <= its max, thrust_max = 0 being no bound
    pairs = zip(guidance['disturbance_force_min'], guidance['disturbance_force_max'])
    guidance['disturbance_force_min'], guidance['disturbance_force_max'] = (
        [list(axis) for axis in zip(*map(sorted, pairs))])
    if guidance['thrust_max'] > 0.0:
        guidance['thrust_min'], guidance['thrust_max'] = sorted(
            (guidance['thrust_min'], guidance['thrust_max']))
    # a mission has no two consecutive equal waypoints
    flat = config[WAYPOINT_NODE]['waypoints']
    points = [flat[i:i + 3] for i in range(0, len(flat), 3)]
    config[WAYPOINT_NODE]['waypoints'] = [
        c for j, p in enumerate(points) if j == 0 or p != points[j - 1] for c in p]
    return config


def params_file(config: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """``{node: parameters}`` in the ROS 2 parameter-file layout."""
    return {node: {'ros__parameters': params} for node, params in config.items()}


YAML_TOKENS = ('2001-13-45', '0000-01-01', '!!int x', '!!float x', '!!timestamp x',
               '!!binary @', '!!python/name:os.system', '!!set {a}', '&a [*a]', '*nowhere',
               '? [1]\n: 2', '<<: 1', '[' * 1200, '{a: ' * 1200, '.nan', '-.inf', '1e400',
               '9' * 400, '0x_', '\t', '\x00', '\ufeff', '"\\x', ': :', '- - -', '%YAML 9.9')
"""Pieces of YAML that its parser or constructors find hard (a fuzzing dictionary, as AFL's)."""


@st.composite
def edited_text(draw, text: str) -> str:
    """
    ``text`` with the last word of one line, or a random slice of up to 40 characters.

    Replaced by random text or one of YAML_TOKENS.
    """
    new = draw(st.text(max_size=20) | st.sampled_from(YAML_TOKENS))
    if draw(st.booleans()):
        lines = text.splitlines(keepends=True)
        i = draw(st.integers(0, len(lines) - 1))
        lines[i] = lines[i].rpartition(' ')[0] + ' ' + new + '\n'
        return ''.join(lines)
    start = draw(st.integers(0, len(text)))
    end = draw(st.integers(start, min(len(text), start + 40)))
    return text[:start] + new + text[end:]


# --- Judging ----------------------------------------------------------------------------------

def judged(call: Callable[..., Any], *args: Any) -> str | None:
    """
    None when ``call(*args)`` accepts, else its :class:`ConfigError`'s message.

    Checked to be one line; any other exception propagates and fails the test.
    """
    try:
        call(*args)
    except ConfigError as err:
        message = str(err)
        assert len(message.splitlines()) == 1, repr(message)
        return message
    return None


def node_verdicts(node: str, values: dict[str, Any]) -> list[str | None]:
    """Return what each builder of ``node`` says of ``values`` (None: accepted)."""
    return [judged(build, values, node) for build in NODES[node][1]]


def judge_file(path) -> None:
    """
    Put ``path`` through the loader and, if it loads.

    Every node's builders and the whole-mission check (:func:`judged` fails the test on anything
    but a one-line refusal).
    """
    if judged(load_params_file, path) is None:
        nodes = load_params_file(path)
        for node in NODES:
            node_verdicts(node, node_values(nodes, node))
        judged(MissionConfig.from_file, path)


@pytest.fixture(scope='module')
def config_path(tmp_path_factory):
    """One file the examples of a test overwrite in turn."""
    return tmp_path_factory.mktemp('config_fuzz') / 'config.yaml'


# --- (a) Random files --------------------------------------------------------------------------

@FUZZ
@given(data=st.data())
def test_random_files_are_refused_in_one_line_or_accepted(config_path, paper_sections, data):
    text = yaml.safe_dump(paper_sections)
    content = data.draw(st.binary(max_size=200) | st.text(max_size=200).map(str.encode)
                        | edited_text(text).map(str.encode))
    config_path.write_bytes(content)
    judge_file(config_path)


@FUZZ
@given(data=st.data())
def test_random_structures_are_refused_in_one_line_or_accepted(config_path, paper_sections,
                                                               data):
    node_names = st.sampled_from([WILDCARD, *NODES, *(f'/{node}' for node in NODES)])
    if data.draw(st.booleans(), label='from the paper config'):
        structure = {node: dict(section) for node, section in paper_sections.items()}
        changed = data.draw(st.lists(node_names, max_size=3, unique=True), label='nodes changed')
        for node in changed:
            params = dict(structure.get(node, {}).get('ros__parameters', {}))
            specs = SHARED.values() if node == WILDCARD else NODES[node.lstrip('/')][0]
            names = st.sampled_from([spec.name for spec in specs]) | st.text(max_size=6)
            params.update(data.draw(st.dictionaries(names, any_values, max_size=4)))
            structure[node] = data.draw(st.just({'ros__parameters': params}) | any_values)
    else:
        structure = data.draw(any_values | st.dictionaries(node_names | st.text(max_size=6),
                                                           any_values, max_size=4))
    config_path.write_text(yaml.safe_dump(structure))
    judge_file(config_path)


# --- (b) Random values for every parameter -----------------------------------------------------

@pytest.mark.parametrize('node, spec', PARAMETERS,
                         ids=[f'{node}.{spec.name}' for node, spec in PARAMETERS])
@settings(FUZZ, max_examples=30)
@given(data=st.data())
def test_any_value_of_each_parameter_is_refused_in_one_line_or_accepted(
        paper_sections, node, spec, data):
    # on the paper config, so that a value inside its own range (which passes the check)
    # reaches the rules between parameters; up to two others changed within their ranges
    values = node_values({name: section['ros__parameters']
                          for name, section in paper_sections.items()}, node)
    for other in data.draw(st.lists(st.sampled_from(NODES[node][0]), max_size=2), label='others'):
        values[other.name] = data.draw(VALID[node, other.name], label=other.name)
    values[spec.name] = data.draw(any_values | VALID[node, spec.name], label=spec.name)
    judged(spec.check, values[spec.name], node)
    node_verdicts(node, values)


# --- (c) Valid values are accepted -------------------------------------------------------------

@pytest.mark.parametrize('node', NODES)
@FUZZ
@given(data=st.data())
def test_values_from_a_parameters_own_spec_pass_its_check(node, data):
    for spec in NODES[node][0]:
        value = data.draw(VALID[node, spec.name], label=spec.name)
        if spec.kind is float:  # returned as floats: an int past 2^53 rounds
            value = float(value) if spec.length is None else [float(v) for v in value]
        assert spec.check(value, node) == value


@settings(FUZZ, max_examples=150)
@given(config=valid_configs())
def test_configs_valid_by_construction_pass_every_builder(config_path, config):
    config_path.write_text(yaml.safe_dump(params_file(config)))
    nodes = load_params_file(config_path)
    for node in NODES:
        values = node_values(nodes, node)
        assert values == {**config[WILDCARD], **config[node]}  # the YAML changes nothing
        assert node_verdicts(node, values) == [None] * len(NODES[node][1])
    assert judged(MissionConfig.from_file, config_path) is None
