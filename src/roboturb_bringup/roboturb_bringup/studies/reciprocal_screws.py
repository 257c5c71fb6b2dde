"""Singularities of a redundant robot by reciprocal screws (seed 001, Appendix B, after
Nokleby and Podhorodeski, 2001).

Six joint screws form a sub-Jacobian J_sub; its determinant gives the configurations where that
subgroup degenerates (eq. B.4, B.5). There a wrench W_recip is reciprocal to the six (eq. B.1);
the robot itself is singular only where W_recip is also reciprocal to the redundant screws
(eq. B.2): both conditions together (B.8 for the planar P3R).

Screws are (omega; v_O) (6,) in the base frame, v_O the velocity of the point at the base
origin: (w; p x w) for a revolute joint through p, (0; a) for a prismatic joint along a.
Wrenches are (m_O; f), so the reciprocal product is the plain dot W . $ = m . omega + f . v.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np
from scipy.optimize import brentq

from roboturb_ik.network import KinematicNetwork
from roboturb_ik.screws import cross

NOISE = 1e-9     # |W . $_r| below this is zero (the products of unit screws are O(1))


def joint_screws(net: KinematicNetwork, q: np.ndarray) -> np.ndarray:
    """Joint screws (..., 6, n), columns (omega; v_O), of a serial network at q (..., n)."""
    T = net.body_poses(q)
    R, p = T[..., 1:, :3, :3], T[..., 1:, :3, 3]
    w = np.einsum('...nij,nj->...ni', R, net.axes)
    prism = net.is_p[:, None]
    S = np.concatenate([np.where(prism, 0.0, w), np.where(prism, w, cross(p, w))], axis=-1)
    return np.swapaxes(S, -1, -2)


def refined_root(f: Callable[..., float], a: float, b: float, xtol: float, args: tuple = ()
                 ) -> float:
    """The root of f in [a, b] (a sign change seen at samples) by Brent's method to ``xtol``;
    where f at an end is rounding noise of the other sign (the sample on the root itself), that
    end.
    """
    fa, fb = f(a, *args), f(b, *args)
    if fa == 0.0 or fb == 0.0 or np.sign(fa) == np.sign(fb):
        return a if abs(fa) <= abs(fb) else b
    return brentq(f, a, b, xtol=xtol, args=args)


def reciprocal_wrench(S_sub: np.ndarray) -> np.ndarray:
    """Unit wrench (m_O; f) (6,) with W . $ = 0 for every column of S_sub (6, 6) (eq. B.1):
    the right singular vector of S_sub^T for its smallest singular value.
    """
    _, _, Vt = np.linalg.svd(S_sub.T)
    return Vt[-1]


@dataclass
class SingularPoint:
    """A configuration where J_sub is singular: q (n,), the reciprocal wrench, W . $_r for each
    redundant joint, and the smallest singular value of the whole Jacobian (6, n).
    """

    family: str
    q: np.ndarray
    wrench: np.ndarray
    redundant_products: np.ndarray
    sigma_min_full: float

    @property
    def robot_singular(self) -> bool:
        """Eq. B.2 holds as well: the redundant joints cannot help."""
        return bool(np.abs(self.redundant_products).max() < NOISE)


class ReciprocalScrewAnalysis:
    """Appendix B on a serial network: ``redundant`` names the joints left out of J_sub."""

    def __init__(self, net: KinematicNetwork, redundant: Sequence[str]) -> None:
        names = list(net.joint_names)
        unknown = [r for r in redundant if r not in names]
        if unknown:
            raise ValueError(f'unknown redundant joints {unknown}; joints are {names}')
        self.net = net
        self.red = np.array([names.index(r) for r in redundant])
        self.sub = np.array([k for k in range(len(names)) if k not in self.red])
        if self.sub.size != 6:
            raise ValueError(f'J_sub needs 6 joints, {self.sub.size} are left')

    def det_sub(self, q: np.ndarray) -> float | np.ndarray:
        """Det J_sub(q) (eq. B.5): a float for q (n,), an array (...) for a stack (..., n)."""
        d = np.linalg.det(joint_screws(self.net, q)[..., self.sub])
        return float(d) if np.ndim(d) == 0 else d

    def analyse(self, q: np.ndarray, family: str = '') -> SingularPoint:
        """W_recip of J_sub at q (assumed singular) and its products with the redundant screws."""
        S = joint_screws(self.net, q)
        W = reciprocal_wrench(S[:, self.sub])
        return SingularPoint(family, np.asarray(q, float).copy(), W, W @ S[:, self.red],
                             float(np.linalg.svd(S, compute_uv=False)[-1]))

    def roots(self, q: np.ndarray, joint: int, lower: float, upper: float,
              samples: int = 721) -> list[np.ndarray]:
        """Configurations where det J_sub changes sign as joint ``joint`` goes from lower to
        upper, the others fixed at q (sampled at ``samples`` values at once); each root
        refined by Brent's method to 1e-13 rad.
        """
        xs = np.linspace(lower, upper, samples)
        qq = np.tile(np.asarray(q, float), (samples, 1))
        qq[:, joint] = xs
        vals = self.det_sub(qq)
        out = [qq[k].copy() for k in np.flatnonzero(vals == 0.0)]

        def f(x: float) -> float:
            qx = qq[0].copy()
            qx[joint] = x
            return self.det_sub(qx)

        for k in np.flatnonzero(np.sign(vals[:-1]) * np.sign(vals[1:]) < 0):
            root = qq[k].copy()
            root[joint] = refined_root(f, xs[k], xs[k + 1], 1e-13)
            out.append(root)
        return sorted(out, key=lambda r: r[joint])

    def _on_family(self, q: np.ndarray, on: int) -> np.ndarray:
        """The J_sub root through joint ``on`` nearest q[on] (the others as in q)."""
        # the bracket is off-centre so that no sample falls on the root itself
        r = self.roots(q, on, q[on] - 0.2503, q[on] + 0.2497, samples=51)
        if not r:
            raise ValueError(f'J_sub is not singular near joint {on} = {q[on]:.6f}')
        return min(r, key=lambda x: abs(x[on] - q[on]))

    def _product(self, q: np.ndarray, on: int, W_prev: np.ndarray | None
                 ) -> tuple[float, np.ndarray, np.ndarray]:
        """W . $_r on the family at q, the wrench's sign continued from W_prev (an SVD's sign
        is arbitrary); returns (product, W, the singular configuration).
        """
        qs = self._on_family(q, on)
        S = joint_screws(self.net, qs)
        W = reciprocal_wrench(S[:, self.sub])
        if W_prev is not None and W @ W_prev < 0:
            W = -W
        return float(W @ S[:, self.red[0]]), W, qs

    def _product_at(self, x: float, q: np.ndarray, on: int, along: int,
                    W_prev: np.ndarray) -> float:
        """W . $_r on the family through joint ``on`` with joint ``along`` at x."""
        qx = q.copy()
        qx[along] = x
        return self._product(qx, on, W_prev)[0]

    def products_along(self, q: np.ndarray, on: int, along: int, xs: np.ndarray
                       ) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
        """W_recip . $_r along joint ``along`` (values xs, ascending), staying on the family
        through joint ``on`` by continuation outwards from q[along]; the wrench's sign
        continued along the scan. Returns (products, wrenches, joint ``on`` on the family);
        NaN where the family cannot be followed (it leaves through another joint's range).
        """
        q = np.asarray(q, float)
        vals, ons = np.full(len(xs), np.nan), np.full(len(xs), np.nan)
        walls: list = [None] * len(xs)
        k0 = int(np.searchsorted(xs, q[along]))
        W0 = None
        for order in (range(k0, len(xs)), range(k0 - 1, -1, -1)):
            qx, W = q.copy(), W0
            for k in order:
                qx[along] = xs[k]
                try:
                    g, W, qs = self._product(qx, on, W)
                except ValueError:
                    break                        # the family leaves this scan

                qx[on] = qs[on]                  # continue along the family
                vals[k], walls[k], ons[k] = g, W, qs[on]
                if W0 is None:
                    W0 = W
        return vals, walls, ons

    def robot_singularities(self, q: np.ndarray, on: int, along: int, lower: float,
                            upper: float, family: str, samples: int = 361,
                            scan: Optional[tuple] = None
                            ) -> tuple[list[SingularPoint], bool]:
        """Stay where J_sub is singular through joint ``on`` (its root near q[on]) and move joint
        ``along``: where W_recip . $_r (the first redundant joint) changes sign, eq. B.2 holds
        too and the robot is singular (refined by Brent's method to 1e-12 rad in joint
        ``along``). Returns those points and whether the product vanishes along the scan (at
        90 % of the samples or more: where another family crosses, W_recip is not unique) --
        then the whole family is singular for the robot and no point is returned. ``scan``:
        :meth:`products_along`'s answer for these samples, if already made.
        """
        q = np.asarray(q, float)
        xs = np.linspace(lower, upper, samples)
        vals, walls, ons = scan if scan is not None else self.products_along(q, on, along, xs)
        if np.mean(np.abs(vals[np.isfinite(vals)]) < NOISE) >= 0.9:
            return [], True
        out = []
        # sign changes between rounding-level values (where two families meet, W_recip is not
        # unique) are not roots
        real = np.maximum(np.abs(vals[:-1]), np.abs(vals[1:])) > 1e3 * NOISE
        for k in np.flatnonzero((np.sign(vals[:-1]) * np.sign(vals[1:]) < 0) & real):
            qx = q.copy()
            qx[on] = ons[k]
            # the family moves little across one sample: followed from the bracket's start,
            # the wrench's sign continued from there
            qx[along] = refined_root(self._product_at, xs[k], xs[k + 1], 1e-12,
                                     (qx, on, along, walls[k]))
            out.append(self.analyse(self._on_family(qx, on), family))
        return out, False
