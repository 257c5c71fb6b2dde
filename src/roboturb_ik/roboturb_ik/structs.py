"""The IK kernels' bundles of arrays passed by reference (numba structrefs): the walls and
points the decision measures (:class:`Walls`), its scratch (:class:`Work`), the robot
(:class:`Robot`), a network (:class:`Net`) and Algorithm 2's scratch (:class:`Scratch`), the
decision's mode (:class:`Mode`), snapshots (:class:`Snap`) and log (:class:`Log`), a layer's
records (:class:`Records`).

Why a structref, and how one is made: :mod:`roboturb_description.bundles`.
"""

from __future__ import annotations

from numba.experimental import structref

from roboturb_description.bundles import Fields


@structref.register
class WallsType(Fields):
    """numba's type of :class:`Walls`."""


@structref.register
class WorkType(Fields):
    """numba's type of :class:`Work`."""


@structref.register
class RobotType(Fields):
    """numba's type of :class:`Robot`."""


@structref.register
class ModeType(Fields):
    """numba's type of :class:`Mode`."""


@structref.register
class LogType(Fields):
    """numba's type of :class:`Log`."""


@structref.register
class SnapType(Fields):
    """numba's type of :class:`Snap`."""


@structref.register
class RecordsType(Fields):
    """numba's type of :class:`Records`."""


@structref.register
class NetType(Fields):
    """numba's type of :class:`Net`."""


@structref.register
class ScratchType(Fields):
    """numba's type of :class:`Scratch`."""


class Walls(structref.StructRefProxy):
    """The watched points: body indices (P,), offsets xyz (P, 3), second ends xyz_b (P, 3),
    slides (P,) 1 where the point slides along xyz - xyz_b, radius (P,); the walls as
    scene.wall_arrays gives them: kind (W,), normals (W, 3: a plane's normal, a cylinder's
    axis), offsets (W,: n . point, or the radius), centres (W, 3: a point of the plane or of
    the axis), and root (W,): a mesh's root in the meshes' tree (a mesh_tree.Tree); distmin (m).
    """


class Work(structref.StructRefProxy):
    """The scratch of one layer's decisions (:func:`decision_state.new_work`): the workspaces
    of the free and the held network (ws, ws_h), the free trial (q, B, Ns, its distances
    (P, W)), the step dq (7,), distances D and allowed (P, W), the sub-steps' goal, origin and
    delta sub (3, 6), the flags (decision_state.TRIAL_AT_Q ...), three decision_state.Snap
    slots and their indices as an array (a literal index would compile save and restore once
    more); the two-pair (or roll) network's state q2 (25,: the state's 19 and circuit 3's
    chain), N_s (18, 18) and workspace ws2; the free step's carriage p_y step rail (1,), for
    the roll's hold.
    """


class Robot(structref.StructRefProxy):
    """The serial robot: joint origins' rotations Ro (n, 3, 3) and positions o (n, 3), axes ax
    (n, 3) in the joint frames, kinds (n,) (0 R, 1 P, 2 H), pitches (n,). Made by
    :func:`network_kernel.new_robot`.
    """


class Mode(structref.StructRefProxy):
    """The decision's mode (decision_state's docstring: ints (7,), floats (3,), fixed (P,)).
    Made by :func:`decision_state.new_mode`.
    """


class Log(structref.StructRefProxy):
    """The decision's switches events (E, 4) and their count (1,), and the figures of a fault
    (16,) (decision_state's docstring). Made by :func:`decision_state.new_log`.
    """


class Snap(structref.StructRefProxy):
    """K copies of the state a step changes (decision_state.new_snaps): q (K, m), B (K, bodies,
    4, 4), Ns (K, rows, rows), circuit 2's collision chain (base frame T_cb (K, 4, 4), end body
    end (K,), end frame T_end (K, 4, 4)) and the mode's ints (K, 7) and floats (K, 3).
    """


class Records(structref.StructRefProxy):
    """A solved layer's per-point records, N points (roboturb_kernel.new_records, of
    solver_state.PathRecords' arrays): joints q (N, 7), closure errors cp, cr (N,), iterations
    it (N,), mode (N,), N_s (N, 12, 12), distances D (N, P, W) and d (N,), the held pair (N, 2),
    the free trial's distance dfree (N,) and joints qfree (N, 7), the second held pair pair2
    (N, 2) and the two-pair network's N_s Ns2 (N2, 18, 18: N2 = N where two pairs can be held,
    else 0).
    """


class Net(structref.StructRefProxy):
    """A network of C circuits (seed 001, eq. 4.22, 7.1): circuit c's virtual chain from the
    fixed frame T_base[c] (C, 4, 4) to the frame T_end[c] (C, 4, 4) on robot body end[c] (C,)
    (body j + 1 is joint j's child; circuit 0 is the trajectory chain, on the tool frame of the
    last body); the primary prim and secondary sec (6 C,) joints of the state. Made by
    :func:`network_kernel.new_net`, which also gives Python the same arrays as attributes.
    """


class Scratch(structref.StructRefProxy):
    """Algorithm 2's scratch for a state of m joints and rows = 6 C constraint rows
    (:func:`network_kernel.workspace`): N (rows, m), qe (rows,), Ne (rows, rows), four 4x4
    matrices L, C, F, E, the elimination's buffer LU (rows * rows,) and pivots piv (rows,), the
    right-hand side rhs and the secondary step dq_s (rows,).
    """


WALLS_FIELDS = ('body', 'xyz', 'xyz_b', 'slides', 'radius', 'kind', 'normals', 'offsets',
                'centres', 'root', 'tree', 'distmin')
WORK_FIELDS = ('ws', 'ws_h', 'trial', 'dq', 'D', 'allowed', 'sub', 'flags', 'snaps', 'slot',
               'q2', 'Ns2', 'ws2', 'rail')
SNAP_FIELDS = ('q', 'B', 'Ns', 'T_cb', 'end', 'T_end', 'ints', 'floats')
RECORDS_FIELDS = ('q', 'cp', 'cr', 'it', 'mode', 'Ns', 'D', 'd', 'pair', 'dfree', 'qfree',
                  'pair2', 'Ns2')
MODE_FIELDS = ('ints', 'floats', 'fixed')
LOG_FIELDS = ('events', 'count', 'fault')
ROBOT_FIELDS = ('Ro', 'o', 'ax', 'kind', 'pitch')
NET_FIELDS = ('T_base', 'end', 'T_end', 'prim', 'sec')
SCRATCH_FIELDS = ('N', 'qe', 'Ne', 'L', 'C', 'F', 'E', 'LU', 'piv', 'rhs', 'dq_s')
structref.define_proxy(Walls, WallsType, list(WALLS_FIELDS))
structref.define_proxy(Snap, SnapType, list(SNAP_FIELDS))
structref.define_proxy(Records, RecordsType, list(RECORDS_FIELDS))
structref.define_proxy(Mode, ModeType, list(MODE_FIELDS))
structref.define_proxy(Log, LogType, list(LOG_FIELDS))
structref.define_proxy(Robot, RobotType, list(ROBOT_FIELDS))
structref.define_proxy(Net, NetType, list(NET_FIELDS))
structref.define_proxy(Scratch, ScratchType, list(SCRATCH_FIELDS))
structref.define_proxy(Work, WorkType, list(WORK_FIELDS))
