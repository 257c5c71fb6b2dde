"""Networks of bicubic Bézier patches from an ordered point grid (seed 001, §2.1).

The grid P (rows, cols, 3) is interpolated by the tensor-product C2 cubic spline on a uniform
parameter grid (u = column index, v = row index), written patch by patch in Bézier form: patch
(i, j) covers u in [j, j+1], v in [i, i+1] and has a 4 x 4 control net. The network interpolates
every grid point and is C2 across patch borders (the Hermite data at the nodes are the spline's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_banded

# Bernstein basis and derivatives of a cubic at s (any shape) -> (..., 4)


def bernstein(s: np.ndarray) -> np.ndarray:
    t = 1.0 - s
    return np.stack([t ** 3, 3 * s * t ** 2, 3 * s ** 2 * t, s ** 3], axis=-1)


def bernstein_d1(s: np.ndarray) -> np.ndarray:
    t = 1.0 - s
    return np.stack([-3 * t ** 2, 3 * t ** 2 - 6 * s * t, 6 * s * t - 3 * s ** 2, 3 * s ** 2],
                    axis=-1)


def bernstein_d2(s: np.ndarray) -> np.ndarray:
    return np.stack([6 * (1 - s), -12 + 18 * s, 6 - 18 * s, 6 * s], axis=-1)


def spline_slopes(values: np.ndarray, axis: int) -> np.ndarray:
    """First derivatives at the nodes of the C2 cubic spline through ``values`` along ``axis``
    (unit parameter spacing), for every other index at once. End conditions: parabolic run-out
    (the second derivative is constant on the end intervals), so quadratics are reproduced
    exactly.
    """
    v = np.moveaxis(values, axis, 0)
    n = v.shape[0]
    if n == 2:
        d = np.repeat((v[1] - v[0])[None], 2, axis=0)
        return np.moveaxis(d, 0, axis)
    ab = np.zeros((3, n))
    ab[0, 1:] = 1.0
    ab[1, :] = 4.0
    ab[1, 0] = ab[1, -1] = 1.0
    ab[2, :-1] = 1.0
    rhs = np.empty_like(v, dtype=float)
    rhs[1:-1] = 3.0 * (v[2:] - v[:-2])
    rhs[0] = 2.0 * (v[1] - v[0])
    rhs[-1] = 2.0 * (v[-1] - v[-2])
    d = solve_banded((1, 1), ab, rhs.reshape(n, -1)).reshape(v.shape)
    return np.moveaxis(d, 0, axis)


@dataclass
class SurfaceDerivatives:
    """S and its partial derivatives at N parameter points, each (N, 3); n the unit normal."""

    S: np.ndarray
    Su: np.ndarray
    Sv: np.ndarray
    Suu: np.ndarray
    Suv: np.ndarray
    Svv: np.ndarray

    @property
    def normal(self) -> np.ndarray:
        n = np.cross(self.Su, self.Sv)
        return n / np.linalg.norm(n, axis=-1, keepdims=True)


class BezierNetwork:
    """A network of bicubic Bézier patches. ``nets`` has shape (rows-1, cols-1, 4, 4, 3):
    nets[i, j, a, b] is control point b_ab of patch (i, j), a along u, b along v.
    """

    def __init__(self, nets: np.ndarray) -> None:
        self.nets = nets
        self.rows = nets.shape[0] + 1
        self.cols = nets.shape[1] + 1

    @classmethod
    def from_grid(cls, P: np.ndarray) -> 'BezierNetwork':
        """Interpolating C2 network through the grid P (rows, cols, 3)."""
        P = np.asarray(P, dtype=float)
        if P.ndim != 3 or P.shape[2] != 3 or P.shape[0] < 2 or P.shape[1] < 2:
            raise ValueError(f'grid must be (rows >= 2, cols >= 2, 3), got {P.shape}')
        Su = spline_slopes(P, axis=1)
        Sv = spline_slopes(P, axis=0)
        Suv = spline_slopes(Su, axis=0)
        m, n = P.shape[:2]
        B = np.empty((m - 1, n - 1, 4, 4, 3))
        c = lambda A, di, dj: A[di:m - 1 + di, dj:n - 1 + dj]  # noqa: E731 - corner (di, dj)
        for di in (0, 1):          # v corner
            for dj in (0, 1):      # u corner
                su, sv = (1 if dj == 0 else -1), (1 if di == 0 else -1)
                a0, b0 = 3 * dj, 3 * di
                p, du, dv, duv = c(P, di, dj), c(Su, di, dj), c(Sv, di, dj), c(Suv, di, dj)
                B[:, :, a0, b0] = p
                B[:, :, a0 + su, b0] = p + su * du / 3
                B[:, :, a0, b0 + sv] = p + sv * dv / 3
                B[:, :, a0 + su, b0 + sv] = p + su * du / 3 + sv * dv / 3 + su * sv * duv / 9
        return cls(B)

    def domain(self) -> tuple[float, float]:
        """(u_max, v_max): u in [0, cols-1], v in [0, rows-1]."""
        return float(self.cols - 1), float(self.rows - 1)

    def _locate(self, u: np.ndarray, v: np.ndarray):
        u = np.clip(np.asarray(u, dtype=float), 0.0, self.cols - 1.0)
        v = np.clip(np.asarray(v, dtype=float), 0.0, self.rows - 1.0)
        j = np.minimum(np.floor(u).astype(int), self.cols - 2)
        i = np.minimum(np.floor(v).astype(int), self.rows - 2)
        return i, j, u - j, v - i

    def evaluate(self, u: np.ndarray, v: np.ndarray, derivatives: bool = True
                 ) -> SurfaceDerivatives:
        """S and derivatives (w.r.t. u, v) at parameter points u, v (same shape, flattened)."""
        i, j, s, t = self._locate(np.ravel(u), np.ravel(v))
        n = s.size
        C = self.nets[i, j]                                       # (N, 4a, 4b, 3)
        M = C.transpose(0, 1, 3, 2).reshape(n, 12, 4)             # rows (a, k), columns b
        if not derivatives:
            R = (M @ bernstein(t)[:, :, None]).reshape(n, 4, 3)  # (N, a, k)
            S = np.einsum('na,nak->nk', bernstein(s), R)
            z = np.zeros_like(S)
            return SurfaceDerivatives(S, z, z, z, z, z)
        V = np.stack([bernstein(t), bernstein_d1(t), bernstein_d2(t)], axis=2)   # (N, b, j)
        U = np.stack([bernstein(s), bernstein_d1(s), bernstein_d2(s)], axis=1)   # (N, i, a)
        R = (M @ V).reshape(n, 4, 9)                              # (N, a, (k, j))
        out = (U @ R).reshape(n, 3, 3, 3)                         # (N, i, k, j)
        return SurfaceDerivatives(S=out[:, 0, :, 0], Su=out[:, 1, :, 0], Sv=out[:, 0, :, 1],
                                  Suu=out[:, 2, :, 0], Suv=out[:, 1, :, 1],
                                  Svv=out[:, 0, :, 2])

    def points(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """S(u, v) only, (N, 3)."""
        return self.evaluate(u, v, derivatives=False).S

    def translated(self, offset: np.ndarray) -> 'BezierNetwork':
        """The same surface moved by a constant vector (control points move with it)."""
        return BezierNetwork(self.nets + np.asarray(offset, dtype=float))

    def patch_boxes(self) -> tuple[np.ndarray, np.ndarray]:
        """Axis-aligned boxes (lo, hi), each (rows-1, cols-1, 3), of the control nets: by the
        convex hull property each patch lies inside its box (Fig. 2.3).
        """
        return self.nets.min(axis=(2, 3)), self.nets.max(axis=(2, 3))


def subdivide(nets: np.ndarray) -> np.ndarray:
    """De Casteljau split of bicubic control nets (K, 4, 4, 3) at s = t = 1/2 into four
    sub-nets (K, 4, 4, 4, 3), ordered (u low, v low), (u high, v low), (u low, v high),
    (u high, v high).
    """
    def split(c: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
        c = np.moveaxis(c, axis, 1)
        p0, p1, p2, p3 = c[:, 0], c[:, 1], c[:, 2], c[:, 3]
        a, b, cc = (p0 + p1) / 2, (p1 + p2) / 2, (p2 + p3) / 2
        d, e = (a + b) / 2, (b + cc) / 2
        f = (d + e) / 2
        lo = np.stack([p0, a, d, f], axis=1)
        hi = np.stack([f, e, cc, p3], axis=1)
        return np.moveaxis(lo, 1, axis), np.moveaxis(hi, 1, axis)

    ul, uh = split(nets, 1)
    out = []
    for half in (ul, uh):
        vl, vh = split(half, 2)
        out.append((vl, vh))
    return np.stack([out[0][0], out[1][0], out[0][1], out[1][1]], axis=1)
