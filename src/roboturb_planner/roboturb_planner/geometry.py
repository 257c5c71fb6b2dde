"""Differential geometry for paths on a surface (seed 001, §2.3-2.4).

First and second fundamental forms (eq. 2.2, 2.3), normal curvature k = II / I, the step along a
path from the chord tolerance delta (eq. 2.1), the lateral step g from dc, w and R* (eq. 2.5) and
the parameter offsets (du, dv) of a parallel point (eq. 2.8, 2.9).
"""

from __future__ import annotations

import numpy as np

from .bezier import SurfaceDerivatives


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum('...k,...k->...', a, b)


def fundamental_forms(d: SurfaceDerivatives, normal: np.ndarray
                      ) -> tuple[np.ndarray, ...]:
    """(E, F, G, L, M, N): I = E du^2 + 2F du dv + G dv^2 (eq. 2.2), II = L du^2 + 2M du dv +
    N dv^2 (eq. 2.3) with ``normal`` the unit normal used for II's sign.
    """
    return (dot(d.Su, d.Su), dot(d.Su, d.Sv), dot(d.Sv, d.Sv),
            dot(normal, d.Suu), dot(normal, d.Suv), dot(normal, d.Svv))


def normal_curvature(d: SurfaceDerivatives, normal: np.ndarray, du: np.ndarray,
                     dv: np.ndarray) -> np.ndarray:
    """K = II / I in the direction (du, dv) (eq. 2.2-2.3); positive when the surface bends
    towards ``normal``.
    """
    E, F, G, L, M, N = fundamental_forms(d, normal)
    I = E * du ** 2 + 2 * F * du * dv + G * dv ** 2
    II = L * du ** 2 + 2 * M * du * dv + N * dv ** 2
    return II / I


def chord_step(speed: np.ndarray, rho: np.ndarray, delta: float) -> np.ndarray:
    """Parameter step dt = 2 / |r'| sqrt(delta (rho - delta)) (eq. 2.1): the chord between
    consecutive points deviates from the curve by delta. ``speed`` = |r'(t)|, rho the radius of
    curvature (inf on a straight line: the caller caps the step).
    """
    rho = np.maximum(np.abs(rho), 2 * delta)
    return 2.0 / speed * np.sqrt(delta * (rho - delta))


def lateral_step(dc: float, w: float, R: np.ndarray) -> np.ndarray:
    """G from eq. 2.5: dc on a flat region (R* -> inf), (|R|+w)/|R| dc where convex (R* > 0),
    |R|/(|R|+w) dc where concave (R* < 0).
    """
    R = np.asarray(R, dtype=float)
    aR = np.abs(R)
    g = np.full(R.shape, float(dc))
    convex = np.isfinite(R) & (R > 0)
    concave = np.isfinite(R) & (R < 0)
    g[convex] = (aR[convex] + w) / aR[convex] * dc
    g[concave] = aR[concave] / (aR[concave] + w) * dc
    return g


def parallel_offset(d: SurfaceDerivatives, ut: np.ndarray, vt: np.ndarray, g: np.ndarray,
                    side: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """(du, dv) of the parallel point at surface distance g, perpendicular to the path direction
    (u', v') (eq. 2.7-2.9). ``side`` +1 or -1 chooses the side (the seed prints one of the two
    signs; the solution of eq. 2.7 is (du, dv) = +-g (F u' + G v', -(E u' + F v')) / ...).
    """
    E, F, G = dot(d.Su, d.Su), dot(d.Su, d.Sv), dot(d.Sv, d.Sv)
    den = np.sqrt(E * G - F ** 2) * np.sqrt(E * ut ** 2 + 2 * F * ut * vt + G * vt ** 2)
    return side * g * (F * ut + G * vt) / den, -side * g * (E * ut + F * vt) / den
