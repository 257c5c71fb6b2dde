"""The scene's walls as visualization_msgs/MarkerArray (``roboturb/scene/markers``).

Takes any scene object with ``planes`` (each with ``name``, ``point``, unit ``normal``), as
roboturb_description.scene.Scene has; each plane is drawn as a thin translucent slab on its
free side's face, namespace ``scene``, id = index, with its name as a text marker.
"""

from __future__ import annotations

import math

import numpy as np
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

WALL_SIZE = 1.5         # m, edge of the square drawn for an (infinite) plane
WALL_THICKNESS = 0.002  # m


def _quaternion_z_to(n: np.ndarray) -> tuple[float, float, float, float]:
    """(x, y, z, w) of the shortest rotation taking +z onto the unit vector n."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.clip(z @ n, -1.0, 1.0))
    if c < -1.0 + 1e-12:
        return 1.0, 0.0, 0.0, 0.0
    axis = np.cross(z, n)
    w = math.sqrt((1.0 + c) / 2.0)
    s = 0.5 / w
    return float(axis[0] * s), float(axis[1] * s), float(axis[2] * s), w


def scene_markers(scene, header: Header) -> MarkerArray:
    """One CUBE slab and one TEXT_VIEW_FACING label per plane of the scene (None: no
    obstacles, only the DELETEALL that clears what was shown).
    """
    out = MarkerArray()
    out.markers.append(Marker(header=header, action=Marker.DELETEALL))
    for k, plane in enumerate(scene.planes if scene is not None else ()):
        n = np.asarray(plane.normal, float)
        centre = np.asarray(plane.point, float) - 0.5 * WALL_THICKNESS * n
        qx, qy, qz, qw = _quaternion_z_to(n)
        m = Marker(header=header, ns='scene', id=2 * k, type=Marker.CUBE, action=Marker.ADD,
                   color=ColorRGBA(r=0.6, g=0.6, b=0.7, a=0.35))
        m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in centre)
        m.pose.orientation.x, m.pose.orientation.y = qx, qy
        m.pose.orientation.z, m.pose.orientation.w = qz, qw
        m.scale.x = m.scale.y = WALL_SIZE
        m.scale.z = WALL_THICKNESS
        label = Marker(header=header, ns='scene', id=2 * k + 1, type=Marker.TEXT_VIEW_FACING,
                       action=Marker.ADD, text=str(plane.name),
                       color=ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0))
        label.pose.position.x, label.pose.position.y, label.pose.position.z = \
            (float(v) for v in np.asarray(plane.point, float) + 0.05 * n)
        label.pose.orientation.w = 1.0
        label.scale.z = 0.03
        out.markers.extend([m, label])
    return out
