"""The IK kernels' bundles passed by reference (numba structrefs): the walls and points the
decision measures (:class:`Walls`) and its scratch (:class:`Work`).

As named tuples of arrays these were flattened by numba into some 150 (walls) and 500 (scratch)
machine words at every compiled call, and every compiled function that held them took and
dropped a reference to each array at each of its exits: numba's compilation of the decision
grew with both, at every level of its calls (bench/README.md: 126-138 s -> 92-112 s from an
empty cache). A structref is one reference; a field reads as a named tuple's (``walls.kind``)
and costs a few nanoseconds. Both are made in compiled code (:func:`roboturb_kernel.new_walls`,
:func:`decision_state.new_work`): the proxy's own constructor, called from Python, would be
compiled again in every process.
"""

from __future__ import annotations

from numba import types
from numba.experimental import structref


class _Fields(types.StructRef):
    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


@structref.register
class WallsType(_Fields):
    """numba's type of :class:`Walls`."""


@structref.register
class WorkType(_Fields):
    """numba's type of :class:`Work`."""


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


WALLS_FIELDS = ('body', 'xyz', 'xyz_b', 'slides', 'radius', 'kind', 'normals', 'offsets',
                'centres', 'root', 'tree', 'distmin')
WORK_FIELDS = ('ws', 'ws_h', 'trial', 'dq', 'D', 'allowed', 'sub', 'flags', 'snaps', 'slot',
               'q2', 'Ns2', 'ws2', 'rail')
structref.define_proxy(Walls, WallsType, list(WALLS_FIELDS))
structref.define_proxy(Work, WorkType, list(WORK_FIELDS))
