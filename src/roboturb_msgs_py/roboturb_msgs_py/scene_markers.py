"""The scene's obstacles as visualization_msgs/MarkerArray (``roboturb/scene/markers``).

Takes any scene object with ``planes`` (each with ``name``, ``point``, unit ``normal``) and
optionally ``cylinders`` (``point``, unit ``axis``, ``radius``) and ``meshes`` (``triangles``
(F, 3, 3)), as roboturb_description.scene.Scene has. A plane is drawn as a thin translucent slab
on its free side's face, a cylinder as a sleeve of CYLINDER_LENGTH about its axis point, a mesh
as its own triangles (TRIANGLE_LIST); namespace ``scene``, each with its name as a text marker.
"""

from __future__ import annotations

import math

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

WALL_SIZE = 1.5         # m, edge of the square drawn for an (infinite) plane
WALL_THICKNESS = 0.002  # m
CYLINDER_LENGTH = 1.5   # m, the length of an (infinite) cylinder drawn, centred on its point
CYLINDER_SEGMENTS = 96
WALL_COLOUR = ColorRGBA(r=0.6, g=0.6, b=0.7, a=0.35)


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


def _label(header: Header, k: int, name: str, at: np.ndarray) -> Marker:
    label = Marker(header=header, ns='scene', id=k, type=Marker.TEXT_VIEW_FACING,
                   action=Marker.ADD, text=str(name), color=ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0))
    label.pose.position.x, label.pose.position.y, label.pose.position.z = (float(v) for v in at)
    label.pose.orientation.w = 1.0
    label.scale.z = 0.03
    return label


def _slab(header: Header, k: int, plane) -> Marker:
    n = np.asarray(plane.normal, float)
    centre = np.asarray(plane.point, float) - 0.5 * WALL_THICKNESS * n
    qx, qy, qz, qw = _quaternion_z_to(n)
    m = Marker(header=header, ns='scene', id=k, type=Marker.CUBE, action=Marker.ADD,
               color=WALL_COLOUR)
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in centre)
    m.pose.orientation.x, m.pose.orientation.y = qx, qy
    m.pose.orientation.z, m.pose.orientation.w = qz, qw
    m.scale.x = m.scale.y = WALL_SIZE
    m.scale.z = WALL_THICKNESS
    return m


def _triangles(header: Header, k: int, corners: np.ndarray) -> Marker:
    """A TRIANGLE_LIST of corners (F, 3, 3), m, in the header's frame."""
    m = Marker(header=header, ns='scene', id=k, type=Marker.TRIANGLE_LIST, action=Marker.ADD,
               color=WALL_COLOUR)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = 1.0
    m.points = [Point(x=float(x), y=float(y), z=float(z))
                for x, y, z in np.asarray(corners, float).reshape(-1, 3)]
    return m


def cylinder_corners(cylinder) -> np.ndarray:
    """Triangles (2 S, 3, 3) of a sleeve of CYLINDER_LENGTH on the cylinder's surface."""
    a = np.asarray(cylinder.axis, float)
    u = np.cross(a, [1.0, 0.0, 0.0] if abs(a[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(a, u)
    phi = np.linspace(0.0, 2.0 * math.pi, CYLINDER_SEGMENTS + 1)
    ring = cylinder.radius * (np.cos(phi)[:, None] * u + np.sin(phi)[:, None] * v)
    lo = np.asarray(cylinder.point, float) - 0.5 * CYLINDER_LENGTH * a + ring
    hi = lo + CYLINDER_LENGTH * a
    quads = [np.stack([lo[:-1], lo[1:], hi[1:]], axis=1), np.stack([lo[:-1], hi[1:], hi[:-1]],
                                                                   axis=1)]
    return np.concatenate(quads)


def scene_markers(scene, header: Header) -> MarkerArray:
    """A shape and a TEXT_VIEW_FACING label per obstacle of the scene (None: no obstacles,
    only the DELETEALL that clears what was shown); ids 2 k and 2 k + 1 for obstacle k.
    """
    out = MarkerArray()
    out.markers.append(Marker(header=header, action=Marker.DELETEALL))
    if scene is None:
        return out
    k = 0
    for plane in scene.planes:
        out.markers += [_slab(header, 2 * k, plane),
                        _label(header, 2 * k + 1, plane.name,
                               np.asarray(plane.point, float) + 0.05 * np.asarray(plane.normal))]
        k += 1
    for cylinder in getattr(scene, 'cylinders', ()):
        out.markers += [_triangles(header, 2 * k, cylinder_corners(cylinder)),
                        _label(header, 2 * k + 1, cylinder.name, np.asarray(cylinder.point))]
        k += 1
    for mesh in getattr(scene, 'meshes', ()):
        corners = mesh.triangles
        out.markers += [_triangles(header, 2 * k, corners),
                        _label(header, 2 * k + 1, mesh.name, corners.reshape(-1, 3).mean(axis=0))]
        k += 1
    return out
