"""Parameter-file loading and one-line validation errors."""

import math

import pytest
from quad_common.params import (ConfigError, load_params_file, node_values, ParamSpec,
                                require_multiple, resolve)

SPECS = (ParamSpec('gain', 1.0, 'N', 'a gain', minimum=0.0, exclusive_minimum=True),
         ParamSpec('steps', [1, 2], 'samples', 'steps', kind=int, length=2, minimum=1),
         ParamSpec('flag', False, '', 'a flag', kind=bool))


def test_defaults_fill_missing_and_ignore_undeclared():
    assert resolve(SPECS, {'use_sim_time': True}, 'n') == {'gain': 1.0, 'steps': [1, 2],
                                                           'flag': False}


@pytest.mark.parametrize('values, message', [
    ({'gain': 0.0}, 'n.gain: expected a finite number > 0 (N), got 0.0'),
    ({'gain': math.inf}, 'n.gain: expected a finite number > 0 (N), got inf'),
    ({'gain': True}, 'n.gain: expected a finite number > 0 (N), got True'),
    ({'steps': [1]}, 'n.steps: expected a list of 2 finite integers each >= 1 (samples), got [1]'),
    ({'steps': [1, 0]}, 'n.steps: expected a list of 2 finite integers each >= 1 (samples), '
                        'got [1, 0]'),
    ({'flag': 1}, 'n.flag: expected a boolean, got 1'),
    ({'gain': None}, 'n.gain: expected a finite number > 0 (N), got nothing'),
    ({'gain': math.nan}, 'n.gain: expected a finite number > 0 (N), got nan'),
    ({'gain': 10 ** 400}, f'n.gain: expected a finite number > 0 (N), got {10 ** 400}'),
    ({'steps': [1, math.inf]}, 'n.steps: expected a list of 2 finite integers each >= 1 '
                               '(samples), got [1, inf]'),
    ({'steps': [1, 2, 3]}, 'n.steps: expected a list of 2 finite integers each >= 1 (samples), '
                           'got [1, 2, 3]'),
    ({'steps': 2}, 'n.steps: expected a list of 2 finite integers each >= 1 (samples), got 2'),
])
def test_errors_name_the_parameter(values, message):
    with pytest.raises(ConfigError) as err:
        resolve(SPECS, values, 'n')
    assert str(err.value) == message


def test_integers_given_as_whole_floats_are_accepted():
    assert resolve(SPECS, {'steps': [3.0, 4]}, 'n')['steps'] == [3, 4]


def test_integers_beyond_float_precision_are_kept_exact():
    assert resolve(SPECS, {'steps': [2 ** 60 + 1, 1]}, 'n')['steps'] == [2 ** 60 + 1, 1]


def test_params_file_merges_wildcard_then_node(tmp_path):
    path = tmp_path / 'p.yaml'
    path.write_text('/**:\n  ros__parameters:\n    a: 1\n    b: 2\n'
                    '/node:\n  ros__parameters:\n    b: 3\n')
    nodes = load_params_file(path)
    assert node_values(nodes, 'node') == {'a': 1, 'b': 3}
    assert node_values(nodes, 'other') == {'a': 1, 'b': 2}


@pytest.mark.parametrize('data, fragment', [
    (b'a: [1, 2\n', ': malformed YAML at line 2'),
    (b'', ': expected a mapping of node names to ros__parameters'),
    (b'- 1\n- 2\n', ': expected a mapping of node names to ros__parameters'),
    (b'node:\n  gain: 1\n', ": node 'node' must hold a ros__parameters mapping"),
    (b'node:\n  ros__parameters: [1]\n', ": node 'node' must hold a ros__parameters mapping"),
    (b'\xff\xfenode: 1\n', ': expected UTF-8 text, got byte 0xff at offset 0'),
    (b'\x07', ': malformed YAML'),                                   # not printable
    pytest.param(b'[' * 5000 + b']' * 5000, ': malformed YAML (nested too deeply)',
                 id='deep-nesting'),
    # PyYAML's constructors raise ValueError or AttributeError here, not a YAMLError
    (b'n:\n  ros__parameters:\n    day: 2001-13-45\n',
     ': malformed YAML value (month must be in 1..12)'),
    (b'n:\n  ros__parameters:\n    k: !!int abc\n',
     ": malformed YAML value (invalid literal for int() with base 10: 'abc')"),
    (b'n:\n  ros__parameters:\n    t: !!timestamp x\n',
     ': malformed YAML value (a tagged value it cannot construct)'),
])
def test_bad_files_name_the_file(tmp_path, data, fragment):
    path = tmp_path / 'bad.yaml'
    path.write_bytes(data)
    with pytest.raises(ConfigError) as err:
        load_params_file(path)
    assert str(err.value) == f'{path}{fragment}'


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match='cannot read the file'):
        load_params_file(tmp_path / 'absent.yaml')


def test_require_multiple():
    require_multiple('x', 100, 'base', 10)
    with pytest.raises(ConfigError, match=r'^x: expected a whole multiple of base \(1e-08 s\)'):
        require_multiple('x', 105, 'base', 10)


def test_a_list_that_may_be_empty_takes_none_or_any_number_of_elements():
    names = ParamSpec('names', [], '', 'node names', kind=str, length=0)
    assert names.check([], 'n') == []
    assert names.check(['a', 'b', 'c'], 'n') == ['a', 'b', 'c']
    with pytest.raises(ConfigError) as err:
        names.check('a', 'n')
    assert str(err.value) == "n.names: expected a list of strings, possibly empty, got 'a'"
    with pytest.raises(ConfigError, match=r'^n\.names: expected a list of strings, possibly '):
        names.check([1], 'n')
