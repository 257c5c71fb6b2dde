"""Simulations of the force-control laws (seed 002): the 1-DOF plant of eq. 1 under the
impedance laws, and the JANUS arm's tip pressed on a compliant floor under the hybrid law of
eq. 24-29 (the studies and the tests use them).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from roboturb_sim.contact import CompliantSurface, PlaneSurface
from roboturb_sim.dynamics import forward_dynamics, janus_model, mass_and_bias
from roboturb_sim.operational import jacobian, tool_position

from .force_laws import HybridFeedback, Impedance1, law_3b, law_4, plant_acceleration

JANUS_TOOL = np.array([0.125, 0.0, 0.0])      # the tip of link 2 (seed 000, Table 5.1)
JANUS_START = np.array([-0.5, -1.0])


def simulate_1dof(plant: Impedance1, target: Impedance1, law: str, F: float, x_ref: float,
                  duration: float, dt: float = 1e-4) -> tuple[np.ndarray, np.ndarray]:
    """x(t) of eq. 1 from rest at 0 under law '3b' or '4' (eq. 3b, 4) with a constant force F
    and reference x_ref (RK4): (times, x).
    """
    if law not in ('3b', '4'):
        raise ValueError(f"law must be '3b' or '4', got {law!r}")

    def acc(x: float, xd: float) -> float:
        f = law_3b(plant, target, x, xd, F, x_ref, 0.0) if law == '3b' else \
            law_4(plant, target, x, xd, x_ref, 0.0)
        return plant_acceleration(plant, x, xd, f, F)

    steps = int(round(duration / dt))
    x = xd = 0.0
    xs = np.empty(steps + 1)
    xs[0] = 0.0
    for k in range(steps):
        k1x, k1v = xd, acc(x, xd)
        k2x, k2v = xd + dt / 2 * k1v, acc(x + dt / 2 * k1x, xd + dt / 2 * k1v)
        k3x, k3v = xd + dt / 2 * k2v, acc(x + dt / 2 * k2x, xd + dt / 2 * k2v)
        k4x, k4v = xd + dt * k3v, acc(x + dt * k3x, xd + dt * k3v)
        x += dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        xd += dt / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        xs[k + 1] = x
    return np.arange(steps + 1) * dt, xs


def janus_on_floor(duration: float, f_ref: float, x_path: Callable[[float], float],
                   integrate: str = 'task', dt: float = 2e-4, friction: float = 0.0,
                   stiffness: float = 3e4) -> dict[str, np.ndarray]:
    """The JANUS tip pressed with f_ref N on a floor (normal +y, through the tip's start) by the
    hybrid law (position along x: x_path(t); force along y) plus gravity compensation;
    semi-implicit Euler at dt. Returns t, x, x_ref, normal force, penetration.
    """
    m = janus_model()
    a = m.arrays()
    q, qd = JANUS_START.copy(), np.zeros(2)
    p0 = tool_position(m, q, JANUS_TOOL)
    floor = CompliantSurface(PlaneSurface(p0, [0.0, 1.0, 0.0]), stiffness, 50.0, friction)
    # joint gains for the JANUS inertias (D11 ~ 0.2, D22 ~ 5e-3 kg m^2): about 15 and 30 rad/s
    ctrl = HybridFeedback(R_c=np.eye(2), S_p=np.diag([1.0, 0.0]), K_pp=np.diag([40.0, 4.0]),
                          K_vp=np.diag([4.0, 0.2]), K_fi=np.diag([8.0, 8.0]),
                          integrate=integrate)
    steps = int(round(duration / dt))
    out = np.empty((steps, 5))
    f_goal = np.array([0.0, -f_ref])                 # pushing down on the floor
    for k in range(steps):
        t = k * dt
        J = jacobian(m, q, JANUS_TOOL)[:2]
        p = tool_position(m, q, JANUS_TOOL)
        F_tool, depth = floor.force_on_tool(p, np.concatenate([J @ qd, [0.0]]))
        y_ref = np.array([x_path(t), 0.0])
        g = mass_and_bias(a, q, np.zeros(2))[1]
        tau = g + ctrl.torque(J, p[:2], J @ qd, y_ref, np.zeros(2), -F_tool[:2], f_goal, dt)
        qd = qd + dt * forward_dynamics(a, q, qd, tau + J.T @ F_tool[:2])
        q = q + dt * qd
        out[k] = (t, p[0], y_ref[0], F_tool[1], depth)
    return {'t': out[:, 0], 'x': out[:, 1], 'x_ref': out[:, 2], 'normal_force': out[:, 3],
            'penetration': out[:, 4]}
