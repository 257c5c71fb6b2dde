"""The Roboturb inverse kinematics by the Davies method with virtual chains.

Seed 001, §4.4, §6.3.2, §7.1, §7.3, Fig. 7.7.

Two circuits, each closed by a 3P3R virtual chain and watched by a 3P3R error chain (eq. 6.19):

* circuit 1, the trajectory: the robot's joints 1-7 and a 3P3R chain from the base to the torch
  tip whose six joints are primary and take the path's pose;
* circuit 2, out of collision (§7.1, eq. 7.1): joint 1 and a 3P3R carriage chain whose p_y joint is
  primary, so the rail follows the projection of the tool velocity on the region's long direction;
  when the elbow comes closer than Distmin to the collision plane (Fig. 7.7), circuit 2 becomes a
  3P3R collision chain from the plane's closest point to the elbow, with p_z (the distance) primary
  and held at Distmin (eq. 4.22). In collision mode the free solution is tried again at each
  point (Fig. 7.7), except while the last trial left the elbow so far inside Distmin that, at
  the rate it was changing, it cannot be out yet (at most 4 points are skipped): the exit from
  collision mode may come up to 4 points late, never early.

Joint values are integrated with Euler's update and closure-error control (eq. 6.16), iterated
until every circuit is closed (Algorithm 2).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from roboturb_description.model import Model, roboturb_model
from roboturb_description.scene import Plane, Scene
from roboturb_description.transforms import inv_h, rxyz_angles, rxyz_angles_batch

from . import roboturb_kernel
from .chains import p3r3
from .closure import ClosureSettings
from .network import KinematicNetwork, Partition

MODE_FREE, MODE_COLLISION = 0, 1
MODE_NAMES = {MODE_FREE: 'free', MODE_COLLISION: 'collision'}
CHAIN_JOINTS = ('px', 'py', 'pz', 'rx', 'ry', 'rz')

# Layout of the solver state q (19,): the robot's joints 1-7, the trajectory 3P3R chain
# (px, py, pz, rx, ry, rz) and circuit 2's 3P3R chain (carriage or collision, same order).
N_ROBOT = 7
N_STATE = 19
Q_ROBOT = slice(0, 7)
Q_TRAJ = slice(7, 13)
Q_CHAIN = slice(13, 19)
Q_CHAIN_POS = slice(13, 16)
Q_CHAIN_ROT = slice(16, 19)
I_TRAJ_RY = 11              # the trajectory chain's ry (its representation singularity)
I_CARRIAGE_PY = 14          # circuit 2, free mode: the carriage chain's p_y (eq. 7.1)
I_COLLISION_PZ = 15         # circuit 2, collision mode: the distance p_z (eq. 4.22)


class IKError(RuntimeError):
    """A layer cannot be solved; the message names the layer, the point index and the reason."""

    def __init__(self, reason: str, point: Optional[int] = None, layer: Optional[int] = None):
        self.reason, self.point, self.layer = reason, point, layer
        where = []
        if layer is not None:
            where.append(f'layer {layer}')
        if point is not None:
            where.append(f'point {point}')
        super().__init__(f"{', '.join(where) + ': ' if where else ''}{reason}")


def collision_plane(point, normal, name: str = 'plane') -> Plane:
    """An obstacle plane (a point on it, its normal towards the free side) for the solver."""
    return Plane(name, point, normal)


@dataclass
class SolverSettings:
    """Settings of the Roboturb solver (defaults: seed 001, §6.3.1 and §7)."""

    closure: ClosureSettings = field(default_factory=lambda: ClosureSettings(1.0, 1e-10, 10))
    distmin: float = 0.03           # m, elbow-plane distance that activates the collision chain
    long_direction: np.ndarray = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))
    cond_max: float = 1e7           # condition number of N_s above which a point is singular
    approach_step: float = 0.002    # m (and 0.002 rad x 10) per step from the start pose
    singularity_cos: float = 0.2    # warn when a 3P3R chain's cos(ry) drops below this

    def __post_init__(self) -> None:
        d = np.asarray(self.long_direction, dtype=float).reshape(3)
        if not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
            raise ValueError('long_direction must be a finite non-zero 3-vector')
        self.long_direction = d / np.linalg.norm(d)
        if not (np.isfinite(self.distmin) and self.distmin > 0):
            raise ValueError(f'distmin must be positive, got {self.distmin}')
        if not (np.isfinite(self.cond_max) and self.cond_max > 1):
            raise ValueError(f'cond_max must be > 1, got {self.cond_max}')


@dataclass
class IKResult:
    """A solved path: per point (N) joint positions, velocities and accelerations (N, 7), times,
    closure errors (m and rad, worst circuit), condition number of N_s, mode, elbow distance,
    iterations; plus the mode switches and the warnings.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    closure_pos: np.ndarray
    closure_rot: np.ndarray
    cond: np.ndarray
    mode: np.ndarray
    elbow_distance: np.ndarray
    iterations: np.ndarray
    switches: list[tuple[int, str]]
    warnings: list[str]
    step_ns: np.ndarray            # wall time of each point's solve (ns; 0 for the first)

    @property
    def max_closure(self) -> float:
        return float(max(self.closure_pos.max(initial=0.0), self.closure_rot.max(initial=0.0)))


class RoboturbIK:
    """Inverse kinematics of the Roboturb along a sequence of torch-tip poses."""

    def __init__(self, model: Optional[Model] = None, settings: Optional[SolverSettings] = None,
                 plane: Optional[Plane] = None, scene: Optional[Scene] = None) -> None:
        """Solver for ``model`` (default the Roboturb) with obstacles from ``scene`` (its first
        plane and monitored point; Distmin from the scene) or one ``plane`` watched at the
        model's elbow; neither: free mode only.
        """
        self.model = model or roboturb_model()
        if len(self.model.joints) != N_ROBOT:
            raise ValueError('the Roboturb model must have 7 joints')
        self.settings = settings or SolverSettings()
        m = self.model
        self.robot = KinematicNetwork(m.joints, m.root, np.zeros(N_ROBOT))
        self.bi = self.robot.body_index
        self.tool_body = self.bi[m.tool_parent]
        self.elbow_body = self.bi[m.elbow_body]
        self.T_elbow = m.T_elbow
        self.plane = plane
        if scene is not None:
            self._use_scene(scene)
        self.carriage_body = self.bi[m.joints[0].child]
        lengths = m.data.get('lengths', {})
        self.reach = float(np.hypot(sum(float(lengths.get(k, 0.0)) for k in ('a1', 'a2')),
                                    float(lengths.get('d4', 0.0)))
                           + np.linalg.norm(m.T_tool[:3, 3]))
        self.shoulder = m.joints[1].origin[:3, 3]
        self._kargs = self._kernel_args()

    def _use_scene(self, scene: Scene) -> None:
        if len(scene.planes) > 1 or len(scene.monitored) > 1:
            raise ValueError(f'{scene.source}: this solver watches one point against one plane; '
                             f'the scene has {len(scene.planes)} planes and '
                             f'{len(scene.monitored)} monitored points')
        self.settings.distmin = scene.distmin
        self.plane = scene.planes[0] if scene.planes else None
        if scene.monitored:
            point = scene.monitored[0]
            if point.link not in self.bi:
                raise ValueError(f'{scene.source}: monitored point {point.name!r} is on link '
                                 f'{point.link!r}, which the model does not have')
            self.elbow_body = self.bi[point.link]
            self.T_elbow = np.eye(4)
            self.T_elbow[:3, 3] = point.xyz

    # --- kinematics of the real robot --------------------------------------------------------
    def tool_pose(self, q7: np.ndarray) -> np.ndarray:
        """T_base_torch_tip (4, 4) by forward kinematics."""
        return self.robot.body_poses(np.asarray(q7, float))[self.tool_body] @ self.model.T_tool

    def elbow_point(self, q7: np.ndarray) -> np.ndarray:
        T = self.robot.body_poses(np.asarray(q7, float))[self.elbow_body] @ self.T_elbow
        return T[:3, 3]

    def reference_network(self, q19: np.ndarray, kind: int, T_tb: np.ndarray,
                          T_cb: np.ndarray) -> tuple[KinematicNetwork, Partition]:
        """The generic network (network.py) equal to the compiled one, for checks and studies.

        q19: [robot 7, trajectory chain 6, circuit-2 chain 6]; kind: MODE_FREE or MODE_COLLISION.
        """
        m = self.model
        tj, _ = p3r3('traj_', m.root, m.tool_parent, T_tb)
        if kind == MODE_FREE:
            cj, _ = p3r3('cart_', m.root, m.joints[0].child, T_cb)
            cuts, prim = ['traj_rz', 'cart_rz'], 'cart_py'
        else:
            cj, _ = p3r3('coll_', m.root, m.elbow_body, T_cb)
            cuts, prim = ['traj_rz', 'coll_rz'], 'coll_pz'
        net = KinematicNetwork(m.joints + tj + cj, m.root, q19, cuts=cuts)
        return net, Partition(net, [f'traj_{j}' for j in CHAIN_JOINTS] + [prim])

    @staticmethod
    def _plane_frame(c: np.ndarray, n: np.ndarray, R_elbow: np.ndarray) -> np.ndarray:
        """Collision chain base at c, z = n, x in the plane chosen so that the elbow frame's XYZ
        angles in it keep |cos ry| largest (far from the representation singularity).
        """
        best, T_best = -1.0, None
        for k in range(3):
            for sgn in (1.0, -1.0):
                v = sgn * R_elbow[:, k]
                x = v - (v @ n) * n
                if np.linalg.norm(x) < 1e-6:
                    continue
                x /= np.linalg.norm(x)
                R = np.column_stack([x, np.cross(n, x), n])
                ry = rxyz_angles(R.T @ R_elbow)[1]
                if math.cos(ry) > best:
                    best, T_best = math.cos(ry), R
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = T_best, c
        return T

    # --- the compiled state -------------------------------------------------------------------
    def _kernel_args(self):
        m = self.model
        kinds = np.array([{'R': 0, 'P': 1, 'H': 2}[j.kind] for j in m.joints], dtype=np.int64)
        return (np.ascontiguousarray(self.robot.origins[:, :3, :3]),
                np.ascontiguousarray(self.robot.origins[:, :3, 3]),
                np.ascontiguousarray(self.robot.axes), kinds,
                np.array([j.pitch for j in m.joints], dtype=float))

    # primary joints: the trajectory chain's six and circuit 2's carriage p_y or distance p_z
    _PRIM = {kind: np.array([*range(Q_TRAJ.start, Q_TRAJ.stop), extra], dtype=np.int64)
             for kind, extra in ((MODE_FREE, I_CARRIAGE_PY), (MODE_COLLISION, I_COLLISION_PZ))}
    _SEC = {k: np.array([i for i in range(N_STATE) if i not in set(v)], dtype=np.int64)
            for k, v in _PRIM.items()}
    _EYE4 = np.eye(4)

    def _set_mode(self, st: '_State', kind: int, q7: np.ndarray, B: Optional[np.ndarray]) -> None:
        """Switch circuit 2 to the carriage (free) or collision chain, closed at posture q7."""
        if B is None:
            B = self.robot.body_poses(q7)
            st.B[:] = B
        if kind == MODE_FREE:
            st.T_cb, st.end2, st.T_c2 = self._EYE4, self.carriage_body, self._EYE4
            T_end = B[self.carriage_body]
            st.q[Q_CHAIN_POS] = T_end[:3, 3]
            st.q[Q_CHAIN_ROT] = rxyz_angles(T_end[:3, :3])
        else:
            T_end = B[self.elbow_body] @ self.T_elbow
            n = self.plane.normal
            c = T_end[:3, 3] - self.plane.distance(T_end[:3, 3]) * n
            st.T_cb, st.end2, st.T_c2 = self._plane_frame(c, n, T_end[:3, :3]), \
                self.elbow_body, self.T_elbow
            st.q[Q_CHAIN] = _close_3p3r(st.T_cb, T_end)
        st.kind = kind
        st.q[Q_ROBOT] = q7
        st.prim, st.sec = self._PRIM[kind], self._SEC[kind]

    def _integrate(self, st: '_State', dq_p: np.ndarray) -> tuple[int, int, float, float]:
        c = self.settings.closure
        return roboturb_kernel.integrate(
            st.q, dq_p, st.prim, st.sec, *self._kargs, self.model.T_tool, st.T_tb, st.T_cb,
            st.end2, st.T_c2, c.ke_dt, c.tol, c.max_iter, st.Ns, st.B)

    def _elbow_distance(self, B: np.ndarray) -> float:
        Tb = B[self.elbow_body]
        return self.plane.distance(Tb[:3, :3] @ self.T_elbow[:3, 3] + Tb[:3, 3])

    def solve(self, targets: np.ndarray, t: np.ndarray, q_init: Sequence[float],
              layer: Optional[int] = None) -> IKResult:
        """Joint trajectory through the torch-tip poses ``targets`` (N, 4, 4) at times t (N,).

        Starts from ``q_init`` (7,), moves to the first pose (not recorded), then follows the path.
        Raises IKError (layer, point, reason) when a pose is unreachable, N_s is singular, the
        closure iteration hits its cap or a joint leaves its limits.
        """
        targets = np.asarray(targets, dtype=float)
        t = np.asarray(t, dtype=float)
        n = len(targets)
        if targets.shape != (n, 4, 4) or t.shape != (n,) or n < 2:
            raise IKError(f'need at least 2 poses (N, 4, 4) with N times, got {targets.shape} '
                          f'and {t.shape}', layer=layer)
        bad = np.flatnonzero(~np.isfinite(targets).all(axis=(1, 2)))
        if bad.size:
            raise IKError('target pose is not finite', int(bad[0]), layer)
        bad = np.flatnonzero(np.diff(t) <= 0)
        if bad.size:
            raise IKError('times not strictly increasing', int(bad[0]) + 1, layer)
        self._check_reach(targets, layer)
        q7 = np.asarray(q_init, dtype=float).copy()
        if q7.shape != (7,) or not np.all(np.isfinite(q7)):
            raise IKError(f'initial configuration must be 7 finite values, got {q7.tolist()}',
                          layer=layer)
        st = _State(targets[0])
        st.q[Q_TRAJ] = _close_3p3r(st.T_tb, self.tool_pose(q7))
        self._set_mode(st, MODE_FREE, q7, None)
        warnings: list[str] = []
        switches: list[tuple[int, str]] = []
        goals = _close_3p3r_batch(st.T_tb, targets)
        steps = self._approach_steps(self.tool_pose(q7), targets[0])
        start = st.q[Q_TRAJ].copy()
        delta0 = _wrap_delta(goals[0] - start)
        for k in range(1, steps + 1):
            self._advance(st, start + delta0 * k / steps, None, layer, switches)
        if self.plane is not None and self._elbow_distance(st.B) < self.settings.distmin - 1e-9:
            raise IKError('the elbow is closer than Distmin to the collision plane at the path '
                          'start', 0, layer)
        switches.clear()
        rec_q = np.empty((n, 7))
        rec_cp, rec_cr = np.empty(n), np.empty(n)
        rec_mode = np.empty(n, dtype=np.uint8)
        rec_d = np.full(n, np.nan)
        rec_it = np.zeros(n, dtype=np.int32)
        Ns_stack = np.empty((n, 12, 12))
        rec_ns = np.zeros(n, dtype=np.int64)
        pos = rot = 0.0
        clock = time.perf_counter_ns
        for i in range(n):
            if i > 0:
                t0 = clock()
                rec_it[i], pos, rot = self._advance(st, goals[i], i, layer, switches)
                rec_ns[i] = clock() - t0
            rec_q[i] = st.q[Q_ROBOT]
            rec_cp[i], rec_cr[i] = pos, rot
            rec_mode[i] = st.kind
            if self.plane is not None:
                rec_d[i] = self._elbow_distance(st.B)
            Ns_stack[i] = st.Ns
        self._check_limits(rec_q, layer)
        self._check_representation(st, warnings)
        cond = np.linalg.cond(Ns_stack)
        bad = np.flatnonzero(~(cond <= self.settings.cond_max))
        if bad.size:
            raise IKError(f'N_s singular: condition number {cond[bad[0]]:.3e} above '
                          f'{self.settings.cond_max:.1e}', int(bad[0]), layer)
        qd = np.gradient(rec_q, t, axis=0)
        qdd = np.gradient(qd, t, axis=0)
        return IKResult(t=t.copy(), q=rec_q, qd=qd, qdd=qdd, closure_pos=rec_cp,
                        closure_rot=rec_cr, cond=cond, mode=rec_mode, elbow_distance=rec_d,
                        iterations=rec_it, switches=switches, warnings=warnings,
                        step_ns=rec_ns)

    def _advance(self, st: '_State', goal: np.ndarray, i, layer, switches
                 ) -> tuple[int, float, float]:
        """Move the trajectory chain to ``goal`` (its 6 joint values) following Fig. 7.7.

        ``i`` is None while approaching the first pose (errors then name point 0).
        """
        try:
            return self._advance_mode(st, goal, i, layer, switches)
        except IKError as e:
            if i is None:
                raise IKError(f'{e.reason} while approaching the first pose', 0, layer) from None
            raise

    def _advance_mode(self, st: '_State', goal: np.ndarray, i, layer, switches
                      ) -> tuple[int, float, float]:
        s = self.settings
        dtraj = _wrap_delta(goal - st.q[Q_TRAJ])
        dp = st.T_tb[:3, :3] @ dtraj[:3]            # tool displacement in the base frame
        if self.plane is None:
            status, it, pos, rot = self._integrate(
                st, np.concatenate([dtraj, [s.long_direction @ dp]]))
            if status != roboturb_kernel.OK:
                raise IKError(f'{roboturb_kernel.STATUS_TEXT[status]} after {it} iterations '
                              f'(closure {max(pos, rot):.3e}, free mode)', i, layer)
            return it, pos, rot
        # Fig. 7.7: the free solution first (on scratch buffers), kept if the elbow stays at
        # Distmin or more from the plane; otherwise circuit 2 becomes the collision chain.
        dq_free = np.concatenate([dtraj, [s.long_direction @ dp]])
        if st.kind == MODE_COLLISION and st.skip_free > 0:
            # the last free trial left the elbow so far inside Distmin that, at the rate it
            # was changing, it cannot be out again yet: go on with the collision chain
            st.skip_free -= 1
            status = -1
        else:
            status, it, pos, rot = self._try_free(st, dq_free)
        d_free = self._elbow_distance(st.trial_B) if status == roboturb_kernel.OK else None
        if d_free is not None and d_free >= s.distmin:
            st.last_d_free = None
            if st.kind != MODE_FREE:
                switches.append((i, 'free'))
                st.kind = MODE_FREE
                st.T_cb, st.end2, st.T_c2 = self._EYE4, self.carriage_body, self._EYE4
                st.prim, st.sec = self._PRIM[MODE_FREE], self._SEC[MODE_FREE]
            st.q, st.trial_q = st.trial_q, st.q
            st.Ns, st.trial_Ns = st.trial_Ns, st.Ns
            st.B, st.trial_B = st.trial_B, st.B
            return it, pos, rot
        if status not in (roboturb_kernel.OK, -1) and st.kind == MODE_FREE:
            raise IKError(f'{roboturb_kernel.STATUS_TEXT[status]} after {it} iterations '
                          f'(closure {max(pos, rot):.3e}, free mode)', i, layer)
        if d_free is not None and st.kind == MODE_COLLISION:
            if st.last_d_free is not None:
                rate = abs(d_free - st.last_d_free)
                st.skip_free = int(min(4, 0.5 * (s.distmin - d_free) / max(rate, 1e-12)))
            st.last_d_free = d_free
        if st.kind == MODE_FREE:
            self._set_mode(st, MODE_COLLISION, st.q[:7].copy(), st.B.copy())
            switches.append((i, 'collision'))
            st.skip_free, st.last_d_free = 0, None
        status, it, pos, rot = self._integrate(
            st, np.concatenate([dtraj, [s.distmin - st.q[I_COLLISION_PZ]]]))
        if status != roboturb_kernel.OK:
            raise IKError(f'{roboturb_kernel.STATUS_TEXT[status]} after {it} iterations '
                          f'(closure {max(pos, rot):.3e}, collision mode)', i, layer)
        return it, pos, rot

    def _try_free(self, st: '_State', dq_p: np.ndarray) -> tuple[int, int, float, float]:
        """One free-mode step from the current state into st.trial_* (the state is kept)."""
        q = st.trial_q
        q[:] = st.q
        if st.kind != MODE_FREE:
            # the carriage chain closes on the carriage (a translation along the rail)
            Tc = st.B[self.carriage_body]
            q[Q_CHAIN_POS] = Tc[:3, 3]
            q[Q_CHAIN_ROT] = rxyz_angles(Tc[:3, :3])
        c = self.settings.closure
        return roboturb_kernel.integrate(
            q, dq_p, self._PRIM[MODE_FREE], self._SEC[MODE_FREE], *self._kargs,
            self.model.T_tool, st.T_tb, self._EYE4, self.carriage_body, self._EYE4, c.ke_dt,
            c.tol, c.max_iter, st.trial_Ns, st.trial_B)

    def _approach_steps(self, T0: np.ndarray, T1: np.ndarray) -> int:
        dp = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
        R = T0[:3, :3].T @ T1[:3, :3]
        ang = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2)))
        step = self.settings.approach_step
        return max(1, int(math.ceil(max(dp / step, ang / (10 * step)))))

    def _check_reach(self, targets: np.ndarray, layer) -> None:
        # The rail (y) makes the reach a cylinder about the shoulder's rail-parallel axis.
        d = targets[:, :3, 3] - self.shoulder
        r = np.hypot(d[:, 0], d[:, 2])
        bad = np.flatnonzero(r > self.reach)
        if bad.size:
            k = int(bad[0])
            raise IKError(f'unreachable pose: {r[k]:.3f} m from the shoulder axis, reach is '
                          f'{self.reach:.3f} m', k, layer)
        lim = self.model.limits.get(self.model.joints[0].name)
        if lim is not None:
            y = targets[:, 1, 3]
            bad = np.flatnonzero((y < lim.lower - self.reach) | (y > lim.upper + self.reach))
            if bad.size:
                raise IKError(f'unreachable pose: y = {y[bad[0]]:.3f} m beyond the rail',
                              int(bad[0]), layer)

    def _check_limits(self, q: np.ndarray, layer) -> None:
        for k, j in enumerate(self.model.joints):
            lim = self.model.limits.get(j.name)
            if lim is None:
                continue
            bad = np.flatnonzero((q[:, k] < lim.lower) | (q[:, k] > lim.upper))
            if bad.size:
                i = int(bad[0])
                raise IKError(f'{j.name} = {q[i, k]:.4f} outside its limits '
                              f'[{lim.lower}, {lim.upper}]', i, layer)

    def _check_representation(self, st: '_State', warnings: list[str]) -> None:
        c = math.cos(st.q[I_TRAJ_RY])
        if c < self.settings.singularity_cos:
            warnings.append(f'trajectory 3P3R chain near its representation singularity '
                            f'(cos ry = {c:.3f})')


def _wrap_delta(d: np.ndarray) -> np.ndarray:
    d = d.copy()
    d[3:] = (d[3:] + np.pi) % (2 * np.pi) - np.pi
    return d


def _close_3p3r(T_base: np.ndarray, T_end: np.ndarray) -> np.ndarray:
    """3P3R joint values (px, py, pz, rx, ry, rz) putting the chain's end frame on T_end."""
    T = inv_h(T_base) @ T_end
    return np.array([T[0, 3], T[1, 3], T[2, 3], *rxyz_angles(T[:3, :3])])


def _close_3p3r_batch(T_base: np.ndarray, T_end: np.ndarray) -> np.ndarray:
    """Vectorized :func:`_close_3p3r` for (N, 4, 4) end frames -> (N, 6)."""
    T = inv_h(T_base)[None] @ T_end
    return np.column_stack([T[:, :3, 3], rxyz_angles_batch(T[:, :3, :3])])


class _State:
    """The solver's state: joint values q (N_STATE,) laid out as Q_ROBOT, Q_TRAJ, Q_CHAIN."""

    def __init__(self, T_nominal: np.ndarray) -> None:
        self.q = np.zeros(N_STATE)
        self.T_tb = np.eye(4)
        self.T_tb[:3, :3] = T_nominal[:3, :3]    # angles near 0: far from ry = +-pi/2
        self.kind = MODE_FREE
        self.Ns = np.zeros((12, 12))
        self.B = np.zeros((8, 4, 4))
        # scratch buffers of the free-mode trial (Fig. 7.7), swapped in when it is kept
        self.trial_q = np.zeros(N_STATE)
        self.trial_Ns = np.zeros((12, 12))
        self.trial_B = np.zeros((8, 4, 4))
        self.skip_free = 0                       # collision points before the next free trial
        self.last_d_free: Optional[float] = None


def plane_for_bead(elbow: np.ndarray, bead: np.ndarray, first_bead: int, normal: np.ndarray,
                   distmin: float) -> Plane:
    """A collision plane with the given normal placed so that a free-mode solution's elbow
    points (N, 3), on beads numbered ``bead`` (N,), keep more than Distmin from it on every bead
    before ``first_bead`` and come closer than Distmin on ``first_bead`` (the seed's §7.3 set-up,
    collision control from the 7th bead).
    """
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    h = elbow @ n
    beads = np.unique(bead)
    before = beads[beads < first_bead]
    if before.size == 0 or first_bead not in beads:
        raise ValueError(f'need beads before and at bead {first_bead}, have {beads.tolist()}')
    h_before = min(h[bead == b].min() for b in before)
    h_at = h[bead == first_bead].min()
    if not h_at < h_before:
        raise ValueError(f'the elbow does not come closer along {n.tolist()} on bead '
                         f'{first_bead} than before it')
    threshold = 0.5 * (h_before + h_at)
    return Plane('plane', (threshold - distmin) * n, n)
