"""
The catch-up subscription of a loop input (``ros_main.CatchUp``) carries no QoS event handler.

A catch-up subscription is destroyed once the input's own subscription delivers. A QoS event
handler of a destroyed subscription whose event is still queued makes rclpy's events executor
raise ``InvalidHandle`` out of ``spin_once``, which ends the node: a waypoint manager died so at
start-up against a best-effort plant (its catch-up's transient-local request is incompatible
with a volatile publisher, so each one gets an event). Measured with subscriptions made and
destroyed every 2 ms against a volatile publisher: 31 exceptions in 4966 cycles with an
incompatible-QoS handler, 0 in 4979 without.
"""

from __future__ import annotations

from quad_common.ros_main import GraphNode
import rclpy
from rclpy.context import Context
from std_msgs.msg import Int32


def test_catch_up_subscription_has_no_event_handler(ros_env):
    context = Context()
    rclpy.init(context=context, domain_id=int(ros_env['ROS_DOMAIN_ID']))
    try:
        node = GraphNode('catch_up_probe', context=context)
        regular = node.subscription(Int32, '/probe', lambda msg: None)
        catch_ups = [s for s in node.subscriptions if s is not regular]
        assert len(catch_ups) == 1 and catch_ups[0].topic_name == '/probe'
        assert catch_ups[0].event_handlers == []
        node.catch_up_again()   # nothing delivered yet: the running catch-up stays the only one
        assert len([s for s in node.subscriptions if s is not regular]) == 1
    finally:
        rclpy.try_shutdown(context=context)
