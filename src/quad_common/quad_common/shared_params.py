"""The parameters several nodes share, declared once (the ``/**`` section of the config)."""

from __future__ import annotations

from quad_common.params import ParamSpec

SAMPLING_TIME = ParamSpec(
    'sampling_time', 0.1, 's', 'guidance sampling time T (eqs. 6-10); ticks are its multiples',
    'Table 2', minimum=0.0, exclusive_minimum=True, maximum=10.0)
ATTITUDE_RATE = ParamSpec(
    'attitude_rate', 500.0, 'Hz',
    'attitude PD and published-state rate, a whole number of physics steps',
    'ours, scripts/inner_loop_study.py (docs/inner_loop.md)',
    minimum=1.0, maximum=1.0e5)
GRAVITY = ParamSpec(
    'gravity', 9.81, 'm/s^2', 'magnitude g of g_G = [0, 0, -g] (eqs. 1, 5)', 'ours',
    minimum=0.0, exclusive_minimum=True, maximum=100.0)
LOCKSTEP = ParamSpec(
    'lockstep', True, '',
    'true: wait for the input stamped with the step being served (deterministic); '
    'false: free-running real-time mode, use the latest input', 'ours', kind=bool)
PEER_TIMEOUT = ParamSpec(
    'peer_timeout', 3.0, 'wall s',
    'how long an awaited input may be missing before the node names the silent peer', 'ours',
    minimum=0.0, exclusive_minimum=True, maximum=3600.0)

RUN_SHAPE = frozenset({SAMPLING_TIME.name, ATTITUDE_RATE.name, LOCKSTEP.name})
"""Shared parameters every node must agree on for the whole run: validated on
``ros2 param set`` but fixed while the node runs (one node alone changing them would break
the lockstep)."""
