"""Subprocesses for the system tests: their output collected as it comes, waited on by line."""

from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import threading
import time
from typing import Mapping, Sequence

from support.waiting import file_text, wait_until

# s for the reader thread to take what is left in the pipe once the process has exited, so
# that ``log`` and ``lines`` read after ``wait`` hold its last lines: the reader is a thread of
# this busy process and can lag behind the exit on a loaded machine. It ends at once at the end
# of the pipe; only a process of its own that keeps the pipe open makes it wait the bound.
READER_DRAIN_S = 30.0


class LoggedProcess:
    """A started process whose stdout and stderr (merged) a thread collects line by line."""

    def __init__(self, name: str, args: Sequence[str], env: Mapping[str, str]) -> None:
        self.name = name
        self.args = [str(a) for a in args]
        self.lines: list[str] = []
        self._changed = threading.Condition()
        self.proc = subprocess.Popen(self.args, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, env=dict(env))
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            with self._changed:
                self.lines.append(line.rstrip('\n'))
                self._changed.notify_all()
        with self._changed:
            self._changed.notify_all()

    @property
    def log(self) -> str:
        with self._changed:
            return '\n'.join(self.lines)

    def wait_for_line(self, text: str, timeout: float) -> bool:
        """Wait until a line containing ``text`` was printed (False on timeout or exit)."""
        deadline = time.monotonic() + timeout
        with self._changed:
            while True:
                if any(text in line for line in self.lines):
                    return True
                left = deadline - time.monotonic()
                if left <= 0 or (self.proc.poll() is not None and not self._reader.is_alive()):
                    return False
                self._changed.wait(min(left, 0.1))

    def wait(self, timeout: float) -> int | None:
        """
        Return the exit status, or None if still running after ``timeout`` s.

        Once it exited, its output has been read to the end (``READER_DRAIN_S``).
        """
        try:
            status = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            return None
        self._reader.join(timeout=READER_DRAIN_S)
        return status

    def interrupt(self, timeout: float, sig: int = signal.SIGINT) -> int | None:
        """Send ``sig`` (SIGINT: Ctrl-C) to this process and wait for it to exit."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        return self.wait(timeout)

    def kill(self) -> None:
        """
        SIGKILL this process and every process it started.

        (``ros2 run`` does not pass SIGKILL on to its node, which would be left running).
        """
        if self.proc.poll() is None:
            for pid in [*descendants(self.proc.pid), self.proc.pid]:
                try:
                    os.kill(pid, signal.SIGKILL)
                except OSError:   # gone meanwhile
                    pass
            self.wait(5)

    def wait_until_idle(self, quiet: float, timeout: float) -> bool:
        """
        Wait until the process used no CPU for ``quiet`` s.

        (it took all it was sent and is waiting); False after ``timeout`` s.
        """
        deadline = time.monotonic() + timeout
        last, since = self.cpu_seconds(), time.monotonic()
        while time.monotonic() < deadline:
            time.sleep(quiet / 10)
            now = self.cpu_seconds()
            if now != last:
                last, since = now, time.monotonic()
            elif time.monotonic() - since >= quiet:
                return True
        return False

    def cpu_seconds(self) -> float:
        """User + system CPU time the process has used so far (Linux /proc)."""
        with open(f'/proc/{self.proc.pid}/stat', encoding='ascii') as stat:
            fields = stat.read().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf('SC_CLK_TCK')


def wait_for_file_text(path: Path, text: str, timeout: float) -> bool:
    """Wait until the file ``path`` (a node's log) holds ``text``; False after ``timeout`` s."""
    return text in wait_until(lambda: file_text(path), lambda got: text in got, timeout)


def descendants(pid: int) -> list[int]:
    """Return the children of ``pid``, their children, ... (Linux /proc), deepest last."""
    found: list[int] = []
    kids: list[int] = []
    try:
        for task in os.listdir(f'/proc/{pid}/task'):   # a child belongs to the thread forking it
            with open(f'/proc/{pid}/task/{task}/children', encoding='ascii') as children:
                kids += [int(k) for k in children.read().split()]
    except OSError:   # gone meanwhile
        pass
    for kid in kids:
        found += [kid, *descendants(kid)]
    return found


def environment_values(variable: str) -> dict[int, str]:
    """
    Map pid to the value of ``variable`` for each live process whose environment sets it.

    Processes of this user; a zombie's environment reads empty. A process's environment is that
    of its start: what it set in itself later is not there.
    """
    found = {}
    wanted = f'{variable}='.encode()
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/environ', 'rb') as environ:
                items = environ.read().split(b'\0')
        except OSError:   # another user's process, or gone meanwhile
            continue
        for item in items:
            if item.startswith(wanted):
                found[int(entry)] = item[len(wanted):].decode(errors='replace')
    return found


def logs(*processes: LoggedProcess) -> str:
    """Every process's command line, exit status and output, for a failing test's message."""
    parts = []
    for p in processes:
        parts.append(f"--- {p.name} (exit {p.proc.poll()}): {' '.join(p.args)}\n{p.log}")
    return '\n'.join(parts)
