"""The Roboturb inverse kinematics by the Davies method with virtual chains.

Seed 001, §4.4, §6.3.2, §7.1, §7.3, Fig. 7.7.

Two circuits, each closed by a 3P3R virtual chain and watched by a 3P3R error chain (eq. 6.19):

* circuit 1, the trajectory: the robot's joints 1-7 and a 3P3R chain from the base to the torch
  tip whose six joints are primary and take the path's pose;
* circuit 2, out of collision (§7.1, eq. 7.1): joint 1 and a 3P3R carriage chain whose p_y joint is
  primary, so the rail follows the projection of the tool velocity on the region's long direction;
  when the elbow comes closer than Distmin to the collision plane (Fig. 7.7), circuit 2 becomes a
  3P3R collision chain from the plane's closest point to the elbow, with p_z (the distance) primary
  and held at Distmin (eq. 4.22). Each point's decision is :func:`decision_kernel.advance`,
  compiled; the layer runs of :mod:`roboturb_kernel` make a path's points in few calls, and
  this class drives them: the approach, smooth activation's look-ahead and its rewinds, the
  records and the checks of the whole path.

Joint values are integrated with Euler's update and closure-error control (eq. 6.16), iterated
until every circuit is closed (Algorithm 2).
"""

from __future__ import annotations

import math
import time
from typing import Optional, Sequence

import numpy as np

from roboturb_description.mesh_tree import wall_tree
from roboturb_description.model import Model, initial_configuration, roboturb_model
from roboturb_description.scene import Plane, Scene, wall_arrays
from roboturb_description.transforms import rxyz_angles
from roboturb_description.volumes import watched_points

from . import collision_kernel, faults, network_kernel, path_checks, roboturb_kernel
from . import decision_state as ds
from .activation import activation_schedule
from .chains import p3r3
from .network import KinematicNetwork, Partition
from .solver_state import (
    CHAIN_JOINTS,
    I_CARRIAGE_PY,
    I_COLLISION2_PZ,
    I_COLLISION_PZ,
    I_ROLL_JOINT,
    I_TRAJ_RY,
    I_TRAJ_RZ,
    MODE_COLLISION,
    MODE_FREE,
    MODE_ROLL,
    MODE_TWO_PAIRS,
    N_ROBOT,
    N_STATE,
    N_STATE_TWO,
    Q_CHAIN_POS,
    Q_CHAIN_ROT,
    Q_ROBOT,
    Q_TRAJ,
    PathRecords,
    SolverState,
    close_3p3r,
    close_3p3r_batch,
    new_snaps,
    wrap_delta,
)
from .solver_types import IKError, IKResult, SolverSettings, collision_plane, condition_numbers
from .structs import Walls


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
        self.radii: list[float] = [0.0]         # per point: the volume it stands for (m)
        # per point: its segment's second end in the body frame (None: a point, not sliding)
        self.ends_b: list[Optional[np.ndarray]] = [None]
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
        self._axis_offset = self.torch_axis_offset()
        self._tool_net = self.new_state(np.eye(4)).net_f     # the tool frame, for FK

    @property
    def two_pairs(self) -> bool:
        """Whether the torch's roll is a second redundant degree (two pairs held at once, a
        point held by the roll): the torch free about an axis off the wrist centre.
        """
        return bool(self.settings.torch_axis_free and self._axis_offset > 1e-3)

    def torch_axis_offset(self) -> float:
        """The torch axis's distance from the wrist centre (m; the point nearest the last three
        joints' axes, at the initial posture): 0 for the straight torch, whose roll about its
        axis is joint 7's alone; a bent one's roll moves the wrist (two pairs can be held).
        """
        B = self.robot.body_poses(np.array(initial_configuration(self.model), dtype=float))
        A, b = np.zeros((3, 3)), np.zeros(3)
        for j in range(N_ROBOT - 3, N_ROBOT):
            w = B[j + 1][:3, :3] @ self.robot.axes[j]
            P = np.eye(3) - np.outer(w, w) / (w @ w)     # off the axis, least squares
            A += P
            b += P @ B[j + 1][:3, 3]
        centre = np.linalg.lstsq(A, b, rcond=None)[0]
        T = B[self.tool_body] @ self.model.T_tool
        r = centre - T[:3, 3]
        return float(np.linalg.norm(r - (r @ T[:3, 2]) * T[:3, 2]))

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
        """Every wall of the scene against every watched point: the monitored points and the
        ends of the link capsules the scene names, each held at Distmin plus its radius (seed
        001 §4.4, §8.2; :func:`roboturb_description.volumes.watched_points`). The solver keeps
        the scene's Distmin plus ``execution_margin`` (settings.distmin).
        """
        self.settings.distmin = scene.distmin + self.settings.execution_margin
        self.walls = scene.walls
        points = watched_points(scene, self.model)
        if points:
            self.points, self.radii, self.ends_b = [], [], []
            for point in points:
                if point.link not in self.bi:
                    raise ValueError(f'{scene.source}: monitored point {point.name!r} is on '
                                     f'link {point.link!r}, which the model does not have')
                T = np.eye(4)
                T[:3, 3] = point.xyz
                self.points.append((point.name, self.bi[point.link], T))
                self.radii.append(point.radius)
                self.ends_b.append(point.xyz_b)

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
        """Signed clearances (P, W) of every watched point to every wall, body poses B (each
        point's distance less its radius; collision_kernel.distances).
        """
        out = np.empty((len(self.points), len(self.walls)))
        collision_kernel.distances(B, self._walls(), out)
        return out

    def _walls(self) -> Walls:
        """The points and walls as the kernels' arrays (structs.Walls): planes by their
        normal and n . point, cylinders by axis, radius and axis point, meshes by their root in
        the meshes' tree; rebuilt when the points, radii, walls or Distmin change.
        """
        key = (tuple(map(id, self.points)), tuple(self.radii), tuple(map(id, self.ends_b)),
               tuple(map(id, self.walls)), float(self.settings.distmin))
        if getattr(self, '_walls_key', None) != key:
            self._walls_key = key
            P = len(self.points)
            xyz = np.array([T[:3, 3] for _, _, T in self.points], dtype=float).reshape(-1, 3)
            ends_b = [e if e is not None else xyz[k] for k, e in enumerate(self.ends_b)]
            root, tree = wall_tree(self.walls)
            points = (np.array([b for _, b, _ in self.points], dtype=np.int64), xyz,
                      np.array(ends_b, dtype=float).reshape(-1, 3),
                      np.array([e is not None for e in self.ends_b], dtype=np.int64).reshape(P),
                      np.array(self.radii, dtype=float).reshape(P))
            self._walls_arrays = roboturb_kernel.new_walls(
                points, wall_arrays(self.walls), root, tree, float(self.settings.distmin))
        return self._walls_arrays

    def self_motion(self, q7: np.ndarray) -> np.ndarray:
        """Velocities (P, 3) of the watched points (a segment's first end) along the arm's
        self-motion (the null space of the 6 x 7 tool Jacobian), per unit rail velocity (finite
        differences; :func:`collision_kernel.self_motion`).
        """
        out = np.empty((len(self.points), 2, 3))
        collision_kernel.self_motion(np.asarray(q7, float), self._kernel_solver(0.0),
                                     self._tool_net, out)
        return out[:, 0]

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
        traj = [f'traj_{j}' for j in CHAIN_JOINTS]
        if self.settings.torch_axis_free:
            traj[-1] = m.joints[I_ROLL_JOINT].name
        return net, Partition(net, traj + [prim])

    # --- the compiled state -------------------------------------------------------------------
    def _kernel_robot(self) -> network_kernel.Robot:
        m = self.model
        kinds = np.array([{'R': 0, 'P': 1, 'H': 2}[j.kind] for j in m.joints], dtype=np.int64)
        return network_kernel.new_robot(self.robot.origins[:, :3, :3],
                                        self.robot.origins[:, :3, 3], self.robot.axes, kinds,
                                        np.array([j.pitch for j in m.joints], dtype=float))

    def attach(self, st: 'SolverState') -> None:
        """Give ``st`` its networks (:class:`network_kernel.Net`): the trajectory chain on the
        tool, and circuit 2 as the carriage chain (free) or a collision chain, whose slot the
        decision fills on activation; where the torch's roll is a second redundant degree, the
        two-pair and the roll's networks (circuit 3 a collision chain; else net_c again).
        """
        nets = []
        ends = {MODE_FREE: [self.carriage_body], MODE_COLLISION: [self.elbow_body],
                MODE_TWO_PAIRS: [self.elbow_body] * 2, MODE_ROLL: [self.carriage_body,
                                                                   self.elbow_body]}
        for kind in (MODE_FREE, MODE_COLLISION, MODE_TWO_PAIRS, MODE_ROLL)[
                :4 if self.two_pairs else 2]:
            n = len(ends[kind])
            nets.append(network_kernel.new_net(
                np.stack((st.T_tb, *[self._EYE4] * n)), np.array([N_ROBOT, *ends[kind]]),
                np.stack((self._T_tool, *[self._EYE4] * n)), *self.partition(kind)))
        st.net_f, st.net_c = nets[0], nets[1]
        st.net_2, st.net_r = nets[-2], nets[-1]

    def new_state(self, T_nominal: np.ndarray) -> 'SolverState':
        """A solver state for this robot and its monitored points, with its networks."""
        st = SolverState(T_nominal, len(self.points))
        self.attach(st)
        return st

    def _kernel_net(self, st: 'SolverState', kind: Optional[int] = None) -> network_kernel.Net:
        """Circuit 2 in mode ``kind`` (default: the state's)."""
        kind = st.kind if kind is None else kind
        return st.net_f if kind == MODE_FREE else st.net_c

    def _kernel_step(self, rail_offset: float) -> network_kernel.Step:
        c, s = self.settings.closure, self.settings
        return network_kernel.Step(float(c.ke_dt), float(c.tol), int(c.max_iter),
                                    s.long_axis,
                                    float(s.rail_return), float(rail_offset))

    def _kernel_solver(self, rail_offset: float) -> roboturb_kernel.Solver:
        return roboturb_kernel.Solver(self._robot, self._kernel_step(rail_offset), self._walls())

    def _schedule(self, st: Optional['SolverState']) -> roboturb_kernel.Schedule:
        """Smooth activation's schedule of ``st`` for the kernels (None or no schedule: off)."""
        if st is None or st.schedule is None:
            return roboturb_kernel.Schedule(False, self._NONE3, 0, self._NONE3)
        return roboturb_kernel.Schedule(True, st.schedule, int(st.scheduled_to), st.d_free)

    def partition(self, kind: int) -> tuple[np.ndarray, np.ndarray]:
        """The primary (7,) and secondary (12,) joints of the state in mode ``kind``: the
        trajectory chain's six and circuit 2's carriage p_y (free) or distance p_z (collision).

        With ``torch_axis_free`` the chain's rz (the roll about the torch axis) is passive and
        its primary slot goes to joint 7, held still (:func:`decision_kernel.free_step`): the
        task is the torch tip and axis (5-D). The default torch lies on joint 7's axis, so the
        roll the 6-D task prescribes is joint 7's alone, and holding joint 7 leaves joints 1-6
        as they were: the second redundant degree moves no link, only stops the wrist's twist.
        A torch bent off that axis keeps N_s regular with joint 7 held; the roll about its
        axis then moves the wrist (studies/bent_torch.py), the self-motion two held pairs
        use: MODE_TWO_PAIRS's state (25,) has circuit 3's chain, its primaries are the
        trajectory chain's five, circuit 3's p_z and circuit 2's p_z, joint 7 secondary (18,);
        MODE_ROLL's the same with circuit 2's carriage p_y (a point held by the roll alone).
        """
        traj = list(range(Q_TRAJ.start, Q_TRAJ.stop))
        if self.settings.torch_axis_free:
            traj[traj.index(I_TRAJ_RZ)] = I_ROLL_JOINT
        last = {MODE_FREE: I_CARRIAGE_PY, MODE_COLLISION: I_COLLISION_PZ,
                MODE_TWO_PAIRS: I_COLLISION_PZ, MODE_ROLL: I_CARRIAGE_PY}[kind]
        if kind in (MODE_TWO_PAIRS, MODE_ROLL):
            traj[traj.index(I_ROLL_JOINT)] = I_COLLISION2_PZ
        prim = np.array([*traj, last], dtype=np.int64)
        size = N_STATE_TWO if kind in (MODE_TWO_PAIRS, MODE_ROLL) else N_STATE
        sec = np.array([i for i in range(size) if i not in set(prim)], dtype=np.int64)
        return prim, sec

    _EYE4 = np.eye(4)
    _NONE3 = np.zeros((0, 0, 0))

    def _set_mode(self, st: 'SolverState', kind: int, q7: np.ndarray, B: Optional[np.ndarray],
                  pair: tuple[int, int] = (0, 0)) -> None:
        """Switch circuit 2 to the carriage (free) or the collision chain of ``pair``
        (monitored point, wall), closed at posture q7 (body poses B, default by FK).
        """
        if st.net_c is None:
            self.attach(st)
        st.q[Q_ROBOT] = q7
        st.B[:] = self.robot.body_poses(q7) if B is None else B
        if kind == MODE_FREE:
            T_end = st.B[self.carriage_body]
            st.q[Q_CHAIN_POS] = T_end[:3, 3]
            st.q[Q_CHAIN_ROT] = rxyz_angles(T_end[:3, :3])
            st.mode.ints[ds.KIND] = MODE_FREE
        else:
            collision_kernel.set_collision(st.state, pair[0], pair[1],
                                           self._kernel_solver(st.rail_offset), st.net_c)
            st.hold(pair)

    def pair_name(self, pair: tuple[int, int]) -> str:
        return f'{self.points[pair[0]][0]} / wall {self.walls[pair[1]].name!r}'

    def solve(self, targets: np.ndarray, t: np.ndarray, q_init: Sequence[float],
              layer: Optional[int] = None) -> IKResult:
        """Joint trajectory through the torch-tip poses ``targets`` (N, 4, 4) at times t (N,).

        Starts from ``q_init`` (7,), moves to the first pose (not recorded), then follows the path.
        Raises IKError (layer, point, reason) when a pose is unreachable, N_s is singular, the
        closure iteration hits its cap or a joint leaves its limits.
        """
        targets, t, q7 = path_checks.checked_inputs(targets, t, q_init, layer)
        path_checks.check_reach(targets, self.shoulder, self.reach, self.model, layer)
        n = len(targets)
        st = self.new_state(targets[0])
        goals = close_3p3r_batch(st.T_tb, targets)
        rec = PathRecords(n, len(self.points), len(self.walls), self.two_pairs)
        self._approach(st, q7, targets[0], goals[0], rec, layer)
        if bool(self.walls) and self.settings.smooth_activation:
            st.schedule = np.full((n, len(self.points), len(self.walls)), -np.inf)
            st.d_free = np.full_like(st.schedule, np.inf)   # free distances known, m
            if st.kind == MODE_FREE:
                st.d_free[0] = rec.D[0]
        snaps: list = [None] * n         # the state before each point (a rewind target)
        hist = new_snaps(n) if self.walls else None
        switches: list[tuple[int, str]] = []
        i = 1
        while i < n:
            j, code, log = self._run(st, goals, i, (rec, hist), self._schedule(st))
            switches += faults.switches(log, self.pair_name)
            if hist is not None:
                snaps[i:j + 1] = [(hist, k) for k in range(i, min(j + 1, n))]
            if code == ds.LOOKAHEAD:
                i = self._schedule_episode(st, snaps, j, t, goals, switches)
            elif code != ds.DONE:
                raise self._fault(code, log, (j, layer), st, rec.Ns[max(0, j - 5):j])
            else:
                i = j
        return self._result(st, t, rec, switches, [], layer)

    def _run(self, st: 'SolverState', goals: np.ndarray, i: int, out: tuple,
             schedule: roboturb_kernel.Schedule) -> tuple[int, int, ds.Log]:
        """Points i, i + 1, ... in few compiled calls, recorded in out = (PathRecords,
        history: a Snap per point, or None: no walls); each point's wall time is its run's
        mean. Without walls, free_run makes the points and a point it cannot (Algorithm 2's
        cap) goes through wall_run (sub-steps). Returns (the point it stopped before or N,
        DONE, LOOKAHEAD or a fault code, the log of the switches and the fault).
        """
        rec, hist = out
        n = len(goals)
        log = ds.new_log(16 * (n - i) + 16)
        solver = self._kernel_solver(st.rail_offset)
        t0 = time.perf_counter_ns()
        if hist is not None:
            j, code = roboturb_kernel.wall_run(i, goals, st.state, st.mode, solver,
                                               st.nets, schedule,
                                               (rec.kernel_records, hist, log))
            rec.ns[i:j] = (time.perf_counter_ns() - t0) // max(j - i, 1)
            return int(j), int(code), log
        code = ds.DONE
        while i < n and code == ds.DONE:
            j, _ = roboturb_kernel.free_run(st.state, goals, i, solver, st.net_f,
                                            rec.kernel_records)
            if j < n:
                j, code = self._one_point(st, goals, j, rec, log)
            rec.mode[i:j] = MODE_FREE
            rec.ns[i:j] = (time.perf_counter_ns() - t0) // max(j - i, 1)
            t0, i = time.perf_counter_ns(), j
        return int(i), int(code), log

    def _one_point(self, st: 'SolverState', goals: np.ndarray, i: int, rec: 'PathRecords',
                   log: ds.Log) -> tuple[int, int]:
        """Point i alone through wall_run (the decision, its sub-steps): (i + 1 or i, code)."""
        j, code = roboturb_kernel.wall_run(
            i, goals[:i + 1], st.state, st.mode, self._kernel_solver(st.rail_offset),
            st.nets, self._schedule(None), (rec.kernel_records, new_snaps(i + 1),
                                                         log))
        return int(j), int(code)

    def _result(self, st: 'SolverState', t: np.ndarray, rec: 'PathRecords', switches: list,
                warnings: list, layer) -> IKResult:
        """The solved path's IKResult, after the checks of the whole path (joint limits, the
        trajectory chain's representation, the condition number of every N_s).
        """
        path_checks.check_limits(rec.q, self.model, layer)
        self._check_representation(st, warnings)
        cond = condition_numbers(rec.Ns)
        three = np.flatnonzero(rec.mode >= MODE_TWO_PAIRS)
        if three.size:
            cond[three] = condition_numbers(rec.Ns2[three])      # the network that made them
        bad = np.flatnonzero(~(cond <= self.settings.cond_max))
        if bad.size:
            raise IKError(f'N_s singular: condition number {cond[bad[0]]:.3e} above '
                          f'{self.settings.cond_max:.1e}', int(bad[0]), layer)
        qd = np.gradient(rec.q, t, axis=0)
        qdd = np.gradient(qd, t, axis=0)
        return IKResult(t=t.copy(), q=rec.q, qd=qd, qdd=qdd, closure_pos=rec.cp,
                        closure_rot=rec.cr, cond=cond, mode=rec.mode, elbow_distance=rec.d,
                        iterations=rec.it, switches=switches, warnings=warnings,
                        step_ns=rec.ns, distances=rec.D, active=rec.pair, active2=rec.pair2,
                        free_distance=rec.dfree, q_free_step=rec.qfree)

    def _fault(self, code: int, log: ds.Log, at: tuple, st: 'SolverState',
               Ns_before: np.ndarray, where: str = '') -> IKError:
        """The IKError of a decision's fault at ``at`` = (point, layer), ``where`` after its
        reason, then N_s's conditioning over the points before (Ns_before (k, 12, 12)) when it
        says the network nears a singular posture.
        """
        e = faults.fault_error(code, log, at, self.pair_name, self.settings.distmin)
        # the (12, 12) N_s of a point held by the roll is the carriage chain's network's
        one_pair = MODE_FREE if st.kind in (MODE_FREE, MODE_ROLL) else MODE_COLLISION
        return IKError(e.reason + where + faults.conditioning(
            code, Ns_before, self.partition(one_pair)[1],
            faults.state_names(self.model.joint_names)), *at)

    def _schedule_episode(self, st: 'SolverState', snaps: list, i: int, t: np.ndarray,
                          goals: np.ndarray, switches: list) -> int:
        """Smooth activation at a point ``i`` whose free step goes inside Distmin: look ahead
        in free mode from the state before it (walls ignored) until the push the pairs need,
        R = max(0, Distmin - d), has been 0 for twice as long as its cover reaches; cover R
        (known so far, the path's) by :func:`activation_schedule`; hold the pairs at d + W
        where W > 0 (Distmin where that is less); rewind to the first point whose schedule
        changed. Returns the point to go on from. Where the look-ahead fails, that point has
        no schedule: Distmin is held as the abrupt switch holds it.
        """
        s = self.settings
        la = self.new_state(st.T_tb)
        la.restore(snaps[i])
        la.rail_offset = st.rail_offset
        la.mode.fixed[:] = st.mode.fixed
        if la.kind != MODE_FREE:
            self._set_mode(la, MODE_FREE, la.q[Q_ROBOT].copy(), la.B.copy())
        la.use_walls = False
        track = np.array([float(i), 0.0])      # the last point with a push, the reach (s)
        k, made = i, False
        while True:
            k, how = roboturb_kernel.lookahead_run(
                k, goals, (t, float(s.activation_accel), made), la.state,
                self._kernel_solver(la.rail_offset), la.net_f, (st.d_free, track))
            if how != roboturb_kernel.LOOKAHEAD_FAILED:
                break
            _, code = self._one_point(la, goals, k, PathRecords(len(t), *st.d_free.shape[1:]),
                                      ds.new_log(16))
            if code != ds.DONE:
                st.scheduled_to = i + 1          # this point goes on with Distmin alone
                st.restore(snaps[i])
                return i
            made = True
        end = min(k + 1, len(t))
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
        st.restore(snaps[first])
        switches[:] = [sw for sw in switches if sw[0] < first]
        return first

    def _approach(self, st: 'SolverState', q7: np.ndarray, T_first: np.ndarray,
                  goal_first: np.ndarray, rec: 'PathRecords', layer) -> None:
        """From q7 to the path's first pose in small steps (their records apart), point 0's
        records from the last; the start must keep every monitored point at Distmin from
        every wall.
        """
        st.q[Q_TRAJ] = close_3p3r(st.T_tb, self.tool_pose(q7))
        self._set_mode(st, MODE_FREE, q7, None)
        st.rail_offset = self._rail_gap(st, 0.0)
        steps = self._approach_steps(self.tool_pose(q7), T_first)
        start = st.q[Q_TRAJ].copy()
        delta0 = wrap_delta(goal_first - start)
        goals = start + delta0 * np.arange(1, steps + 1)[:, None] / steps
        steps_rec = PathRecords(steps, len(self.points), len(self.walls), self.two_pairs)
        hist = new_snaps(steps) if self.walls else None
        j, code, log = self._run(st, goals, 0, (steps_rec, hist), self._schedule(None))
        if code != ds.DONE:
            raise self._fault(code, log, (0, layer), st, steps_rec.Ns[max(0, j - 5):j],
                              ' while approaching the first pose')
        rec.copy_point(steps_rec, 0, steps - 1)
        if self.walls:
            D = self.distances(st.B)
            if D.min() < self.settings.distmin - 1e-9:
                pair = np.unravel_index(int(np.argmin(D)), D.shape)
                raise IKError(f'{self.pair_name(pair)}: {D[pair]:.4f} m at the path start, '
                              f'closer than Distmin ({self.settings.distmin} m)', 0, layer)

    def _rail_gap(self, st: 'SolverState', offset: float) -> float:
        """Where the rail should be minus where it is, m: the tool's position along the long
        direction less ``offset``, less the rail (joint 1).
        """
        p_tool = st.T_tb[:3, :3] @ st.q[Q_TRAJ][:3]
        return float(self.settings.long_axis @ p_tool - offset - st.q[0])

    def _fixed_point(self, st: 'SolverState', point: int) -> bool:
        """Whether the self-motion leaves monitored point ``point`` where it is (a point of the
        spherical wrist or the torch: fixed by the torch pose), found once per path.
        """
        return bool(collision_kernel.is_fixed(point, st.q, st.mode,
                                              self._kernel_solver(st.rail_offset), st.net_f))

    def _approach_steps(self, T0: np.ndarray, T1: np.ndarray) -> int:
        dp = float(np.linalg.norm(T1[:3, 3] - T0[:3, 3]))
        R = T0[:3, :3].T @ T1[:3, :3]
        ang = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1) / 2)))
        step = self.settings.approach_step
        return max(1, int(math.ceil(max(dp / step, ang / (10 * step)))))

    def _check_representation(self, st: 'SolverState', warnings: list[str]) -> None:
        c = math.cos(st.q[I_TRAJ_RY])
        if c < self.settings.singularity_cos:
            warnings.append(f'trajectory 3P3R chain near its representation singularity '
                            f'(cos ry = {c:.3f})')


def load_compiled() -> None:
    """Load the solver's compiled kernels (numba's cache; compiled where it has none) for the
    argument types a solve passes them, built by the solver's own helpers; nothing is solved.
    A node calls this before it spins, so that its first solve does not hold the interpreter
    lock loading them.
    """
    from numba import typeof
    k = roboturb_kernel
    ik = RoboturbIK(plane=collision_plane([0.0, 0.0, 0.0], [1.0, 0.0, 0.0]))
    st = ik.new_state(np.eye(4))
    ik._set_mode(st, MODE_FREE, np.array(ik.model.data['initial'], dtype=float), None)
    n, (P, W) = 2, ik.distances(st.B).shape
    rec = PathRecords(n, P, W).kernel_records
    goals, log = np.zeros((n, 6)), ds.new_log(4)
    solver, nets = ik._kernel_solver(0.0), st.nets
    schedule = ik._schedule(None)
    calls = [
        (k.free_run, (st.state, goals, 0, solver, st.net_f, rec)),
        (k.wall_run, (0, goals, st.state, st.mode, solver, nets, schedule,
                      (rec, new_snaps(n), log))),
        (k.lookahead_run, (0, goals, (np.zeros(n), 1.0, False), st.state, solver, st.net_f,
                           (np.zeros((n, P, W)), np.zeros(2)))),
        (ds.save, (new_snaps(1), 0, st.state, st.mode, st.net_c)),
        (ds.restore, (new_snaps(1), 0, st.state, st.mode, st.net_c)),
        (collision_kernel.set_collision, (st.state, 0, 0, solver, st.net_c)),
        (collision_kernel.self_motion, (st.q, solver, st.net_f, np.empty((P, 2, 3)))),
        (collision_kernel.is_fixed, (0, st.q, st.mode, solver, st.net_f)),
        (network_kernel.serial_body_poses, (np.zeros(N_ROBOT), ik._robot,
                                            np.empty((N_ROBOT + 1, 4, 4)))),
        (collision_kernel.distances, (st.B, solver.walls, np.empty((P, W)))),
    ]
    for kernel, args in calls:
        kernel.compile(tuple(typeof(a) for a in args))
