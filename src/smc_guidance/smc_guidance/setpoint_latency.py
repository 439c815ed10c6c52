"""
How late the guidance's setpoints reach the attitude loop in real-time mode (sim time).

The law of eq. 23 is deadbeat: u_k is computed from x_k to bring s to s_bar_{k+1} in one
step, as if applied at t_k. In lockstep it is (the PD waits for the setpoints stamped t_k).
In real-time mode the PD applies setpoint k first to some later state t_k + L: L is the
latency this module measures, in sim time and whole attitude steps, since the PD acts only at
states (the floor is one step: the PD serves state t_k before the setpoints computed from it
arrive). Offline (``scripts/latency_margin.py``, seeds 0-9) the paper mission completes with a
steady L of up to 50 ms and fails at 60 ms; the PD warns above ``setpoint_latency_warning``.
"""

from __future__ import annotations

import numpy as np


class SetpointLatency:
    """Latencies (ns of sim time) of the setpoints the PD took: count, median, p99, max."""

    def __init__(self, warning_ns: int) -> None:
        self.warning_ns = int(warning_ns)
        self.latencies: list[int] = []
        self.late = 0   # how many exceeded warning_ns

    def add(self, setpoint_stamp_ns: int, first_state_ns: int) -> int | None:
        """
        Record setpoint ``setpoint_stamp_ns`` first applied at state ``first_state_ns``.

        Returns the latency (ns) when it exceeds the warning level, else None.
        """
        latency = int(first_state_ns) - int(setpoint_stamp_ns)
        self.latencies.append(latency)
        if latency > self.warning_ns:
            self.late += 1
            return latency
        return None

    def summary(self) -> str | None:
        """One line for the log (ms of sim time), or None before any setpoint."""
        if not self.latencies:
            return None
        ms = np.array(self.latencies) / 1e6
        return (f'setpoint latency over {len(ms)} setpoints: median {np.median(ms):.0f} ms, '
                f'p99 {np.percentile(ms, 99):.0f} ms, max {ms.max():.0f} ms of sim time; '
                f'{self.late} above {self.warning_ns / 1e6:g} ms')
