#!/usr/bin/env python3
"""
Microbenchmarks of the cores on the paper mission's numbers (a benchmark, not a test).

    python scripts/benchmark_cores.py [--repeats N]

Times, per call (median of N repeats of a timed loop, after a warm-up): the single-vehicle
physics step (``FastQuadrotor.advance`` over one physics step; and, for comparison, the
batched numpy ``physics_step`` on one state), one guidance update (``SmcGuidance.update``
at a tick of the paper mission), the attitude PD of one state, and the inner loop's message
codec (``/quad/odometry`` written, read). Prints a README-ready table with the machine.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import statistics
import sys
import time
from typing import Callable

from mission_runner.mission_config import MissionConfig
from nav_msgs.msg import Odometry
import numpy as np
from quad_common.ros_conversions import odometry_bytes, read_flat
from quad_common.run_output import describe_machine
from quad_sim.fast_plant import FastQuadrotor
from quad_sim.quadrotor import DynamicsConstants, initial_state, physics_step
from smc_guidance.attitude_pd import AttitudePD
from smc_guidance.guidance_law import SmcGuidance

ROOT = Path(__file__).resolve().parent.parent
CONFIG = ROOT / 'config/paper_mission.yaml'


def per_call_us(call: Callable[[], object], loops: int, repeats: int) -> float:
    """Median over ``repeats`` of the mean time of ``loops`` calls, in microseconds."""
    for _ in range(loops // 10 + 1):
        call()
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        for _ in range(loops):
            call()
        times.append((time.perf_counter() - started) / loops * 1e6)
    return statistics.median(times)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--repeats', type=int, default=7, help='timed loops (default 7)')
    args = parser.parse_args()
    if args.repeats < 1:
        parser.error('--repeats: expected an integer >= 1')
    mission = MissionConfig.from_file(CONFIG)
    plant = mission.plant
    hover = plant.mass * plant.gravity
    quad = FastQuadrotor(plant)
    torque, wind = np.array([0.001, -0.002, 0.0005]), np.array([0.05, -0.02, 0.01])
    quad.advance(1.2 * hover, torque, wind, 500_000_000)   # airborne, tilted

    def plant_step() -> None:
        quad.advance(hover, torque, wind, plant.physics_step_ns)

    constants = DynamicsConstants.from_config(plant)
    state = initial_state(plant)
    state[2] = 1.0
    command = np.full(4, 280.0)

    def numpy_step() -> None:
        physics_step(state, command, wind, constants, plant.physics_step_ns * 1e-9)

    guidance = SmcGuidance(mission.guidance)
    waypoint = mission.waypoints.waypoints[1]
    position, velocity = np.array([1.2, 0.1, 3.0]), np.array([0.5, 0.01, -0.02])
    guidance.update(0, position, velocity, waypoint)
    k = [1]

    def guidance_update() -> None:
        guidance.update(k[0], position, velocity, waypoint)
        k[0] += 1

    pd = AttitudePD(mission.attitude)
    attitude = quad.quaternion
    rates, setpoint = quad.body_rates, np.array([0.01, -0.02, 0.0, 0.9997499])
    setpoint /= np.linalg.norm(setpoint)
    data = odometry_bytes(10, quad.position.tolist(), attitude.tolist(), quad.body_velocity,
                          rates.tolist())
    rows = [
        ('plant physics step, compiled (FastQuadrotor.advance, one 1 ms step)',
         per_call_us(plant_step, 5000, args.repeats)),
        ('plant physics step, numpy (physics_step on one state, the batch code)',
         per_call_us(numpy_step, 500, args.repeats)),
        ('guidance update (SmcGuidance.update, one tick)',
         per_call_us(guidance_update, 500, args.repeats)),
        ('attitude PD, one state (AttitudePD.torque)',
         per_call_us(lambda: pd.torque(attitude, rates, setpoint), 5000, args.repeats)),
        ('/quad/odometry written (odometry_bytes)',
         per_call_us(lambda: odometry_bytes(10, quad.position.tolist(), attitude.tolist(),
                                            quad.body_velocity, rates.tolist()),
                     5000, args.repeats)),
        ('/quad/odometry read (read_flat)',
         per_call_us(lambda: read_flat(data, Odometry), 5000, args.repeats)),
    ]
    machine = describe_machine()
    print(f'README table (median of {args.repeats} timed loops; {machine}):\n')
    print('| core | us per call |')
    print('|---|---|')
    for name, us in rows:
        print(f'| {name} | {us:.1f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
