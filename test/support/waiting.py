"""
Wait on the thing a test reads: poll a reading until it shows what the test expects.

A test that waited for one event (matched endpoints, a log line, a process exit) and then reads
another thing once (the graph's node names, a file, the next log line) races: on a loaded
machine that other thing can lag behind. :func:`wait_until` polls the reading itself, with a
timeout that bounds the event, and hands back the last value read, so the test's assertion
shows what was there when the time ran out.
"""

from __future__ import annotations

import time
from typing import Callable, TypeVar

Value = TypeVar('Value')
POLL_S = 0.05   # s between readings: cheap reads (the graph cache, a small file, a list)


def wait_until(read: Callable[[], Value], done: Callable[[Value], bool],
               timeout: float) -> Value:
    """Return ``read()`` once ``done`` holds for it, or its last value after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while True:
        value = read()
        if done(value) or time.monotonic() >= deadline:
            return value
        time.sleep(POLL_S)


def file_text(path) -> str:
    """Return the text of ``path`` ('' while it does not exist yet)."""
    try:
        return path.read_text(errors='replace')
    except FileNotFoundError:
        return ''
