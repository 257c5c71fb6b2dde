"""Operational-space kinematics of an :class:`~roboturb_sim.dynamics.ArmModel` for force
control (seed 002, eq. 11-13, 44-46): the tool point's pose, the geometric Jacobian and J'q'.

Task velocities are ordered (v; omega): the tool point's linear velocity, then the angular
velocity, both in the base frame. ``tool`` is the tool point in the last link's frame (3,).
"""

from __future__ import annotations

import numpy as np

from roboturb_description.kernels import link_frames_into

from .contact_laws import tip_state
from .dynamics import ArmModel


def link_frames(model: ArmModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint/link frames in the base frame: rotations (n, 3, 3), origins (n, 3)."""
    a = model.arrays()
    n = model.n
    R, p = np.empty((n, 3, 3)), np.empty((n, 3))
    link_frames_into(a.oR, a.op, a.ax, a.prism, np.asarray(q, float), R, p)
    return R, p


def tool_position(model: ArmModel, q: np.ndarray, tool: np.ndarray) -> np.ndarray:
    """Tool point in the base frame (3,)."""
    R, p = link_frames(model, q)
    return p[-1] + R[-1] @ np.asarray(tool, float)


def jacobian(model: ArmModel, q: np.ndarray, tool: np.ndarray) -> np.ndarray:
    """Geometric Jacobian (6, n) of the tool point: (v; omega) = J qd (seed 002, eq. 12); the
    contact loop's own (:func:`roboturb_sim.contact_laws.tip_state`).
    """
    J = np.empty((6, model.n))
    tip_state(model.arrays(), np.asarray(q, float),
              np.concatenate([np.asarray(tool, float), [0.0, 0.0, 1.0]]), J)
    return J


def jacobian_dot_qdot(model: ArmModel, q: np.ndarray, qd: np.ndarray, tool: np.ndarray,
                      h: float = 1e-6) -> np.ndarray:
    """J'(q, qd) qd (6,), the task acceleration at qdd = 0 (eq. 17, 46), by a central difference
    of J along qd (error O(h^2 |qd|^3)).
    """
    q, qd = np.asarray(q, float), np.asarray(qd, float)
    dJ = (jacobian(model, q + h * qd, tool) - jacobian(model, q - h * qd, tool)) / (2 * h)
    return dJ @ qd
