"""
Refuse bad input messages before they reach a core: non-finite values, a wrong frame.

A stamp going backwards. No rclpy import: the nodes feed it what they read from a message.

A consumer keeps its last valid input: a message with a good stamp but bad content (NaN,
inf, wrong ``frame_id``, a quaternion that is no rotation) is served with the last valid
value in its place, so a lockstep loop still gets an input for that stamp; a message stamped
before the last one admitted is dropped (a lockstep consumer then keeps waiting for the
right one). Warnings are throttled: at most one per ``throttle_s`` of wall time per topic,
counting the rejections it did not report.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any

import numpy as np

NS_PER_S = 1e9
QUATERNION_NORM_TOLERANCE = 1e-3
"""|q| - 1 accepted: four-digit quaternions typed by hand pass (|[0, 0, 0.7071, 0.7071]| - 1
= -2e-5) and scale the attitude error by at most 0.1 %; anything else is no rotation."""


@dataclass(frozen=True)
class Admission:
    """What to do with one message: the value to use (None: drop it) and a warning or None."""

    value: Any
    warning: str | None


class InputGate:
    """The checks of one input topic (stamps in integer ns of sim time)."""

    def __init__(self, topic: str, frame_id: str, quaternion: bool = False,
                 throttle_s: float = 1.0) -> None:
        self.topic = topic
        self.frame_id = frame_id
        self.quaternion = quaternion  # values are [x, y, z, w]: a unit norm is required
        self.throttle_s = throttle_s
        self.last_stamp: int | None = None
        self.last_value: Any = None
        self.rejected = 0
        self._unreported = 0
        self._last_warning_at: float | None = None

    def problem(self, frame_id: str, values: np.ndarray) -> str | None:
        """Why a message is not valid input, or None (on floats: this runs for every state)."""
        if frame_id != self.frame_id:
            return f"frame_id '{frame_id}' (expected '{self.frame_id}')"
        flat = np.asarray(values, dtype=float).ravel().tolist()
        if not all(map(math.isfinite, flat)):
            return f'non-finite values {np.asarray(values).tolist()}'
        norm = math.hypot(*flat)
        if self.quaternion and abs(norm - 1.0) > QUATERNION_NORM_TOLERANCE:
            return f'a quaternion of norm {norm:.3g} (expected 1)'
        return None

    def admit(self, stamp_ns: int, frame_id: str, values: Any, now_s: float) -> Admission:
        """
        Check one message stamped ``stamp_ns``; ``now_s`` (wall s) paces the warnings.

        A repeat of the last admitted stamp is dropped without a warning (a restarted
        publisher resending its history); an older stamp is dropped with one.
        """
        if self.last_stamp is not None and stamp_ns == self.last_stamp:
            return Admission(None, None)
        if stamp_ns < 0 or (self.last_stamp is not None and stamp_ns < self.last_stamp):
            last = 'none' if self.last_stamp is None else f'{self.last_stamp / NS_PER_S:.3f} s'
            return Admission(None, self._warn(
                f'stamp {stamp_ns / NS_PER_S:.3f} s goes backwards (last {last}): dropped',
                now_s))
        problem = self.problem(frame_id, np.asarray(values, dtype=float))
        if problem is None:
            self.last_stamp, self.last_value = stamp_ns, values
            return Admission(values, None)
        if self.last_value is None:  # a good resend of this stamp is still welcome
            return Admission(None, self._warn(
                f'{problem} stamped {stamp_ns / NS_PER_S:.3f} s: dropped (no valid input yet)',
                now_s))
        self.last_stamp = stamp_ns
        return Admission(self.last_value, self._warn(
            f'{problem} stamped {stamp_ns / NS_PER_S:.3f} s: keeping the last valid input',
            now_s))

    def _warn(self, text: str, now_s: float) -> str | None:
        self.rejected += 1
        self._unreported += 1
        if self._last_warning_at is not None and now_s - self._last_warning_at < self.throttle_s:
            return None
        suppressed = self._unreported - 1
        self._unreported = 0
        self._last_warning_at = now_s
        more = f' ({suppressed} more rejected since the last warning)' if suppressed else ''
        return f'rejected {self.topic}: {text}{more}'
