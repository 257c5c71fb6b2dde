"""The driver's bundles of arrays passed by reference (numba structrefs; why, and how one is
made: :mod:`roboturb_description.bundles`): an arm's model (:class:`Arm`), the guard's watched
points and walls (:class:`Watch`), one call of a control loop (:class:`Loop`).
"""

from __future__ import annotations

from numba.experimental import structref

from roboturb_description.bundles import Fields


@structref.register
class ArmType(Fields):
    """numba's type of :class:`Arm`."""


@structref.register
class WatchType(Fields):
    """numba's type of :class:`Watch`."""


@structref.register
class LoopType(Fields):
    """numba's type of :class:`Loop`."""


class Arm(structref.StructRefProxy):
    """An arm of n joints as the compiled dynamics take it (:meth:`dynamics.ArmModel.arrays`):
    joint origins' rotations oR (n, 3, 3) and positions op (n, 3) in the parent links at
    q = 0, axes ax (n, 3) in the joint frames, prismatic flags prism (n,), link masses mass
    (n,), centres of mass com (n, 3) and inertias inertia (n, 3, 3) in the link frames, gravity
    g (3,) in the base frame (SI units). The first four are the kinematics
    (``kernels.link_frames_into``, the guard).
    """


class Watch(structref.StructRefProxy):
    """The guard's watched points and walls (:meth:`guard.GuardGeometry.arrays`, whose
    docstring gives the fields): links, offsets, offsets_b, slides, radius; kind, normals,
    w_off, centres, root; the meshes' tree (a ``mesh_tree.Tree``).
    """


class Loop(structref.StructRefProxy):
    """One call of the driver's control loop (:func:`loop_status.new_loop`; n joints): the
    reference's segments times (S + 1,), coeffs (S, 6, n) and final point (n,); the law: mode
    (the loop's: control_loop.EQ_3_17 ... or contact_loop.POSITION ...), continuous (1: the
    law in every RK4 stage), gains kp, kd, the free-space PD's M0 and the encoders' counts
    (n,); the limits lower, upper, vmax, emax (effort) and tol (path tolerance) (n,); what the
    loop writes: u the last torques, err the largest |e| (n,), F the last force on the tool
    (3,), cstate the contact's [integral, contact seen, lost since, depth, measured normal
    force]; the contact: tool [tip, torch axis] (6,) in the last link, the surface's field
    (16,) and heights H (rows, cols), env [k, d, mu, v_slip], force (10,) and imp (18,) (as
    contact_loop.run_contact_steps' docstring); the protective stop's stop [margin, distance,
    pair, clearance left] (4,) and reach (n,) (:func:`loop_status.guard_status`); scratch: the
    reference qr, vr, ar and measured joints qm (n,), the tip Jacobians Jp, J6, Jr (6, n), the
    link frames Rg (n, 3, 3), pg (n, 3).
    """


ARM_FIELDS = ('oR', 'op', 'ax', 'prism', 'mass', 'com', 'inertia', 'g')
WATCH_FIELDS = ('links', 'offsets', 'offsets_b', 'slides', 'radius', 'kind', 'normals', 'w_off',
                'centres', 'root', 'tree')
LOOP_FIELDS = ('times', 'coeffs', 'final', 'mode', 'continuous', 'kp', 'kd', 'M0', 'counts',
               'lower', 'upper', 'vmax', 'emax', 'tol', 'u', 'err', 'F', 'cstate', 'tool',
               'field', 'H', 'env', 'force', 'imp', 'stop', 'reach', 'qr', 'vr', 'ar', 'qm',
               'Jp', 'J6', 'Jr', 'Rg', 'pg')
structref.define_proxy(Arm, ArmType, list(ARM_FIELDS))
structref.define_proxy(Watch, WatchType, list(WATCH_FIELDS))
structref.define_proxy(Loop, LoopType, list(LOOP_FIELDS))
