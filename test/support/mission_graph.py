"""
The recorder, the replay, and the paper mission's node graph with several recorders.

:func:`start_recorder` starts the installed ``mcap_recorder``, :func:`replay` runs
``bag_replay``. :class:`MissionGraph` starts what ``scripts/run_mission.sh`` starts (the same
installed executables, the same parameter file, lockstep), but with any number of recorders
(each a node of its own name) and with the processes in the test's hands, so a test can signal
one recorder mid-mission. The simulator's readiness handshake (``wait_for_recorder``) is
remapped to a topic of the test, which says "ready" only once every recorder has said so:
every recorder holds the flight from step 0.
"""

from __future__ import annotations

import os
from pathlib import Path
import signal
from typing import Callable, Mapping

import pytest
from quad_common import topics
from std_msgs.msg import Bool
from support.processes import LoggedProcess, logs
from support.topic_driver import TopicDriver

RECORDER_READY_LINE = 'every topic has a matched publisher'
RECORDERS_READY = '/test/recorders_ready'   # the simulator's ready topic, remapped
GRAPH_NODES = (('waypoint_manager', 'waypoint_manager_node'),
               ('smc_guidance', 'smc_guidance_node'),
               ('smc_guidance', 'attitude_pd_node'))
# Process start and discovery: ~5 s idle; generous for 8 processes starting on 2 busy cores.
START_TIMEOUT_S = 60.0


def start_recorder(ros_executable: Callable[[str, str], Path], env: Mapping[str, str],
                   bag_dir: Path, *params: str, name: str = 'mcap_recorder',
                   wrapper: tuple[str, ...] = ()) -> LoggedProcess:
    """
    Start ``mcap_recorder`` on ``bag_dir`` (``params``: ``name:=value``); wait until it records.

    ``name`` renames the node; ``wrapper`` is a command that runs it (prlimit ...).
    """
    args = [*wrapper, ros_executable('mcap_bag', 'mcap_recorder'), '--ros-args',
            '-r', f'__node:={name}', '-p', f'bag_dir:={bag_dir}',
            *[arg for p in params for arg in ('-p', p)]]
    recorder = LoggedProcess(name, args, env)
    if not recorder.wait_for_line('recording ', timeout=START_TIMEOUT_S):
        recorder.kill()
        pytest.fail(f'the recorder did not start recording\n{logs(recorder)}')
    return recorder


def replay(ros_executable: Callable[[str, str], Path], env: Mapping[str, str], *args: object,
           timeout: float = 30) -> LoggedProcess:
    """Run ``bag_replay`` with ``args`` to its end (killed after ``timeout`` s)."""
    process = LoggedProcess('bag_replay', [ros_executable('mcap_bag', 'bag_replay'), *args], env)
    if process.wait(timeout) is None:
        process.kill()
    return process


class MissionGraph:
    """
    The lockstep paper mission with the recorders ``{node name: bag_dir}``.

    Step 0 once every recorder is ready; ``sim_params`` (``name:=value``) go to the simulator
    last. ``stop()`` ends what still runs as run_mission.sh does.
    """

    def __init__(self, ros_executable: Callable[[str, str], Path], env: Mapping[str, str],
                 config: Path, recorders: Mapping[str, Path], seed: int,
                 sim_params: tuple[str, ...] = ()) -> None:
        self.recorders: dict[str, LoggedProcess] = {}
        self.nodes: dict[str, LoggedProcess] = {}
        common = ['--ros-args', '--params-file', str(config)]
        try:
            for name, bag_dir in recorders.items():
                self.recorders[name] = start_recorder(ros_executable, env, bag_dir, name=name)
            for package, node in GRAPH_NODES:
                self.nodes[node] = LoggedProcess(node, [ros_executable(package, node), *common],
                                                 env)
            waited = ', '.join([node for _, node in GRAPH_NODES] + list(recorders))
            self.sim = LoggedProcess('quad_sim_node', [
                ros_executable('quad_sim', 'quad_sim_node'), *common,
                '-p', f'quad_sim_node:seed:={seed}',
                '-p', f'quad_sim_node:wait_for_nodes:=[{waited}]',
                '-p', 'quad_sim_node:wait_for_recorder:=true',
                '-r', f'{topics.RECORDER_READY}:={RECORDERS_READY}',
                *[arg for p in sim_params for arg in ('-p', f'quad_sim_node:{p}')]], env)
            self.nodes['quad_sim_node'] = self.sim
            self._open_gate(env)
        except BaseException:
            self.stop()
            raise

    def _open_gate(self, env: Mapping[str, str]) -> None:
        """Say ready on the simulator's ready topic once every recorder said it."""
        for recorder in self.recorders.values():
            if not recorder.wait_for_line(RECORDER_READY_LINE, START_TIMEOUT_S):
                pytest.fail(f'{recorder.name} never got ready\n{self.logs()}')
        gate = TopicDriver(env, feeds={RECORDERS_READY: Bool}, collects={},
                           name='recorders_ready')
        try:
            gate.publish(RECORDERS_READY, Bool(data=True))   # kept for a late match
            if not self.sim.wait_for_line('graph ready: step 0', START_TIMEOUT_S):
                pytest.fail(f'the simulator did not start\n{self.logs()}')
        finally:
            gate.close()

    def pause(self) -> None:
        """Freeze the simulator (SIGSTOP): in lockstep the whole graph stops within a step."""
        os.kill(self.sim.proc.pid, signal.SIGSTOP)

    def resume(self) -> None:
        if self.sim.proc.poll() is None:
            os.kill(self.sim.proc.pid, signal.SIGCONT)

    def processes(self) -> list[LoggedProcess]:
        """
        Return the processes: the simulator first, the other nodes, the recorders last.

        That is the order of stop().
        """
        nodes = sorted(self.nodes.values(), key=lambda p: p.name != 'quad_sim_node')
        return [*nodes, *self.recorders.values()]

    def logs(self) -> str:
        return logs(*self.processes())

    def stop(self, timeout: float = 20.0) -> None:
        """SIGINT to what still runs: the simulator, the other nodes, the recorders last."""
        if 'quad_sim_node' in self.nodes:
            self.resume()                     # a paused process cannot act on SIGINT
        for process in self.processes():
            if process.interrupt(timeout) is None:
                process.kill()
