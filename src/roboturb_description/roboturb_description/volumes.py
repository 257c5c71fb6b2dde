"""The arm's volumes as capsules: a segment a-b fixed in a link's frame and a radius
(ARCHITECTURE.md, "The robot and the cell as data"; data in ``data/roboturb.yaml``, ``volumes``).
No ROS imports.

A capsule is the set of points within ``radius`` of its segment, so its clearance to an
obstacle is the segment's distance minus the radius (:mod:`roboturb_description.distance`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from .model import Model, chain_arrays, number, vector


@dataclass(frozen=True)
class Capsule:
    """A link's volume: segment ends ``a``, ``b`` (3,) in the frame of ``link``, radius (m)."""

    name: str
    link: str
    a: np.ndarray
    b: np.ndarray
    radius: float

    @property
    def length(self) -> float:
        return float(np.linalg.norm(self.b - self.a))


def arm_volumes(model: Model) -> list[Capsule]:
    """The model's capsules (``volumes`` of its data file), validated: known link, finite ends,
    positive radius, unique names. A model without volumes has none.
    """
    links = {model.root} | {j.child for j in model.joints}
    out: list[Capsule] = []
    for k, v in enumerate(model.data.get('volumes') or []):
        where = f'{model.name}: volumes[{k}]'
        if not isinstance(v, dict) or 'link' not in v or 'name' not in v:
            raise ValueError(f'{where}: expected a mapping with name, link, a, b, radius')
        if v['link'] not in links:
            raise ValueError(f'{where}: unknown link {v["link"]!r} (links: {sorted(links)})')
        radius = number(v.get('radius'), f'{where}.radius')
        if not radius > 0:
            raise ValueError(f'{where}.radius must be positive, got {radius}')
        out.append(Capsule(str(v['name']), str(v['link']), vector(v.get('a'), 3, f'{where}.a'),
                           vector(v.get('b'), 3, f'{where}.b'), radius))
    names = [c.name for c in out]
    if len(set(names)) != len(names):
        raise ValueError(f'{model.name}: volume names must be unique, got {names}')
    return out


def capsule_segments(model: Model, capsules: list[Capsule], Q: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The capsules' segment ends in the root frame at each joint sample.

    Q: (m, n) joint positions (m, rad) in the model's joint order. Returns A, B (m, k, 3), m:
    A[i, c] = T_root_link(Q[i]) @ a of capsule c, the link frames by the compiled forward
    kinematics (:func:`kernels.link_frames_into`, the twin of the transform tree that /tf and
    the URDF give) of the model's serial chain (:func:`model.chain_arrays`).
    """
    from .kernels import link_frames_into
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    chain = chain_arrays(model)
    n = len(model.joints)
    # frame n + 0 .. n - 1: the joints' child links; frame n: the root (identity)
    R = np.zeros((len(Q), n + 1, 3, 3))
    p = np.zeros((len(Q), n + 1, 3))
    R[:, n] = np.eye(3)
    for i, q in enumerate(Q):
        link_frames_into(*chain, np.ascontiguousarray(q), R[i, :n], p[i, :n])
    frame = {model.root: n} | {j.child: k for k, j in enumerate(model.joints)}
    k = np.array([frame[c.link] for c in capsules], dtype=np.int64)
    a = np.array([c.a for c in capsules], dtype=float).reshape(-1, 3)
    b = np.array([c.b for c in capsules], dtype=float).reshape(-1, 3)
    Rk, pk = R[:, k], p[:, k]
    return (np.einsum('mcij,cj->mci', Rk, a) + pk, np.einsum('mcij,cj->mci', Rk, b) + pk)


@dataclass(frozen=True)
class WatchedPoint:
    """What an avoider keeps Distmin + radius from every wall: a point of a link (an offset in
    its frame, m) or, where ``xyz_b`` is given, the segment xyz-xyz_b, whose point nearest the
    wall is watched (it slides along the segment as the arm moves); radius: the volume's (0
    for a monitored point).
    """

    name: str
    link: str
    xyz: np.ndarray
    radius: float = 0.0
    xyz_b: Optional[np.ndarray] = None

    @property
    def end_b(self) -> np.ndarray:
        """The segment's second end (the point itself for a point)."""
        return self.xyz if self.xyz_b is None else self.xyz_b


def watched_points(scene, model: Model) -> list[WatchedPoint]:
    """What the IK and the guard keep away from the walls: the scene's monitored points, then
    each capsule the scene's ``links`` names: both its ends (one point for a sphere) in a
    scene of planes and bands, its whole segment in a scene with a post or a mesh.

    Exact: a capsule's clearance to a plane is its nearer end's distance less the radius (the
    distance is affine along the segment), to a band its end's farther from the axis (the
    distance to the axis is convex along it); to a post or a mesh the nearest point can be
    anywhere on it (scene.Scene.slides). Raises ValueError naming an unknown volume.
    """
    volumes = {c.name: c for c in arm_volumes(model)}
    out = [WatchedPoint(m.name, m.link, np.asarray(m.xyz, dtype=float)) for m in scene.monitored]
    for name in scene.links:
        if name not in volumes:
            raise ValueError(f'{scene.source or "scene"}: links names {name!r}, not a volume of '
                             f'the {model.name} (volumes: {", ".join(volumes)})')
        c = volumes[name]
        if c.length > 0 and scene.slides:
            out.append(WatchedPoint(name, c.link, c.a, c.radius, c.b))
            continue
        ends = (('a', c.a), ('b', c.b)) if c.length > 0 else (('centre', c.a),)
        out += [WatchedPoint(f'{name}:{end}', c.link, x, c.radius) for end, x in ends]
    return out
