"""Kinematic networks as data: bodies, joints, circuits and the Davies constraint matrix.

Seed 001, §4.2-4.3: the circulation law (eq. 4.7-4.10) writes, for every independent circuit,
``sum_j sigma_j xi_j qdot_j = 0`` with ``sigma_j = +1/-1`` the orientation of joint j in the
circuit (Fig. 4.5). Joints are given as in URDF: a parent and a child body, the joint frame's pose
in the parent (``origin``, at joint value 0), the axis in the joint frame, the type R, P or H.
A spanning tree from the root body gives every body a pose; each joint outside the tree (a *cut*)
closes one independent circuit. Each circuit carries a 3P3R (spatial) or PPR (planar) error chain
at its cut (§6.2, eq. 6.6): the closure error ``E = T_cut^-1 T_tree`` (eq. 6.13) is the pose of
the cut joint's frame reached through the tree (the child body's pose carried by the constant
offset fixed at q0) seen from the same frame reached through the cut joint. For a virtual chain
ending on a tool frame, p_e is then the tool position error.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable, Optional, Sequence

import numpy as np

from roboturb_description.model import HELICAL, PRISMATIC, Joint
from roboturb_description.transforms import inv_h, rodrigues_batch

from .screws import cross, pose_error_vector, screws_3p3r, transform_screws

# Rows of a spatial screw (omega; v) kept for a planar network in the xy plane: (omega_z, vx, vy).
PLANAR_ROWS = np.array([2, 3, 4])


def translation(p: Sequence[float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


@dataclass
class Evaluation:
    """Everything the Davies method needs at one configuration (or a stack of them: every
    field then has the stack's leading dimensions).

    T_body: (nb, 4, 4) body poses in the root frame (tree); Xi: (n, 6) current joint screws in the
    root frame; N: (lambda*C, n) constraint matrix (eq. 4.10); qe: (C, lambda) closure error
    vectors (eq. 6.15); Ne: (lambda*C, lambda*C) block-diagonal error-chain screws;
    T_cut: (C, 4, 4) the cut joints' frames (where the error chains sit).
    """

    T_body: np.ndarray
    Xi: np.ndarray
    N: np.ndarray
    qe: np.ndarray
    Ne: np.ndarray
    T_cut: np.ndarray

    def closure_errors(self) -> tuple[np.ndarray, np.ndarray]:
        """Per circuit: position error (m, norm of p_e), orientation error (rad, norm of r_e);
        (..., C) each.
        """
        qe = self.qe
        if qe.shape[-1] == 3:
            return np.linalg.norm(qe[..., 1:], axis=-1), np.abs(qe[..., 0])
        return np.linalg.norm(qe[..., 3:], axis=-1), np.linalg.norm(qe[..., :3], axis=-1)


class KinematicNetwork:
    """A network of bodies and joints with its independent circuits (seed 001, §4.3).

    ``lam`` is the order of the screw system: 6 spatial, 3 planar (xy plane). ``cuts`` names the
    joints that close circuits (default: the joints left out of a breadth-first spanning tree).
    ``q0``: joint values (in ``joint_names`` order) at which every circuit is closed; it fixes the
    constant offset between a cut joint's frame and its child body.
    """

    def __init__(self, joints: Sequence[Joint], root: str, q0: Sequence[float],
                 lam: int = 6, cuts: Optional[Iterable[str]] = None,
                 closure_tol: float = 1e-9) -> None:
        if lam not in (3, 6):
            raise ValueError(f'lam must be 3 (planar) or 6 (spatial), got {lam}')
        self.lam = lam
        self.joints = list(joints)
        self.joint_names = [j.name for j in self.joints]
        if len(set(self.joint_names)) != len(self.joint_names):
            raise ValueError(f'duplicate joint names in {self.joint_names}')
        self.index = {n: i for i, n in enumerate(self.joint_names)}
        bodies = [root]
        for j in self.joints:
            for b in (j.parent, j.child):
                if b not in bodies:
                    bodies.append(b)
        self.bodies = bodies
        self.body_index = {b: i for i, b in enumerate(bodies)}
        self.root = root
        self._build_tree(set(cuts) if cuts is not None else None)
        self._build_circuits()
        n = len(self.joints)
        self.axes = np.array([j.axis for j in self.joints])
        self.origins = np.array([j.origin for j in self.joints])
        self.is_p = np.array([j.kind == PRISMATIC for j in self.joints])
        self.pitch = np.array([j.pitch if j.kind == HELICAL else 0.0 for j in self.joints])
        self.virtual = np.array([j.virtual for j in self.joints])
        self._zeros3 = np.zeros((n, 3))
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (n,):
            raise ValueError(f'q0 must have {n} values (one per joint), got {q0.shape}')
        bi = self.body_index
        self._tree = np.array(self.tree_order, dtype=int)
        self._tree_child = np.array([bi[self.joints[i].child] for i in self.tree_order], int)
        self._cuts = np.array(self.cuts, dtype=int)
        self._cut_parent = np.array([bi[self.joints[i].parent] for i in self.cuts], int)
        self._cut_child = np.array([bi[self.joints[i].child] for i in self.cuts], int)
        # T_child_cutframe: the cut joint's frame on its child body, fixed by the closed q0.
        self.cut_offset_inv = self._cut_offsets_inv(q0)
        self.q0 = q0

    # --- graph -------------------------------------------------------------------------------
    def _build_tree(self, cuts: Optional[set]) -> None:
        parent_joint = {self.root: None}
        order: list[int] = []
        frontier = [self.root]
        remaining = [i for i, j in enumerate(self.joints) if cuts is None or j.name not in cuts]
        while frontier:
            nxt = []
            for body in frontier:
                for i in list(remaining):
                    j = self.joints[i]
                    if j.parent == body and j.child not in parent_joint:
                        parent_joint[j.child] = i
                        order.append(i)
                        remaining.remove(i)
                        nxt.append(j.child)
            frontier = nxt
        missing = [b for b in self.bodies if b not in parent_joint]
        if missing:
            raise ValueError(f'bodies not reachable from root {self.root!r} along joint '
                             f'directions: {missing}')
        tree = set(order)
        self.tree_order = order
        self.cuts = [i for i in range(len(self.joints)) if i not in tree]
        if cuts is not None:
            unknown = cuts - set(self.joint_names)
            if unknown:
                raise ValueError(f'cut joints {sorted(unknown)} are not joints of the network')
        self.parent_joint = parent_joint

    def _path(self, body: str) -> list[int]:
        """Tree joints from the root to body, root first."""
        path = []
        while self.parent_joint[body] is not None:
            i = self.parent_joint[body]
            path.append(i)
            body = self.joints[i].parent
        return path[::-1]

    def _build_circuits(self) -> None:
        n, C = len(self.joints), len(self.cuts)
        sigma = np.zeros((C, n))
        for c, i in enumerate(self.cuts):
            j = self.joints[i]
            for k in self._path(j.child):
                sigma[c, k] += 1.0
            for k in self._path(j.parent):
                sigma[c, k] -= 1.0
            sigma[c, i] -= 1.0
        self.sigma = sigma
        self.circuits = [[self.joint_names[k] for k in np.flatnonzero(row)] for row in sigma]

    # --- evaluation --------------------------------------------------------------------------
    def local_transforms(self, q: np.ndarray) -> np.ndarray:
        """T_parent_child(q) (..., n, 4, 4) for every joint: origin times the joint's
        displacement; q (..., n), leading dimensions a batch of configurations.
        """
        theta = np.where(self.is_p, 0.0, q)
        t = np.where(self.is_p, q, self.pitch * q)
        return self.origins @ rodrigues_batch(self.axes, self._zeros3, theta, t)

    def body_poses(self, q: np.ndarray, L: Optional[np.ndarray] = None) -> np.ndarray:
        """(..., nb, 4, 4) poses of every body in the root frame through the spanning tree;
        q (..., n).
        """
        if L is None:
            L = self.local_transforms(q)
        T = np.empty(L.shape[:-3] + (len(self.bodies), 4, 4))
        T[..., 0, :, :] = np.eye(4)
        bi = self.body_index
        for i in self.tree_order:
            j = self.joints[i]
            T[..., bi[j.child], :, :] = T[..., bi[j.parent], :, :] @ L[..., i, :, :]
        return T

    def _cut_offsets_inv(self, q0: np.ndarray) -> np.ndarray:
        L = self.local_transforms(q0)
        T = self.body_poses(q0, L)
        return inv_h(T[self._cut_child]) @ T[self._cut_parent] @ L[self._cuts]

    def evaluate(self, q: np.ndarray) -> Evaluation:
        """Body poses, current screws, N, closure errors and error-chain screws at q (n,);
        for a stack of configurations q (..., n), every field gains those leading dimensions.
        """
        q = np.asarray(q, dtype=float)
        L = self.local_transforms(q)
        T = self.body_poses(q, L)
        # Each joint's screw is fixed to its child frame (the joint moves along its own axis).
        Tj = np.empty(L.shape)
        Tj[..., self._tree, :, :] = T[..., self._tree_child, :, :]
        Tj[..., self._cuts, :, :] = T[..., self._cut_parent, :, :] @ L[..., self._cuts, :, :]
        R, p = Tj[..., :3, :3], Tj[..., :3, 3]
        w = np.einsum('...nij,nj->...ni', R, self.axes)
        Xi = np.empty(L.shape[:-2] + (6,))
        Xi[..., :3] = np.where(self.is_p[:, None], 0.0, w)
        Xi[..., 3:] = np.where(self.is_p[:, None], w, cross(p, w) + self.pitch[:, None] * w)
        batch, C, lam = q.shape[:-1], len(self.cuts), self.lam
        N6 = self.sigma[:, None, :] * np.swapaxes(Xi, -1, -2)[..., None, :, :]  # (..., C, 6, n)
        T_cut = Tj[..., self._cuts, :, :]
        E = inv_h(T_cut) @ T[..., self._cut_child, :, :] @ self.cut_offset_inv
        qe = pose_error_vector(E)                                               # (..., C, 6)
        Ne6 = transform_screws(T_cut, screws_3p3r(qe))                          # (..., C, 6, 6)
        if lam == 3:
            N6, qe = N6[..., PLANAR_ROWS, :], qe[..., PLANAR_ROWS]
            Ne6 = Ne6[..., PLANAR_ROWS, :][..., PLANAR_ROWS]
        Ne = np.zeros(batch + (lam * C, lam * C))
        for c in range(C):
            Ne[..., c * lam:(c + 1) * lam, c * lam:(c + 1) * lam] = Ne6[..., c, :, :]
        N = N6.reshape(batch + (lam * C, len(self.joints)))
        return Evaluation(T_body=T, Xi=Xi, N=N, qe=qe, Ne=Ne, T_cut=T_cut)

    def pose(self, q: np.ndarray, body: str) -> np.ndarray:
        """Pose (4, 4) of a body in the root frame through the tree."""
        return self.body_poses(np.asarray(q, dtype=float))[self.body_index[body]]

    def columns(self, names: Sequence[str]) -> np.ndarray:
        """Column indices of N for these joint names."""
        try:
            return np.array([self.index[n] for n in names], dtype=int)
        except KeyError as e:
            raise ValueError(f'{e.args[0]!r} is not a joint of the network') from None


class Partition:
    """Primary/secondary split of a network's joints (seed 001, eq. 4.11-4.13).

    ``square`` (default) requires as many secondary joints as constraint rows, as the integration
    needs; a redundant split (square=False) still gives the Jacobian of eq. 4.18.
    """

    def __init__(self, net: KinematicNetwork, primary: Sequence[str],
                 square: bool = True) -> None:
        self.net = net
        self.p = net.columns(primary)
        self.s = np.array([i for i in range(len(net.joints)) if i not in set(self.p)], dtype=int)
        rows = net.lam * len(net.cuts)
        if square and len(self.s) != rows:
            raise ValueError(
                f'N_s must be square: {len(self.s)} secondary joints for {rows} constraint rows '
                f'({len(net.cuts)} circuits of order {net.lam}); primary = {list(primary)}')
        self.secondary_names = [net.joint_names[i] for i in self.s]
        self.primary_names = list(primary)

    def split(self, N: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N_s, N_p); N (..., rows, n)."""
        return N[..., self.s], N[..., self.p]

    def secondary_rates(self, N: np.ndarray, qdot_p: np.ndarray) -> np.ndarray:
        """q_s' = -N_s^-1 N_p q_p' (eq. 4.13), by solving N_s x = N_p q_p'."""
        Ns, Np = self.split(N)
        return -np.linalg.solve(Ns, Np @ qdot_p)

    def jacobian(self, N: np.ndarray) -> np.ndarray:
        """J = -N_p^-1 N_s (eq. 4.18): primary rates from secondary rates; N_p must be square."""
        Ns, Np = self.split(N)
        return -np.linalg.solve(Np, Ns)


def annihilator(N_sp: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    """Rows spanning the left null space of N_sp, so K N_sp = 0 (seed 001, eq. 5.3-5.4).

    Computed from the SVD of N_sp; any such K gives the same extended Jacobian (eq. 5.8).
    """
    U, s, _ = np.linalg.svd(N_sp)
    rank = int(np.sum(s > tol * max(1.0, s[0] if s.size else 1.0)))
    return U[:, rank:].T


def extended_jacobian(N: np.ndarray, primary: np.ndarray, active: np.ndarray,
                      passive: np.ndarray) -> np.ndarray:
    """J = -(K N_p)^-1 K N_sa with K annihilating the passive secondary screws (eq. 5.5-5.8)."""
    K = annihilator(N[:, passive])
    return -np.linalg.solve(K @ N[:, primary], K @ N[:, active])
