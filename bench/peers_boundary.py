"""Peer for the erosion boundary in bench_planner.py: OpenCASCADE's surface-surface
intersection (GeomAPI_IntSS) on the same two surfaces, each as one bicubic B-spline.

Bench-only: OCCT comes from `pip install cadquery-ocp-novtk` and is never a runtime dependency.
"""

from __future__ import annotations

import time
from typing import Optional

import numpy as np


def network_to_bspline(nets: np.ndarray):
    """The Bézier network ``nets`` (rows-1, cols-1, 4, 4, 3) as one Geom_BSplineSurface.

    Patch (i, j) is u in [j, j+1], v in [i, i+1]; neighbouring patches share their edge control
    points, so the poles are a (3 (cols-1) + 1) x (3 (rows-1) + 1) grid with the integer
    knots of multiplicity 3 inside (4 at the ends): the same surface, exactly.
    """
    from OCP.Geom import Geom_BSplineSurface
    from OCP.gp import gp_Pnt
    try:   # OCP 8 names its NCollection arrays by the element type
        from OCP.OCP.collections import Array1_double as TColStd_Array1OfReal
        from OCP.OCP.collections import Array1_int as TColStd_Array1OfInteger
        from OCP.OCP.collections import Array2_gp_Pnt as TColgp_Array2OfPnt
    except ImportError:
        from OCP.TColgp import TColgp_Array2OfPnt
        from OCP.TColStd import TColStd_Array1OfInteger, TColStd_Array1OfReal
    pr, pc = nets.shape[:2]
    nu, nv = 3 * pc + 1, 3 * pr + 1
    poles = TColgp_Array2OfPnt(1, nu, 1, nv)
    for i in range(pr):
        for j in range(pc):
            for a in range(4):
                for b in range(4):
                    x, y, z = (float(c) for c in nets[i, j, a, b])
                    poles.SetValue(3 * j + a + 1, 3 * i + b + 1, gp_Pnt(x, y, z))

    def knots(count: int):
        k = TColStd_Array1OfReal(1, count + 1)
        m = TColStd_Array1OfInteger(1, count + 1)
        for s in range(count + 1):
            k.SetValue(s + 1, float(s))
            m.SetValue(s + 1, 4 if s in (0, count) else 3)
        return k, m
    ku, mu = knots(pc)
    kv, mv = knots(pr)
    return Geom_BSplineSurface(poles, ku, kv, mu, mv, 3, 3)


def occt_boundary(nets_a: np.ndarray, nets_b: np.ndarray, tol: float = 1e-7,
                  samples: int = 200, repeats: int = 3) -> Optional[dict]:
    """GeomAPI_IntSS of the two networks: best time of ``repeats`` (s), the curves' count, and
    the largest distance of ``samples`` points per curve to either surface (m); None without
    OCCT.
    """
    try:
        from OCP.GeomAPI import GeomAPI_IntSS, GeomAPI_ProjectPointOnSurf
    except ImportError:
        return None
    A, B = network_to_bspline(nets_a), network_to_bspline(nets_b)
    best, inter = np.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        inter = GeomAPI_IntSS(A, B, tol)
        best = min(best, time.perf_counter() - t0)
    if not inter.IsDone():
        return {'time_s': best, 'curves': 0, 'max_distance': np.nan}
    worst = 0.0
    for k in range(1, inter.NbLines() + 1):
        c = inter.Line(k)
        for s in np.linspace(c.FirstParameter(), c.LastParameter(), samples):
            p = c.Value(float(s))
            for S in (A, B):
                proj = GeomAPI_ProjectPointOnSurf(p, S)
                if proj.NbPoints():
                    worst = max(worst, proj.LowerDistance())
    return {'time_s': best, 'curves': inter.NbLines(), 'max_distance': worst}
