"""Peer IK solvers for bench_ik.py: Pinocchio's closed-loop IK (CLIK) from Python on the same
7-row task as the Davies solver (the torch pose and the rail), at the same tolerance.

Bench-only: Pinocchio comes from `pip install pin` and is never a runtime dependency.
"""

from __future__ import annotations

import time
from typing import Optional

import numpy as np


def pinocchio_clik(model, poses: np.ndarray, rail: np.ndarray, q_start: np.ndarray,
                   tol: float = 1e-10, max_iter: int = 20) -> Optional[dict]:
    """Newton CLIK per waypoint with Pinocchio (frame Jacobian, log6 error, 7x7 solve).

    The task has 7 rows, as the Davies solver's: the torch-tip pose (6, local frame) and the
    rail joint at ``rail`` (N,) (the Davies solution's rail, so both solve the same problem).
    Each waypoint starts from the last one's solution and iterates until the position and the
    orientation errors are both <= tol (the Davies closure tolerance). Returns per-waypoint
    times (ns), iterations and the joints, or None without Pinocchio.
    """
    try:
        import pinocchio as pin
    except ImportError:
        return None
    from roboturb_description.urdf import urdf_from_model
    pm = pin.buildModelFromXML(urdf_from_model(model))
    data = pm.createData()
    tip = pm.getFrameId('torch_tip')
    q = np.array(q_start, dtype=float)
    J7 = np.zeros((7, 7))
    J7[6, 0] = 1.0
    err = np.zeros(7)
    targets = [pin.SE3(T[:3, :3], T[:3, 3]) for T in poses]
    ns = np.empty(len(poses), dtype=np.int64)
    its = np.empty(len(poses), dtype=np.int64)
    qs = np.empty((len(poses), 7))
    clock = time.perf_counter_ns
    for i, target in enumerate(targets):
        t0 = clock()
        for it in range(max_iter + 1):
            pin.framesForwardKinematics(pm, data, q)
            err[:6] = pin.log6(target.actInv(data.oMf[tip])).vector
            err[6] = q[0] - rail[i]
            if max(np.linalg.norm(err[:3]), np.linalg.norm(err[3:6])) <= tol and \
                    abs(err[6]) <= tol:
                break
            J7[:6] = pin.computeFrameJacobian(pm, data, q, tip, pin.LOCAL)
            q = q - np.linalg.solve(J7, err)
        ns[i] = clock() - t0
        its[i] = it
        qs[i] = q
    return {'ns': ns, 'iterations': its, 'q': qs}
