"""InputGate: what a consumer does with NaN, a wrong frame, a non-rotation, a stamp going back."""

import math

import pytest
from quad_common.input_gate import InputGate

MS = 1_000_000  # ns


@pytest.fixture
def gate():
    return InputGate('/quad/pose', 'world', quaternion=True, throttle_s=1.0)


def test_valid_input_passes_unchanged(gate):
    admission = gate.admit(0, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0)
    assert admission.value == [0.0, 0.0, 0.0, 1.0] and admission.warning is None


@pytest.mark.parametrize('frame, values, problem', [
    ('world', [0.0, math.nan, 0.0, 1.0], 'non-finite values [0.0, nan, 0.0, 1.0]'),
    ('world', [0.0, 0.0, math.inf, 1.0], 'non-finite values'),
    ('map', [0.0, 0.0, 0.0, 1.0], "frame_id 'map' (expected 'world')"),
    ('world', [0.0, 0.0, 0.0, 0.0], 'a quaternion of norm 0 (expected 1)'),
    ('world', [0.0, 0.0, 0.0, 1.01], 'a quaternion of norm 1.01 (expected 1)'),
])
def test_bad_content_is_replaced_by_the_last_valid_input(gate, frame, values, problem):
    gate.admit(0, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0)
    admission = gate.admit(10 * MS, frame, values, now_s=0.1)
    assert admission.value == [0.0, 0.0, 0.0, 1.0]
    assert admission.warning.startswith(f'rejected /quad/pose: {problem}')
    assert admission.warning.endswith('stamped 0.010 s: keeping the last valid input')
    assert gate.last_stamp == 10 * MS   # time moved on: a later stamp is still accepted


def test_bad_content_before_any_valid_input_is_dropped(gate):
    admission = gate.admit(0, 'world', [math.nan] * 4, now_s=0.0)
    assert admission.value is None
    assert admission.warning.endswith('dropped (no valid input yet)')
    # A good resend of that stamp is taken: a lockstep consumer is not stuck on it.
    assert gate.admit(0, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0).value == [0.0, 0.0, 0.0, 1.0]


def test_a_stamp_going_backwards_is_dropped_with_a_warning(gate):
    gate.admit(20 * MS, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0)
    admission = gate.admit(10 * MS, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0)
    assert admission.value is None
    assert admission.warning == ('rejected /quad/pose: stamp 0.010 s goes backwards '
                                 '(last 0.020 s): dropped')
    assert gate.last_stamp == 20 * MS


def test_a_negative_stamp_is_dropped(gate):
    assert gate.admit(-1, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0).value is None


def test_a_repeated_stamp_is_dropped_quietly(gate):
    """Check that a restarted publisher resends its history: not an error."""
    gate.admit(0, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0)
    assert gate.admit(0, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0) == gate.admit(
        0, 'world', [math.nan] * 4, now_s=0.0)
    assert gate.admit(0, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0).value is None
    assert gate.rejected == 0


def test_warnings_are_throttled_and_count_what_they_did_not_report(gate):
    gate.admit(0, 'world', [0.0, 0.0, 0.0, 1.0], now_s=0.0)
    warnings = [gate.admit(k * MS, 'world', [math.nan] * 4, now_s=k * 0.25).warning
                for k in range(1, 10)]        # 9 rejections over 2 s of wall time
    reported = [w for w in warnings if w is not None]
    assert [i for i, w in enumerate(warnings) if w is not None] == [0, 4, 8]
    assert '(3 more rejected since the last warning)' in reported[1]
    assert gate.rejected == 9


def test_a_hand_typed_unit_quaternion_passes(gate):
    assert gate.admit(0, 'world', [0.0, 0.0, 0.7071, 0.7071], now_s=0.0).warning is None
