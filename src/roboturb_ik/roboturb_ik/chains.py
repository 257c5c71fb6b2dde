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

from .network import Joint
from .screws import PRISMATIC, REVOLUTE, inv_h, rxyz_angles

X, Y, Z = np.eye(3)


def _names(prefix: str, labels: list[str]) -> list[str]:
    return [f'{prefix}{label}' for label in labels]


def ppr(prefix: str, base: str, end: str, T_base: Optional[np.ndarray] = None
        ) -> tuple[list[Joint], Callable[[np.ndarray], np.ndarray]]:
    """Planar PPR chain (§4.3.2, Fig. 4.7): px, py along the base frame's x, y; rz about z.

    Closing values for a target T_b_end (pose of the end frame in the base body): (x, y, theta)
    of the end frame in the chain's base frame.
    """
    T_base = np.eye(4) if T_base is None else T_base
    n = _names(prefix, ['px', 'py', 'rz'])
    b1, b2 = f'{prefix}c1', f'{prefix}c2'
    joints = [Joint(n[0], PRISMATIC, base, b1, T_base, X, virtual=True),
              Joint(n[1], PRISMATIC, b1, b2, np.eye(4), Y, virtual=True),
              Joint(n[2], REVOLUTE, b2, end, np.eye(4), Z, virtual=True)]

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
    n = _names(prefix, ['rz1', 'pr', 'rz2'])
    b1, b2 = f'{prefix}c1', f'{prefix}c2'
    joints = [Joint(n[0], REVOLUTE, base, b1, T_base, Z, virtual=True),
              Joint(n[1], PRISMATIC, b1, b2, np.eye(4), X, virtual=True),
              Joint(n[2], REVOLUTE, b2, end, np.eye(4), Z, virtual=True)]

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
    n = _names(prefix, ['px', 'py', 'pz', 'rx', 'ry', 'rz'])
    bodies = [f'{prefix}c{k}' for k in range(1, 6)]
    chain = [base, *bodies, end]
    kinds = [PRISMATIC] * 3 + [REVOLUTE] * 3
    axes = [X, Y, Z, X, Y, Z]
    joints = [Joint(n[k], kinds[k], chain[k], chain[k + 1], T_base if k == 0 else np.eye(4),
                    axes[k], virtual=True) for k in range(6)]

    def closing(T_b_end: np.ndarray) -> np.ndarray:
        T = inv_h(T_base) @ T_b_end
        return np.array([T[0, 3], T[1, 3], T[2, 3], *rxyz_angles(T[:3, :3])])

    return joints, closing
