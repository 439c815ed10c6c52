"""
The mission drawn for RViz and Foxglove: each waypoint's detection sphere and its name.

One ``visualization_msgs/MarkerArray`` (frame ``world``): a sphere of radius lambda around
every w_j (the ball of eq. 19, drawn with diameter 2 lambda), the active one highlighted, the
detected ones dimmed, and a label ``w1`` .. ``wq`` above each. The first marker clears what
an earlier mission drew. Message building only; the node publishes it latched.
"""

from __future__ import annotations

import numpy as np
from quad_common.ros_conversions import point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

SPHERES_NS = 'detection_spheres'
LABELS_NS = 'waypoint_labels'
ACTIVE = ColorRGBA(r=0.1, g=0.85, b=0.2, a=0.55)     # the waypoint being pursued
PENDING = ColorRGBA(r=0.2, g=0.45, b=1.0, a=0.25)    # still to come
DETECTED = ColorRGBA(r=0.5, g=0.5, b=0.5, a=0.15)    # already detected
LABEL = ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0)
LABEL_HEIGHT = 0.3   # m, text height; the label sits this far above the sphere's top


def waypoint_markers(waypoints: np.ndarray, radius: float, active_index: int,
                     detected: int, header: Header) -> MarkerArray:
    """
    Markers of ``waypoints`` (q, 3) m, detection radius ``radius`` m.

    W_{active_index+1} is highlighted, the first ``detected`` waypoints are dimmed (unless active).
    """
    markers = [Marker(header=header, action=Marker.DELETEALL)]
    for j, w in enumerate(np.asarray(waypoints, dtype=float)):
        colour = ACTIVE if j == active_index else DETECTED if j < detected else PENDING
        sphere = Marker(header=header, ns=SPHERES_NS, id=j, type=Marker.SPHERE,
                        action=Marker.ADD, color=colour)
        sphere.pose.position = point(w)
        sphere.pose.orientation.w = 1.0
        sphere.scale.x = sphere.scale.y = sphere.scale.z = 2.0 * radius
        label = Marker(header=header, ns=LABELS_NS, id=j, type=Marker.TEXT_VIEW_FACING,
                       action=Marker.ADD, color=LABEL, text=f'w{j + 1}')
        label.pose.position = point(w + [0.0, 0.0, radius + LABEL_HEIGHT])
        label.pose.orientation.w = 1.0
        label.scale.z = LABEL_HEIGHT
        markers += [sphere, label]
    return MarkerArray(markers=markers)
