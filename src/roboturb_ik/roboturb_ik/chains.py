"""Virtual chains as reusable building blocks (seed 001, §4.3.1-4.3.4).

A virtual chain is serial, has linearly independent joint screws and does not change the
mobility of the real chain it closes. Each builder returns the chain's joints, from a base body
(with the chain's base frame ``T_base``, the pose of the chain's first joint frame in the base
body) to an end body, and a function giving the joint values that close it onto a target pose.
"""

from __future__ import annotations

import math
from typing import Callable, Optional

import numpy as np

from roboturb_description.model import PRISMATIC, REVOLUTE
from roboturb_description.transforms import inv_h, rxyz_angles

from .network import Joint

X, Y, Z = np.eye(3)


def _serial(prefix: str, base: str, end: str, T_base: np.ndarray,
            joints: list[tuple[str, str, np.ndarray]]) -> list[Joint]:
    """A virtual chain's joints (label, kind, axis) in series from ``base`` to ``end``, the
    first one's frame at ``T_base``, the intermediate bodies named ``<prefix>c1``, ...
    """
    chain = [base, *(f'{prefix}c{k}' for k in range(1, len(joints))), end]
    return [Joint(f'{prefix}{label}', kind, chain[k], chain[k + 1],
                  T_base if k == 0 else np.eye(4), axis, virtual=True)
            for k, (label, kind, axis) in enumerate(joints)]


def ppr(prefix: str, base: str, end: str, T_base: Optional[np.ndarray] = None
        ) -> tuple[list[Joint], Callable[[np.ndarray], np.ndarray]]:
    """Planar PPR chain (§4.3.2, Fig. 4.7): px, py along the base frame's x, y; rz about z.

    Closing values for a target T_b_end (pose of the end frame in the base body): (x, y, theta)
    of the end frame in the chain's base frame.
    """
    T_base = np.eye(4) if T_base is None else T_base
    joints = _serial(prefix, base, end, T_base,
                     [('px', PRISMATIC, X), ('py', PRISMATIC, Y), ('rz', REVOLUTE, Z)])

    def closing(T_b_end: np.ndarray) -> np.ndarray:
        T = inv_h(T_base) @ T_b_end
        return np.array([T[0, 3], T[1, 3], math.atan2(T[1, 0], T[0, 0])])

    return joints, closing


def rpr(prefix: str, base: str, end: str, T_base: Optional[np.ndarray] = None
        ) -> tuple[list[Joint], Callable[[np.ndarray], np.ndarray]]:
    """Planar RPR chain (§4.3.3, Fig. 4.8): rz1 at the base point, pr along the rotated x, rz2.

    Closing values for a target end frame: (angle of the line to the end point, its length,
    the end frame's angle relative to that line).
    """
    T_base = np.eye(4) if T_base is None else T_base
    joints = _serial(prefix, base, end, T_base,
                     [('rz1', REVOLUTE, Z), ('pr', PRISMATIC, X), ('rz2', REVOLUTE, Z)])

    def closing(T_b_end: np.ndarray) -> np.ndarray:
        T = inv_h(T_base) @ T_b_end
        a = math.atan2(T[1, 3], T[0, 3])
        return np.array([a, math.hypot(T[0, 3], T[1, 3]), math.atan2(T[1, 0], T[0, 0]) - a])

    return joints, closing


def p3r3(prefix: str, base: str, end: str, T_base: Optional[np.ndarray] = None
         ) -> tuple[list[Joint], Callable[[np.ndarray], np.ndarray]]:
    """Spatial 3P3R chain (§4.3.4, Fig. 4.9): px, py, pz, then rx, ry, rz at the end point.

    Its end frame in the chain base is Trans(p) Rx Ry Rz. Closing values (px, py, pz, rx, ry, rz)
    for a target end frame; the XYZ angles are singular at ry = +-pi/2, so place ``T_base`` with
    the nominal end orientation near its own (angles near 0).
    """
    T_base = np.eye(4) if T_base is None else T_base
    joints = _serial(prefix, base, end, T_base,
                     [(f'p{a}', PRISMATIC, axis) for a, axis in zip('xyz', (X, Y, Z))]
                     + [(f'r{a}', REVOLUTE, axis) for a, axis in zip('xyz', (X, Y, Z))])

    def closing(T_b_end: np.ndarray) -> np.ndarray:
        T = inv_h(T_base) @ T_b_end
        return np.array([T[0, 3], T[1, 3], T[2, 3], *rxyz_angles(T[:3, :3])])

    return joints, closing
