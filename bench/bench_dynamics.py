"""Dynamics benchmark: mass matrix and forward dynamics of the 7-joint Roboturb by each of the
project's algorithms (Lagrange-Euler reference, Newton-Euler columns, CRBA, ABA), interleaved in
one process, and, where it is installed (`pip install pin`, a bench-only extra), Pinocchio's
crba and aba on the same arm built from the same data (checked equal to ours first). The
driver's own control step (`bench_sim.py`) runs inside one compiled loop, so it pays no
per-call overhead where the Pinocchio step row pays five Python calls.

    source scripts/env.sh && python bench/bench_dynamics.py
"""

import time

import numpy as np

from roboturb_sim.articulated import aba, crba
from roboturb_sim.dynamics import (
    forward_dynamics,
    lagrange_euler,
    mass_and_bias,
    roboturb_dynamics,
)


def per_call_us(fn, reps: int = 2000, rounds: int = 7) -> float:
    fn()
    best = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(reps):
            fn()
        best.append((time.perf_counter() - t0) / reps * 1e6)
    return float(np.median(best))


def pinocchio_model(m):
    """The same arm in Pinocchio (joint placements, axes, link inertias), or None."""
    try:
        import pinocchio as pin
    except ImportError:
        return None
    model = pin.Model()
    parent = 0
    for k in range(m.n):
        placement = pin.SE3(m.origin_R[k], m.origin_p[k])
        axis = np.asarray(m.axis[k], float)
        joint = (pin.JointModelPrismaticUnaligned(axis) if m.prismatic[k]
                 else pin.JointModelRevoluteUnaligned(axis))
        parent = model.addJoint(parent, joint, placement, m.names[k])
        model.appendBodyToJoint(parent, pin.Inertia(float(m.mass[k]), m.com[k], m.inertia[k]),
                                pin.SE3.Identity())
    model.gravity.linear = m.gravity
    return pin, model


def main() -> None:
    m = roboturb_dynamics()
    a = m.arrays()
    rng = np.random.default_rng(0)
    q, qd, tau = rng.uniform(-1, 1, 7), rng.normal(0, 1, 7), rng.normal(0, 10, 7)
    rows = [
        ('mass matrix, Newton-Euler columns', lambda: mass_and_bias(a, q, qd)),
        ('mass matrix, CRBA', lambda: crba(a, q)),
        ('forward dynamics, NE + solve', lambda: forward_dynamics(a, q, qd, tau)),
        ('forward dynamics, ABA', lambda: aba(a, q, qd, tau)),
    ]
    peer = pinocchio_model(m)
    if peer is not None:
        pin, model = peer
        data = model.createData()
        def pin_step():
            # the driver's work per control step: the control law's inverse dynamics and the
            # four forward-dynamics stages of RK4 (from Python: one call each)
            pin.rnea(model, data, q, qd, tau)
            for _ in range(4):
                pin.aba(model, data, q, qd, tau)

        rows += [('Pinocchio crba', lambda: pin.crba(model, data, q)),
                 ('Pinocchio aba', lambda: pin.aba(model, data, q, qd, tau)),
                 ('Pinocchio step: rnea + 4 aba (Python calls)', pin_step)]
        np.testing.assert_allclose(np.triu(pin.crba(model, data, q)),
                                   np.triu(crba(a, q)), atol=1e-10)
        np.testing.assert_allclose(pin.aba(model, data, q, qd, tau), aba(a, q, qd, tau),
                                   rtol=1e-9, atol=1e-9)
    t_le = per_call_us(lambda: lagrange_euler(m, q, qd), reps=20, rounds=3)
    print(f'{"Lagrange-Euler reference (numpy)":40s} {t_le:9.1f} us')
    for name, fn in rows:
        print(f'{name:40s} {per_call_us(fn):9.2f} us')
    if peer is None:
        print('Pinocchio not installed (pip install pin): no peer rows')


if __name__ == '__main__':
    main()
