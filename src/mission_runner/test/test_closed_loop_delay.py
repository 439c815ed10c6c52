"""ClosedLoop's setpoint latency (setpoint_delay_steps): tick k's setpoints act d steps late."""

from __future__ import annotations

from pathlib import Path

from mission_runner.closed_loop import ClosedLoop
from mission_runner.mission_config import MissionConfig
import numpy as np
import pytest
from quad_common.shared_params import ATTITUDE_RATE

PAPER_MISSION = Path(__file__).resolve().parents[3] / 'config' / 'paper_mission.yaml'
STEPS_PER_TICK = round(0.1 * ATTITUDE_RATE.default)   # T = 0.1 s over the paper config's steps


def fly(delay_steps: int, steps: int) -> dict:
    loop = ClosedLoop(MissionConfig.from_file(PAPER_MISSION, 0), setpoint_delay_steps=delay_steps)
    for _ in range(steps):
        loop.step()
    return loop.history.arrays()


@pytest.mark.parametrize('delay', [1, 3, 10, 14])
def test_tick_thrust_is_applied_from_delay_steps_after_the_tick(delay):
    h = fly(delay, 200)
    applied = h['step_thrust_command']
    assert np.all(applied[:delay] == 0.0)   # nothing arrived yet: no thrust, as in real time
    assert np.all(h['step_torque_command'][:delay] == 0.0)
    for n in range(delay, len(applied)):
        k = (n - delay) // STEPS_PER_TICK   # the newest tick whose setpoints arrived by step n
        assert applied[n] == h['tick_thrust'][k], n


def test_without_delay_every_step_applies_its_own_tick():
    h = fly(0, 200)
    ticks = np.arange(200) // STEPS_PER_TICK
    assert np.array_equal(h['step_thrust_command'], h['tick_thrust'][ticks])
