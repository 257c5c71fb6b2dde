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
import os
import time
from typing import Optional, Sequence

import numpy as np

from roboturb_description.model import Model, roboturb_model
from roboturb_description.scene import Plane, Scene
from roboturb_description.transforms import rxyz_angles
from roboturb_msgs_py.pools import LazyPool

from . import network_kernel, roboturb_kernel
from .activation import activation_schedule
from .chains import p3r3
from .network import KinematicNetwork, Partition
from .solver_state import (
    CHAIN_JOINTS,
    I_CARRIAGE_PY,
    I_COLLISION_PZ,
    I_TRAJ_RY,
    MODE_COLLISION,
    MODE_FREE,
    N_ROBOT,
    N_STATE,
    Q_CHAIN,
    Q_CHAIN_POS,
    Q_CHAIN_ROT,
    Q_ROBOT,
    Q_TRAJ,
    PathRecords,
    SolverState,
    WallRecords,
    close_3p3r,
    close_3p3r_batch,
    wrap_delta,
)
from .solver_types import IKError, IKResult, SolverSettings, collision_plane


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
        # the monitored points (name, body index, offset T) and the walls; by default the
        # model's elbow against ``plane``
        self.points: list[tuple[str, int, np.ndarray]] = [('elbow', self.bi[m.elbow_body],
                                                            m.T_elbow)]
        self.walls: list[Plane] = []
        self.plane = plane
        if scene is not None:
            self._use_scene(scene)
        self.carriage_body = self.bi[m.joints[0].child]
        lengths = m.data.get('lengths', {})
        self.reach = float(np.hypot(sum(float(lengths.get(k, 0.0)) for k in ('a1', 'a2')),
                                    float(lengths.get('d4', 0.0)))
                           + np.linalg.norm(m.T_tool[:3, 3]))
        self.shoulder = m.joints[1].origin[:3, 3]
        self._robot = self._kernel_robot()
        self._T_tool = np.ascontiguousarray(self.model.T_tool, dtype=float)

    @property
    def plane(self) -> Optional[Plane]:
        """The first wall (None: free mode only)."""
        return self.walls[0] if self.walls else None

    @plane.setter
    def plane(self, value: Optional[Plane]) -> None:
        self.walls = [] if value is None else [value]

    @property
    def elbow_body(self) -> int:
        return self.points[0][1]

    @property
    def T_elbow(self) -> np.ndarray:
        return self.points[0][2]

    def _use_scene(self, scene: Scene) -> None:
        """Every wall of the scene against every monitored point (seed 001 §4.4, §8.2)."""
        self.settings.distmin = scene.distmin
        self.walls = list(scene.planes)
        if scene.monitored:
            self.points = []
            for point in scene.monitored:
                if point.link not in self.bi:
                    raise ValueError(f'{scene.source}: monitored point {point.name!r} is on '
                                     f'link {point.link!r}, which the model does not have')
                T = np.eye(4)
                T[:3, 3] = point.xyz
                self.points.append((point.name, self.bi[point.link], T))

    # --- kinematics of the real robot --------------------------------------------------------
    def tool_pose(self, q7: np.ndarray) -> np.ndarray:
        """T_base_torch_tip (4, 4) by forward kinematics (the compiled step's)."""
        B = np.empty((N_ROBOT + 1, 4, 4))
        network_kernel.serial_body_poses(np.asarray(q7, float), self._robot, B)
        return B[self.tool_body] @ self.model.T_tool

    def elbow_point(self, q7: np.ndarray) -> np.ndarray:
        T = self.robot.body_poses(np.asarray(q7, float))[self.elbow_body] @ self.T_elbow
        return T[:3, 3]

    def monitored_points(self, q7: np.ndarray) -> np.ndarray:
        """Positions (P, 3) of the monitored points at q7, by forward kinematics."""
        B = self.robot.body_poses(np.asarray(q7, float))
        return np.array([(B[b] @ T)[:3, 3] for _, b, T in self.points])

    def distances(self, B: np.ndarray) -> np.ndarray:
        """Signed distances (P, W) of every monitored point to every wall, body poses B."""
        body, xyz, normals, offsets = self._geometry()
        out = np.empty((len(body), len(offsets)))
        network_kernel.point_wall_distances(B, body, xyz, normals, offsets, out)
        return out

    def _geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The points and walls as arrays: body indices (P,), offsets (P, 3), wall normals
        (W, 3) and n . point (W,); rebuilt when the points or walls change.
        """
        key = (tuple(map(id, self.points)), tuple(map(id, self.walls)))
        if getattr(self, '_geometry_key', None) != key:
            self._geometry_key = key
            self._geometry_arrays = (
                np.array([b for _, b, _ in self.points], dtype=np.int64),
                np.array([T[:3, 3] for _, _, T in self.points], dtype=float).reshape(-1, 3),
                np.array([w.normal for w in self.walls], dtype=float).reshape(-1, 3),
                np.array([w.normal @ w.point for w in self.walls], dtype=float))
        return self._geometry_arrays

    def self_motion(self, q7: np.ndarray, h: float = 1e-6) -> np.ndarray:
        """Velocities (P, 3) of the monitored points along the arm's self-motion (the null
        space of the 6 x 7 tool Jacobian), per unit rail velocity (finite differences).
        """
        q7 = np.asarray(q7, float)
        T0 = self.tool_pose(q7)
        P0 = self.monitored_points(q7)

        def task(q):
            T = self.tool_pose(q)
            dR = T0[:3, :3].T @ T[:3, :3]
            return np.concatenate([T[:3, 3], 0.5 * np.array([dR[2, 1] - dR[1, 2],
                                                             dR[0, 2] - dR[2, 0],
                                                             dR[1, 0] - dR[0, 1]])])
        e0 = task(q7)
        J = np.stack([(task(q7 + h * e) - e0) / h for e in np.eye(7)], axis=1)
        nul = np.linalg.svd(J)[2][-1]
        nul = nul / nul[0] if abs(nul[0]) > 1e-9 else nul
        Jp = np.stack([(self.monitored_points(q7 + h * e) - P0) / h for e in np.eye(7)], axis=2)
        return Jp @ nul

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
    def _kernel_robot(self) -> network_kernel.Robot:
        m = self.model
        kinds = np.array([{'R': 0, 'P': 1, 'H': 2}[j.kind] for j in m.joints], dtype=np.int64)
        return network_kernel.Robot(np.ascontiguousarray(self.robot.origins[:, :3, :3]),
                                     np.ascontiguousarray(self.robot.origins[:, :3, 3]),
                                     np.ascontiguousarray(self.robot.axes), kinds,
                                     np.array([j.pitch for j in m.joints], dtype=float))

    def _kernel_net(self, st: 'SolverState', kind: Optional[int] = None) -> network_kernel.Net:
        """The two circuits as arrays (circuit 2 in mode ``kind``, default: the state's)."""
        kind = st.kind if kind is None else kind
        if kind == MODE_FREE:
            T_cb, end2, T_c2 = self._EYE4, self.carriage_body, self._EYE4
        else:
            T_cb, end2, T_c2 = st.T_cb, st.end2, st.T_c2
        return network_kernel.Net(np.stack((st.T_tb, T_cb)),
                                   np.array([N_ROBOT, end2], dtype=np.int64),
                                   np.stack((self._T_tool, T_c2)), self._PRIM[kind],
                                   self._SEC[kind])

    def _kernel_step(self, st: 'SolverState') -> network_kernel.Step:
        c, s = self.settings.closure, self.settings
        return network_kernel.Step(float(c.ke_dt), float(c.tol), int(c.max_iter),
                                    np.asarray(s.long_direction, dtype=float),
                                    float(s.rail_return), float(st.rail_offset))

    def _kernel_solver(self, st: 'SolverState') -> roboturb_kernel.Solver:
        walls = roboturb_kernel.Walls(*self._geometry(), float(self.settings.distmin))
        return roboturb_kernel.Solver(self._robot, self._kernel_step(st), walls)

    # primary joints: the trajectory chain's six and circuit 2's carriage p_y or distance p_z
    _PRIM = {kind: np.array([*range(Q_TRAJ.start, Q_TRAJ.stop), extra], dtype=np.int64)
             for kind, extra in ((MODE_FREE, I_CARRIAGE_PY), (MODE_COLLISION, I_COLLISION_PZ))}
    _SEC = {k: np.array([i for i in range(N_STATE) if i not in set(v)], dtype=np.int64)
            for k, v in _PRIM.items()}
    _EYE4 = np.eye(4)

    def _set_mode(self, st: 'SolverState', kind: int, q7: np.ndarray, B: Optional[np.ndarray],
                  pair: tuple[int, int] = (0, 0)) -> None:
        """Switch circuit 2 to the carriage (free) or the collision chain of ``pair``
        (monitored point, wall), closed at posture q7.
        """
        if B is None:
            B = self.robot.body_poses(q7)
            st.B[:] = B
        if kind == MODE_FREE:
            st.T_cb, st.end2, st.T_c2 = self._EYE4, self.carriage_body, self._EYE4
            T_end = B[self.carriage_body]
            st.q[Q_CHAIN_POS] = T_end[:3, 3]
            st.q[Q_CHAIN_ROT] = rxyz_angles(T_end[:3, :3])
        else:
            _, body, T_point = self.points[pair[0]]
            wall = self.walls[pair[1]]
            T_end = B[body] @ T_point
            n = wall.normal
            c = T_end[:3, 3] - wall.distance(T_end[:3, 3]) * n
            st.T_cb, st.end2, st.T_c2 = self._plane_frame(c, n, T_end[:3, :3]), body, T_point
            st.q[Q_CHAIN] = close_3p3r(st.T_cb, T_end)
            st.pair = pair
        st.kind = kind
        st.q[Q_ROBOT] = q7

    def _free_run(self, st: 'SolverState', goals: np.ndarray, i: int, rec: 'PathRecords') -> int:
        """Free-mode points i, i + 1, ... in one compiled call (roboturb_kernel.free_run, the
        steps of :meth:`_advance_mode` without walls), recorded in place; returns the point it
        stopped before (its step did not converge; the state is as before it) or N.
        """
        j, _ = roboturb_kernel.free_run((st.q, st.B, st.Ns), goals, i, self._kernel_solver(st),
                                        self._kernel_net(st), rec.kernel_records)
        return int(j)

    def _lookahead_run(self, la: 'SolverState', d_free: np.ndarray, goals: np.ndarray,
                       t: np.ndarray, k: int, track: np.ndarray) -> tuple[int, int]:
        """The look-ahead's free-mode points from k in one compiled call
        (roboturb_kernel.lookahead_run), their distances into d_free (N, P, W).
        """
        j, how = roboturb_kernel.lookahead_run(
            k, goals, t, (la.q, la.B, la.Ns), self._kernel_solver(la), self._kernel_net(la),
            float(self.settings.activation_accel), (d_free, track))
        return int(j), int(how)

    def _wall_run(self, st: 'SolverState', goals: np.ndarray, i: int, rec: 'WallRecords') -> int:
        """Points i, i + 1, ... of a path with walls in one compiled call while the mode stays
        (roboturb_kernel.wall_run: the decisions of :meth:`_advance_mode`), recorded in
        ``rec``; returns the point it stopped before (the state is as before it) or N.
        """
        k = roboturb_kernel
        smooth = st.schedule is not None
        ints = np.array([st.skip_free], dtype=np.int64)
        floats = np.array([np.nan if st.last_d_free is None else st.last_d_free, st.target])
        empty = np.zeros((0, 0, 0))
        schedule = k.Schedule(smooth, st.schedule if smooth else empty, int(st.scheduled_to),
                              st.d_free if smooth else empty)
        nets = (self._kernel_net(st, MODE_FREE), self._kernel_net(st, MODE_COLLISION))
        j, _ = k.wall_run(i, goals, (st.q, st.B, st.Ns),
                          (int(st.kind), np.array(st.pair, dtype=np.int64), ints, floats),
                          self._kernel_solver(st), nets, schedule, rec.kernel_out)
        j = int(j)
        st.skip_free = int(ints[0])
        st.last_d_free = None if math.isnan(floats[0]) else float(floats[0])
        st.target = float(floats[1])
        if j > i:
            # the last point's free trial (Fig. 7.7's D_free), as _advance_mode leaves it
            st.D_free = rec.trial_D[j - 1].copy() if rec.trial_ok[j - 1] else None
            if st.D_free is not None:
                st.q_free = rec.qfree[j - 1].copy()
        return j

    def _integrate(self, st: 'SolverState', dq_p: np.ndarray) -> tuple[int, int, float, float]:
        return network_kernel.integrate(st.q, dq_p, self._robot, self._kernel_net(st),
                                         self._kernel_step(st), st.Ns, st.B)

    def pair_name(self, pair: tuple[int, int]) -> str:
        return f'{self.points[pair[0]][0]} / wall {self.walls[pair[1]].name!r}'

    def solve(self, targets: np.ndarray, t: np.ndarray, q_init: Sequence[float],
              layer: Optional[int] = None) -> IKResult:
        """Joint trajectory through the torch-tip poses ``targets`` (N, 4, 4) at times t (N,).

        Starts from ``q_init`` (7,), moves to the first pose (not recorded), then follows the path.
        Raises IKError (layer, point, reason) when a pose is unreachable, N_s is singular, the
        closure iteration hits its cap or a joint leaves its limits.
        """
        targets, t, q7 = self._checked_inputs(targets, t, q_init, layer)
        n = len(targets)
        st = SolverState(targets[0])
        goals = close_3p3r_batch(st.T_tb, targets)
        warnings: list[str] = []
        switches: list[tuple[int, str]] = []
        self._approach(st, q7, targets[0], goals[0], layer, switches)
        smooth = bool(self.walls) and self.settings.smooth_activation
        if smooth:
            st.schedule = np.full((n, len(self.points), len(self.walls)), -np.inf)
            st.d_free = np.full_like(st.schedule, np.inf)   # free distances known, m
        snaps: list = [None] * n         # the state before each point's step (a rewind target)
        rec = PathRecords(n, len(self.points), len(self.walls))
        wall_rec = WallRecords(n, rec) if self.walls and self.settings.compiled_layer else None
        pos = rot = 0.0
        clock = time.perf_counter_ns
        stop = -1                        # where the compiled run stopped: point by point
        i = 0
        while i < n:
            if self.settings.compiled_layer and i > 0 and i != stop:
                # the stretch in one call; the point it stops before (a mode switch, a
                # look-ahead, a step that did not converge) goes point by point below
                i = stop = self._compiled_stretch(st, goals, i, rec, wall_rec, snaps)
                if i >= n:
                    break
            if i > 0:
                t0 = clock()
                try:
                    rec.it[i], pos, rot = self._advance(st, goals[i], i, layer, switches)
                except _LookAhead:
                    snaps[i] = st.snapshot
                    i = self._schedule_episode(st, snaps, i, t, goals, layer, switches)
                    continue
                rec.ns[i] = clock() - t0
                snaps[i] = st.snapshot
            rec.point(self, st, i, pos, rot)
            i += 1
        return self._result(st, t, rec, switches, warnings, layer)

    def _compiled_stretch(self, st: 'SolverState', goals: np.ndarray, i: int, rec: 'PathRecords',
                          wall_rec: Optional['WallRecords'], snaps: list) -> int:
        """Points i, i + 1, ... in one compiled call (with walls or without); each one's
        wall time is the run's mean. Returns the point the run stopped before, or N.
        """
        t0 = time.perf_counter_ns()
        if wall_rec is not None:
            j = self._wall_run(st, goals, i, wall_rec)
            if st.schedule is not None:
                # (run, point): made into a state only where a rewind needs it
                run = wall_rec.run_state(st)
                snaps[i:j] = [(run, k) for k in range(i, j)]
        else:
            j = self._free_run(st, goals, i, rec)
            rec.mode[i:j] = MODE_FREE
        rec.ns[i:j] = (time.perf_counter_ns() - t0) // max(j - i, 1)
        return j

    def _result(self, st: 'SolverState', t: np.ndarray, rec: 'PathRecords', switches: list,
                warnings: list, layer) -> IKResult:
        """The solved path's IKResult, after the checks of the whole path (joint limits, the
        trajectory chain's representation, the condition number of every N_s).
        """
        self._check_limits(rec.q, layer)
        self._check_representation(st, warnings)
        cond = condition_numbers(rec.Ns)
        bad = np.flatnonzero(~(cond <= self.settings.cond_max))
        if bad.size:
            raise IKError(f'N_s singular: condition number {cond[bad[0]]:.3e} above '
                          f'{self.settings.cond_max:.1e}', int(bad[0]), layer)
        qd = np.gradient(rec.q, t, axis=0)
        qdd = np.gradient(qd, t, axis=0)
        return IKResult(t=t.copy(), q=rec.q, qd=qd, qdd=qdd, closure_pos=rec.cp,
                        closure_rot=rec.cr, cond=cond, mode=rec.mode, elbow_distance=rec.d,
                        iterations=rec.it, switches=switches, warnings=warnings,
                        step_ns=rec.ns, distances=rec.D, active=rec.pair,
                        free_distance=rec.dfree, q_free_step=rec.qfree)

    def _schedule_episode(self, st: 'SolverState', snaps: list, i: int, t: np.ndarray,
                          goals: np.ndarray, layer, switches: list) -> int:
        """Smooth activation at a point ``i`` whose free step goes inside Distmin: look ahead
        in free mode from the state before it (walls ignored) until the push the pairs need,
        R = max(0, Distmin - d), has been 0 for twice as long as its cover reaches; cover R
        (known so far, the path's) by :func:`activation_schedule`; hold the pairs at d + W
        where W > 0 (Distmin where that is less); rewind to the first point whose schedule
        changed. Returns the point to go on from. Where the look-ahead fails, that point has
        no schedule: Distmin is held as the abrupt switch holds it.
        """
        s = self.settings
        la = SolverState(np.eye(4))
        la.restore(snaps[i])
        la.T_tb = st.T_tb
        la.rail_offset, la.fixed = st.rail_offset, st.fixed
        if la.kind != MODE_FREE:
            self._set_mode(la, MODE_FREE, la.q[Q_ROBOT].copy(), la.B.copy())
        la.use_walls = False
        n = len(t)
        track = np.array([float(i), 0.0])      # the last point with a push, the reach (s)
        k = i
        try:
            while k < n:
                if s.compiled_layer:
                    k, how = self._lookahead_run(la, st.d_free, goals, t, k, track)
                    if how != roboturb_kernel.LOOKAHEAD_FAILED:
                        break
                self._advance(la, goals[k], k, layer, [])     # sub-steps, or the error
                st.d_free[k] = self.distances(la.B)
                push = float(np.max(s.distmin - st.d_free[k]))
                if push > 0:
                    track[:] = k, max(track[1], math.sqrt(2.0 * push / s.activation_accel))
                elif t[k] - t[int(track[0])] > 2.0 * track[1]:
                    break
                k += 1
        except IKError:
            st.scheduled_to = i + 1          # this point goes on with Distmin alone
            st.restore(snaps[i])
            return i
        end = min(k + 1, n)
        R = np.maximum(s.distmin - st.d_free[:end], 0.0)
        for p in range(len(self.points)):
            if self._fixed_point(st, p):
                R[:, p, :] = 0.0             # cannot be held: Distmin and its error decide
        W = activation_schedule(t[:end], R, s.activation_accel)
        new = np.where(W > 0, st.d_free[:end] + W, -np.inf)
        changed = np.flatnonzero(np.any(new != st.schedule[:end], axis=(1, 2)))
        st.schedule[:end] = new
        st.scheduled_to = end
        first = max(min(int(changed[0]) if changed.size else i, i), 1)
        scheduled_to = st.scheduled_to
        st.restore(snaps[first])
        st.scheduled_to = scheduled_to
        switches[:] = [sw for sw in switches if sw[0] < first]
        return first

    def _checked_inputs(self, targets, t, q_init, layer
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(targets (N, 4, 4), t (N,), q7 (7,)) as arrays, or IKError naming what is wrong."""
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
        return targets, t, q7

    def _approach(self, st: 'SolverState', q7: np.ndarray, T_first: np.ndarray,
                  goal_first: np.ndarray, layer, switches) -> None:
        """From q7 to the path's first pose in small steps (not recorded); the start must keep
        every monitored point at Distmin from every wall.
        """
        st.q[Q_TRAJ] = close_3p3r(st.T_tb, self.tool_pose(q7))
        self._set_mode(st, MODE_FREE, q7, None)
        st.rail_offset = self._rail_gap(st, 0.0)
        steps = self._approach_steps(self.tool_pose(q7), T_first)
        start = st.q[Q_TRAJ].copy()
        delta0 = wrap_delta(goal_first - start)
        for k in range(1, steps + 1):
            self._advance(st, start + delta0 * k / steps, None, layer, switches)
        if self.walls:
            D = self.distances(st.B)
            if D.min() < self.settings.distmin - 1e-9:
                pair = np.unravel_index(int(np.argmin(D)), D.shape)
                raise IKError(f'{self.pair_name(pair)}: {D[pair]:.4f} m at the path start, '
                              f'closer than Distmin ({self.settings.distmin} m)', 0, layer)
        switches.clear()

    def _advance(self, st: 'SolverState', goal: np.ndarray, i, layer, switches
                 ) -> tuple[int, float, float]:
        """Move the trajectory chain to ``goal`` (its 6 joint values) following Fig. 7.7.

        ``i`` is None while approaching the first pose (errors then name point 0).
        """
        st.snapshot = st.save()
        try:
            try:
                return self._advance_mode(st, goal, i, layer, switches)
            except IKError as e:
                if not e.reason.startswith(network_kernel.STATUS_TEXT[network_kernel.CAP]):
                    raise
                return self._substeps(st, goal, i, layer, switches, e)
        except IKError as e:
            if i is None:
                raise IKError(f'{e.reason} while approaching the first pose', 0, layer) from None
            raise

    def _substeps(self, st: 'SolverState', goal: np.ndarray, i, layer, switches,
                  error: IKError) -> tuple[int, float, float]:
        """The step again from where it started, in 2, 4, then 8 equal parts of the
        trajectory chain's motion: Algorithm 2 converges within its cap on smaller steps (a
        transit, or the first free step out of collision mode, can be too large for 10).
        """
        start = st.snapshot
        for parts in (2, 4, 8):
            st.restore(start)
            delta = wrap_delta(goal - st.q[Q_TRAJ])
            origin = st.q[Q_TRAJ].copy()
            try:
                total = 0
                for k in range(1, parts + 1):
                    st.frac = k / parts
                    it, pos, rot = self._advance_mode(st, origin + delta * k / parts, i, layer,
                                                      switches)
                    total += it
                st.D_free = None          # no free trial of the whole step
                st.frac = 1.0
                return total, pos, rot
            except IKError as e:
                if not e.reason.startswith(network_kernel.STATUS_TEXT[network_kernel.CAP]):
                    raise
                error = e
        raise IKError(f'{error.reason}; also in 8 sub-steps', i, layer)

    def _advance_mode(self, st: 'SolverState', goal: np.ndarray, i, layer, switches
                      ) -> tuple[int, float, float]:
        s = self.settings
        dtraj = wrap_delta(goal - st.q[Q_TRAJ])
        dp = st.T_tb[:3, :3] @ dtraj[:3]            # tool displacement in the base frame
        dq_free = np.concatenate([dtraj, [s.long_direction @ dp
                                          + s.rail_return * self._rail_gap(st, st.rail_offset)]])
        if not self.walls or not st.use_walls:
            status, it, pos, rot = self._integrate(st, dq_free)
            if status != network_kernel.OK:
                raise IKError(f'{network_kernel.STATUS_TEXT[status]} after {it} iterations '
                              f'(closure {max(pos, rot):.3e}, free mode)', i, layer)
            return it, pos, rot
        # Fig. 7.7: the free solution first (on scratch buffers), kept if every monitored point
        # stays at Distmin or more from every wall; otherwise circuit 2 becomes the collision
        # chain of the pair the free step drove deepest (one redundant joint: one chain)
        smooth = st.schedule is not None
        if st.kind == MODE_COLLISION and st.skip_free > 0 and not smooth:
            # the last free trial left the point so far inside Distmin that, at the rate it
            # was changing, it cannot be out again yet: go on with the collision chain
            st.skip_free -= 1
            status = -1
        else:
            status, it, pos, rot = self._try_free(st, dq_free)
        D_free = self.distances(st.trial_B) if status == network_kernel.OK else None
        st.D_free = D_free
        if D_free is not None:
            st.q_free = st.trial_q[Q_ROBOT].copy()
        st.allowed = self._allowed(st, i)
        hold = self._pair_to_hold(st, D_free, i, layer) if D_free is not None else None
        if (smooth and hold is not None and i is not None and i >= st.scheduled_to
                and D_free[hold] < s.distmin and not self._fixed_point(st, hold[0])):
            raise _LookAhead()
        if D_free is not None and hold is not None and smooth and D_free.min() >= s.distmin:
            # smooth activation is a refinement: where its hold does not converge and the free
            # step keeps every point at Distmin, the free step stands
            trial = st.save()
            try:
                return self._hold_in_band(st, dtraj, D_free, hold, i, layer, switches)
            except IKError:
                st.restore(trial)
                hold = None
        if D_free is not None and hold is None:
            self._keep_free_step(st, i, switches)
            return it, pos, rot
        if status not in (network_kernel.OK, -1) and st.kind == MODE_FREE:
            raise IKError(f'{network_kernel.STATUS_TEXT[status]} after {it} iterations '
                          f'(closure {max(pos, rot):.3e}, free mode)', i, layer)
        if D_free is not None and st.kind == MODE_COLLISION and not smooth:
            d_free = D_free[st.pair]
            if st.last_d_free is not None:
                rate = abs(d_free - st.last_d_free)
                st.skip_free = int(min(4, 0.5 * (s.distmin - d_free) / max(rate, 1e-12)))
            st.last_d_free = d_free
        saved = (st.q.copy(), st.B.copy(), st.Ns.copy())
        it, pos, rot = self._activate_and_hold(st, dtraj, D_free, hold, i, layer, switches)
        D = self.distances(st.B)
        D[st.pair] = np.inf
        if D.min() >= s.distmin - 1e-9:
            return it, pos, rot
        return self._hold_other(st, dtraj, D, saved, i, layer, switches)

    def _keep_free_step(self, st: 'SolverState', i, switches) -> None:
        """The free trial becomes the state (circuit 2 back to the carriage chain)."""
        st.last_d_free = None
        if st.kind != MODE_FREE:
            switches.append((i, 'free'))
            st.kind = MODE_FREE
            st.T_cb, st.end2, st.T_c2 = self._EYE4, self.carriage_body, self._EYE4
        st.q, st.trial_q = st.trial_q, st.q
        st.Ns, st.trial_Ns = st.trial_Ns, st.Ns
        st.B, st.trial_B = st.trial_B, st.B

    def _activate_and_hold(self, st: 'SolverState', dtraj: np.ndarray,
                           D_free: Optional[np.ndarray], hold, i, layer,
                           switches) -> tuple[int, float, float]:
        """Out of free mode onto ``hold``'s collision chain if needed, then one held step."""
        if st.kind == MODE_FREE:
            self._activate(st, hold, D_free, i, layer)
            switches.append((i, 'collision'))
            st.skip_free, st.last_d_free = 0, None
        st.target = float(st.allowed[st.pair])
        return self._hold(st, dtraj, i, layer)

    def _hold_other(self, st: 'SolverState', dtraj: np.ndarray, D: np.ndarray, saved: tuple, i,
                    layer, switches) -> tuple[int, float, float]:
        """Another pair is inside Distmin after the held step (distances D, the held pair at
        inf): the step again from ``saved`` holding that one, if that keeps the first.
        """
        s = self.settings
        first = st.pair
        other = np.unravel_index(int(np.argmin(D)), D.shape)
        other = (int(other[0]), int(other[1]))
        D_after = self.distances(st.B)
        st.q[:], st.B[:], st.Ns[:] = saved[0], saved[1], saved[2]
        self._activate(st, other, D_after, i, layer)
        st.target = self.settings.distmin
        it, pos, rot = self._hold(st, dtraj, i, layer)
        D2 = self.distances(st.B)
        if D2[first] < s.distmin - 1e-9:
            raise IKError(f'{self.pair_name(first)} and {self.pair_name(other)} both need the '
                          f'collision chain (holding one leaves the other at '
                          f'{min(D[other], D2[first]):.4f} m < Distmin {s.distmin} m): the arm '
                          'has one redundant joint, so one point can be held at a wall at a time',
                          i, layer)
        switches.append((i, f'collision {self.pair_name(other)}'))
        return it, pos, rot

    def _hold_in_band(self, st: 'SolverState', dtraj: np.ndarray, D_free: np.ndarray,
                      hold: tuple[int, int], i, layer, switches) -> tuple[int, float, float]:
        """The smooth hold of ``hold`` while the free step is still outside Distmin."""
        it, pos, rot = self._activate_and_hold(st, dtraj, D_free, hold, i, layer, switches)
        D = self.distances(st.B)
        if D.min() < self.settings.distmin - 1e-9:
            raise IKError('another pair inside Distmin', i, layer)
        return it, pos, rot

    def _rail_gap(self, st: 'SolverState', offset: float) -> float:
        """Where the rail should be minus where it is, m: the tool's position along the long
        direction less ``offset``, less the rail (joint 1).
        """
        p_tool = st.T_tb[:3, :3] @ st.q[Q_TRAJ][:3]
        return float(self.settings.long_direction @ p_tool - offset - st.q[0])

    def _controllable(self, q7: np.ndarray, pair: tuple[int, int]) -> tuple[bool, np.ndarray]:
        """Whether the self-motion moves the pair's point along the wall's normal; (yes or no,
        the point's self-motion velocity per unit rail).
        """
        v = self.self_motion(q7)[pair[0]]
        n = self.walls[pair[1]].normal
        return abs(n @ v) >= 0.02 * max(1.0, float(np.linalg.norm(v))), v

    def _pair_to_hold(self, st: 'SolverState', D: np.ndarray, i, layer
                      ) -> Optional[tuple[int, int]]:
        """The (point, wall) pair the collision chain should hold after the free step with
        distances D (P, W), or None when the free step stands: the deepest pair inside
        Distmin; else, with smooth activation, the pair its schedule holds at point ``i``
        (the largest W), whether the free step would come closer or stay farther, so that
        the chain's share grows and fades as the schedule does.
        """
        s = self.settings
        if D.min() < s.distmin:
            pair = np.unravel_index(int(np.argmin(D)), D.shape)
            return int(pair[0]), int(pair[1])
        if st.schedule is None or i is None:
            return None
        target = st.allowed
        if not np.any(target > s.distmin):
            return None
        pair = np.unravel_index(int(np.argmax(np.where(np.isfinite(st.schedule[i]),
                                                        st.schedule[i] - D, -np.inf))),
                                D.shape)
        return int(pair[0]), int(pair[1])

    def _allowed(self, st: 'SolverState', i: Optional[int]) -> np.ndarray:
        """The distance (P, W) each (point, wall) pair is to keep after this step, m: Distmin,
        or with smooth activation the schedule's d + W at point ``i`` (in a sub-step, its
        share of the way from the last point's).
        """
        s = self.settings
        if st.schedule is None or i is None:
            return np.full((len(self.points), len(self.walls)), s.distmin)
        target = st.schedule[i]
        if st.frac < 1.0:
            target = st.schedule[i - 1] + st.frac * (target - st.schedule[i - 1])
        return np.maximum(target, s.distmin)

    def _fixed_point(self, st: 'SolverState', point: int) -> bool:
        """Whether the self-motion leaves monitored point ``point`` where it is (a point of the
        spherical wrist or the torch: fixed by the torch pose), found once per path.
        """
        if point not in st.fixed:
            v = self.self_motion(st.q[:7])[point]
            st.fixed[point] = bool(np.linalg.norm(v) < 1e-6)
        return st.fixed[point]

    def _activate(self, st: 'SolverState', pair: tuple[int, int], D: np.ndarray, i, layer) -> None:
        """Circuit 2 becomes the collision chain of ``pair``, after checking that the arm's
        self-motion can move that point along the wall's normal at all.
        """
        q7 = st.q[:7].copy()
        ok, v = self._controllable(q7, pair)
        n = self.walls[pair[1]].normal
        if not ok:
            raise IKError(f'{self.pair_name(pair)}: {D[pair]:.4f} m, closer than Distmin '
                          f'({self.settings.distmin} m), and the arm\'s self-motion moves '
                          f'this point by {np.round(v, 3).tolist()} m per m of rail, '
                          f'{n @ v:.3g} along the wall normal {np.round(n, 3).tolist()}: '
                          'the redundancy cannot hold it there (a point on the spherical '
                          'wrist or the torch is fixed by the torch pose; the elbow moves '
                          'along the rail, not vertically)', i, layer)
        self._set_mode(st, MODE_COLLISION, q7, st.B.copy(), pair)

    def _hold(self, st: 'SolverState', dtraj: np.ndarray, i, layer) -> tuple[int, float, float]:
        """One collision-mode step: the held point's distance p_z driven to st.target; where the
        smooth target above Distmin cannot be reached (a thin margin: the self-motion near its
        end), Distmin itself, as the abrupt switch holds.
        """
        before = (st.q.copy(), st.B.copy(), st.Ns.copy())
        status, it, pos, rot = self._integrate(
            st, np.concatenate([dtraj, [st.target - st.q[I_COLLISION_PZ]]]))
        if status != network_kernel.OK and st.target > self.settings.distmin:
            st.q[:], st.B[:], st.Ns[:] = before
            st.target = self.settings.distmin
            status, it, pos, rot = self._integrate(
                st, np.concatenate([dtraj, [st.target - st.q[I_COLLISION_PZ]]]))
        if status != network_kernel.OK:
            raise IKError(f'{network_kernel.STATUS_TEXT[status]} after {it} iterations '
                          f'(closure {max(pos, rot):.3e}, collision mode, '
                          f'{self.pair_name(st.pair)})', i, layer)
        return it, pos, rot

    def _try_free(self, st: 'SolverState', dq_p: np.ndarray) -> tuple[int, int, float, float]:
        """One free-mode step from the current state into st.trial_* (the state is kept)."""
        q = st.trial_q
        q[:] = st.q
        if st.kind != MODE_FREE:
            # the carriage chain closes on the carriage (a translation along the rail)
            Tc = st.B[self.carriage_body]
            q[Q_CHAIN_POS] = Tc[:3, 3]
            q[Q_CHAIN_ROT] = rxyz_angles(Tc[:3, :3])
        return network_kernel.integrate(q, dq_p, self._robot, self._kernel_net(st, MODE_FREE),
                                         self._kernel_step(st), st.trial_Ns, st.trial_B)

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

    def _check_representation(self, st: 'SolverState', warnings: list[str]) -> None:
        c = math.cos(st.q[I_TRAJ_RY])
        if c < self.settings.singularity_cos:
            warnings.append(f'trajectory 3P3R chain near its representation singularity '
                            f'(cos ry = {c:.3f})')


_COND_WORKERS = max(1, min(os.cpu_count() or 1, 4))
_COND_POOL = LazyPool(_COND_WORKERS, 'ik-cond')


def condition_numbers(Ns: np.ndarray) -> np.ndarray:
    """2-norm condition numbers of the matrices N_s (N, 12, 12), as np.linalg.cond.

    LAPACK's SVD takes ~13 us a 12x12 matrix here, more than the step that made it; numpy
    releases the interpreter lock inside it, so the stack is split over the cores.
    """
    if _COND_WORKERS == 1 or len(Ns) < 256:
        return np.linalg.cond(Ns)
    parts = np.array_split(Ns, _COND_WORKERS)
    return np.concatenate(list(_COND_POOL.get().map(np.linalg.cond, parts)))


class _LookAhead(Exception):
    """A free step goes inside Distmin where smooth activation has no schedule yet."""


def load_compiled() -> None:
    """Load the solver's compiled kernels (numba's cache; compiled where it has none) for the
    argument types a solve passes them, built by the solver's own helpers; nothing is solved.
    A node calls this before it spins, so that its first solve does not hold the interpreter
    lock loading them.
    """
    from numba import typeof
    k = roboturb_kernel
    ik = RoboturbIK(plane=collision_plane([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]))
    st = SolverState(np.eye(4))
    ik._set_mode(st, MODE_FREE, np.array(ik.model.data['initial'], dtype=float), None)
    n, (P, W) = 2, ik.distances(st.B).shape
    rec = PathRecords(n, P, W)
    wall_rec = WallRecords(n, rec)
    goals, state = np.zeros((n, 6)), (st.q, st.B, st.Ns)
    solver, net = ik._kernel_solver(st), ik._kernel_net(st)
    mode = (int(st.kind), np.zeros(2, dtype=np.int64), np.zeros(1, dtype=np.int64), np.zeros(2))
    schedule = k.Schedule(True, np.zeros((n, P, W)), 0, np.zeros((n, P, W)))
    body, xyz, normals, offsets = ik._geometry()
    calls = [
        (k.free_run, (state, goals, 0, solver, net, rec.kernel_records)),
        (k.wall_run, (0, goals, state, mode, solver,
                      (net, ik._kernel_net(st, MODE_COLLISION)), schedule, wall_rec.kernel_out)),
        (k.lookahead_run, (0, goals, np.zeros(n), state, solver, net, 1.0,
                           (schedule.d_free, np.zeros(2)))),
        (network_kernel.integrate, (st.q, np.zeros(7), ik._robot, net, solver.step, st.Ns, st.B)),
        (network_kernel.serial_body_poses, (np.zeros(N_ROBOT), ik._robot,
                                            np.empty((N_ROBOT + 1, 4, 4)))),
        (network_kernel.point_wall_distances, (st.B, body, xyz, normals, offsets,
                                               np.empty((P, W)))),
    ]
    for kernel, args in calls:
        kernel.compile(tuple(typeof(a) for a in args))
