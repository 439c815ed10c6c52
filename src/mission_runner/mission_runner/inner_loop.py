"""
``inner_loop``: ``attitude_pd_node`` and ``quad_sim_node`` composed in one process.

The attitude rate's two nodes (the plant and the saturated attitude PD of Section 4.1), run
as one process the way a component container runs composable nodes: each stays a node of its
own name, parameters (``--params-file`` sections and ``-p <node>:<name>:=<value>``), topics
and logs, and they still exchange ``/quad/odometry`` and ``/attitude/wrench_command`` as
messages, which the recorder and any other subscriber get as before. Only the delivery between
the two changes: one DDS participant, one executor, so a state goes from the plant to the PD
(and its wrench back) within the process and the same thread, instead of a handoff between
processes every attitude step. Measured on the development VM, paper mission at 500 Hz in
lockstep (README, Measured figures): about twice the pace of the two nodes as separate
processes. The run ends when the simulator ends it (``run_nodes``), with its exit status.

``scripts/run_mission.sh`` starts this by default, in lockstep and in real time (``--compose
inner-loop``); ``--compose none`` starts the two executables ``quad_sim_node`` and
``attitude_pd_node`` instead (a PD on another machine, or one to stop and start alone), and
``--compose stack`` starts ``flight_stack``.
"""

from __future__ import annotations

import sys

from quad_common.ros_main import run_nodes
from quad_sim.quad_sim_node import QuadSimNode
from smc_guidance.attitude_pd_node import AttitudePdNode

PROG = 'inner_loop'


def main(argv: list[str] | None = None) -> int:
    # The PD first: its subscriptions exist before the simulator looks for them.
    return run_nodes(PROG, [AttitudePdNode, QuadSimNode], argv)


if __name__ == '__main__':
    sys.exit(main())
