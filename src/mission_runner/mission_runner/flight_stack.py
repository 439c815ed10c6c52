"""
``flight_stack``: the waypoint manager, the guidance.

The attitude PD and the simulator in one process.

Every node of the loop but the recorder, composed the way ``inner_loop`` composes the
attitude rate's two (``quad_common.ros_main.run_nodes``): each stays a node of its own name,
parameters, topics and log lines, and they exchange the topics of the contract as before; a
message from one to another is handed over within the process and its callback runs in the
same thread. What that buys is real-time latency: a tick's chain (state, active waypoint,
setpoints) then costs no wake-up of another process. Measured at the 500 Hz default, x1 on
the 2-core development VM (docs/realtime.md, "Real-time mode and latency"): a median
setpoint latency of one attitude step, against two to three with the guidance and the
waypoint manager in processes of their own. ``scripts/run_mission.sh --compose stack``
starts this. The cost: a node that fails takes the others with it, and none can be
restarted alone. The run ends when the simulator ends it, with its exit status.
"""

from __future__ import annotations

import sys

from quad_common.ros_main import run_nodes
from quad_sim.quad_sim_node import QuadSimNode
from smc_guidance.attitude_pd_node import AttitudePdNode
from smc_guidance.smc_guidance_node import SmcGuidanceNode
from waypoint_manager.waypoint_manager_node import WaypointManagerNode

PROG = 'flight_stack'


def main(argv: list[str] | None = None) -> int:
    # The simulator last: every subscription it looks for exists before it starts.
    return run_nodes(PROG, [WaypointManagerNode, SmcGuidanceNode, AttitudePdNode, QuadSimNode],
                     argv)


if __name__ == '__main__':
    sys.exit(main())
