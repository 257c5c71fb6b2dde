"""How a joint trajectory is run between its points (the contract's driver semantics, as
joint_trajectory_controller interpolates): quintic segments when points carry positions,
velocities and accelerations, cubic with positions and velocities, linear with positions.

The IK times what it publishes on these segments and the driver checks and runs them, so both
read the motion the same way. ROS-free (numpy only).
"""

from __future__ import annotations

import numpy as np


def segment_coefficients(t0, q0, v0, a0, t1, q1, v1, a1, order: int) -> np.ndarray:
    """Polynomial coefficients (..., 6, n), ascending powers of (t - t0), of segments: quintic
    (order 5) matching q, v, a at both ends, cubic (3) matching q, v, linear (1).

    q0 ... a1 are (n,) for one segment, giving (6, n), or (S, n) for S segments (t0, t1 then
    (S, 1)), giving (S, 6, n).
    """
    T = np.asarray(t1, float) - np.asarray(t0, float)
    q0, v0, a0, q1, v1, a1 = (np.asarray(x, float) for x in (q0, v0, a0, q1, v1, a1))
    shape = np.broadcast_shapes(q0.shape, np.shape(T))
    c = np.zeros(shape[:-1] + (6,) + shape[-1:])
    if order == 1:
        c[..., 0, :], c[..., 1, :] = q0, (q1 - q0) / T
    elif order == 3:
        c[..., 0, :], c[..., 1, :] = q0, v0
        c[..., 2, :] = (3 * (q1 - q0) - (2 * v0 + v1) * T) / T ** 2
        c[..., 3, :] = (2 * (q0 - q1) + (v0 + v1) * T) / T ** 3
    else:
        c[..., 0, :], c[..., 1, :], c[..., 2, :] = q0, v0, a0 / 2
        h = q1 - q0
        c[..., 3, :] = (20 * h - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T ** 2) / (2 * T ** 3)
        c[..., 4, :] = (-30 * h + (14 * v1 + 16 * v0) * T
                        + (3 * a0 - 2 * a1) * T ** 2) / (2 * T ** 4)
        c[..., 5, :] = (12 * h - 6 * (v1 + v0) * T - (a0 - a1) * T ** 2) / (2 * T ** 5)
    return c


def trajectory_segments(t: np.ndarray, q: np.ndarray, qd=None, qdd=None) -> np.ndarray:
    """The segments between consecutive points (S = N - 1, 6, n): quintic with velocities and
    accelerations, cubic with velocities only, linear with positions only.
    """
    order = 5 if (qd is not None and qdd is not None) else (3 if qd is not None else 1)
    V = qd if qd is not None else np.zeros_like(q)
    A = qdd if qdd is not None else np.zeros_like(q)
    t = np.asarray(t, float)
    return segment_coefficients(t[:-1, None], q[:-1], V[:-1], A[:-1], t[1:, None], q[1:],
                                V[1:], A[1:], order)


def acceleration_peaks(T: np.ndarray, coeffs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The largest |acceleration| of every segment and joint (S, n), exactly, and the local
    time where it occurs (S, n); T (S,) the segments' durations. A quintic's acceleration
    2 c2 + 6 c3 t + 12 c4 t^2 + 20 c5 t^3 peaks at an end or where 6 c3 + 24 c4 t + 60 c5 t^2
    vanishes.
    """
    T = np.asarray(T, float)[:, None]
    c2, c3, c4, c5 = coeffs[:, 2], coeffs[:, 3], coeffs[:, 4], coeffs[:, 5]
    A, B, C = 60 * c5, 24 * c4, 6 * c3
    disc = B * B - 4 * A * C
    root = np.sqrt(np.maximum(disc, 0.0))
    quadratic = A != 0
    linear = ~quadratic & (B != 0)
    with np.errstate(divide='ignore', invalid='ignore'):
        a_safe = np.where(quadratic, A, 1.0)
        b_safe = np.where(linear, B, 1.0)
        r1 = np.where(quadratic, (-B - root) / (2 * a_safe), np.where(linear, -C / b_safe, 0.0))
        r2 = np.where(quadratic, (-B + root) / (2 * a_safe), r1)
    cand = [np.zeros_like(c2), np.broadcast_to(T, c2.shape)]
    for r in (r1, r2):
        cand.append(np.where((disc >= 0) & (r > 0) & (r < T), r, 0.0))
    tau = np.stack(cand)                                        # (4, S, n)
    values = np.abs(2 * c2 + tau * (6 * c3 + tau * (12 * c4 + tau * 20 * c5)))
    k = np.argmax(values, axis=0)[None]
    return np.take_along_axis(values, k, 0)[0], np.take_along_axis(tau, k, 0)[0]


def velocity_peaks(T: np.ndarray, coeffs: np.ndarray, samples: int = 16) -> np.ndarray:
    """The largest |velocity| of every segment and joint (S, n) over ``samples`` + 1 evenly
    spaced instants of each segment (ends included).
    """
    T = np.asarray(T, float)
    u = np.linspace(0.0, 1.0, samples + 1)
    tau = T[:, None, None] * u[None, :, None]                  # (S, K, 1)
    c = coeffs[:, None]                                         # (S, 1, 6, n)
    v = c[:, :, 1] + tau * (2 * c[:, :, 2] + tau * (3 * c[:, :, 3] + tau * (
        4 * c[:, :, 4] + tau * 5 * c[:, :, 5])))
    return np.abs(v).max(axis=1)
