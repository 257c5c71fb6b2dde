"""What the Roboturb solver takes and gives: its settings, a solved path, the error that names
where a path cannot be solved (seed 001, §6.3.1, §7).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields
from typing import Optional

import numpy as np

from roboturb_description.scene import DISTMIN_DEFAULT, Plane
from roboturb_msgs_py.params import param
from roboturb_msgs_py.pools import LazyPool

from .closure import ClosureSettings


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


def _nonzero3(v) -> Optional[str]:
    return None if np.linalg.norm(v) > 1e-9 else 'vector must be non-zero'


@dataclass
class SolverSettings:
    """Settings of the Roboturb solver (defaults: seed 001, §6.3.1 and §7).

    The fields declared with ``param`` are also the IK node's parameters (its settings extend
    this class), declared here once with their description and range.
    """

    ke_dt: float = param(1.0, 'closure gain K_e times dt (1 = K_e = I/dt, eq. 6.16)',
                         1e-3, 1.999)
    closure_tolerance: float = param(1e-10, 'closure tolerance eps_f (Algorithm 2), m and rad',
                                     1e-15, 1e-3)
    max_iterations: int = param(10, 'iteration cap of Algorithm 2 per point', 1, 1000)
    cond_max: float = param(1e7, 'largest accepted condition number of N_s', 10.0, 1e15)
    # out of collision the rail follows the tool along this direction (eq. 7.1) and, after
    # collision control moved it, returns to the tool's offset at the path start by
    # rail_return per point
    long_direction: tuple = param((0.0, 1.0, 0.0), "the region's long direction: the rail "
                                  'follows the tool along it (eq. 7.1)', -1.0, 1.0, 3, _nonzero3)
    # smooth activation (§8.3's remedy; False: the thesis's abrupt switch). The path is known
    # before it is welded, so the activation looks ahead: a free-mode pass gives each (point,
    # wall) pair's free distance d and the push it needs, R = max(0, Distmin - d); a smooth
    # cover W >= R (activation_schedule: its second derivative within about
    # 2 activation_accel) starts before R does, and the collision chain holds the pair at
    # d + W, so its contribution grows and fades without a jump. Distmin is held as the
    # abrupt switch does wherever the solution still reaches it.
    smooth_activation: bool = param(True, 'smooth activation: the collision chain holds a '
                                    'point on a smooth schedule planned from a free-mode '
                                    'look-ahead (false: the thesis\'s abrupt switch)')
    activation_accel: float = param(0.05, 'smooth activation: the curvature of the schedule '
                                    '(about half the largest acceleration it adds to a '
                                    'point\'s distance from a wall), m/s^2', 1e-3, 100.0)
    torch_axis_free: bool = param(True, 'the torch is symmetric about its axis: the task is '
                                  'the tip and the axis (5-D), the roll passive and joint 7 '
                                  'held still (false: the 6-D pose, the tool\'s x on the '
                                  'welding direction, as the thesis)')
    # the driver tracks the held tubes to about 0.3 mm in the default cell (README); 1 mm
    # keeps the executed motion at Distmin there
    execution_margin: float = param(0.001, 'kept beyond the scene\'s Distmin, room for the '
                                    'driver\'s tracking so that the executed motion keeps '
                                    'Distmin, m', 0.0, 0.01)
    distmin: float = DISTMIN_DEFAULT  # m, the clearance that activates the collision chain
    approach_step: float = 0.002    # m (and 0.002 rad x 10) per step from the start pose
    singularity_cos: float = 0.2    # warn when a 3P3R chain's cos(ry) drops below this
    rail_return: float = 0.05

    def __post_init__(self) -> None:
        d = np.asarray(self.long_direction, dtype=float).reshape(3)
        if not np.all(np.isfinite(d)) or np.linalg.norm(d) < 1e-9:
            raise ValueError('long_direction must be a finite non-zero 3-vector')
        self.long_direction = tuple(float(v) for v in d)
        _checked = self.closure    # ClosureSettings checks the gain and the stopping rule
        if not (np.isfinite(self.distmin) and self.distmin > 0):
            raise ValueError(f'distmin must be positive, got {self.distmin}')
        if not (np.isfinite(self.activation_accel) and self.activation_accel > 0):
            raise ValueError(f'activation_accel must be positive, got {self.activation_accel}')
        if not (np.isfinite(self.cond_max) and self.cond_max > 1):
            raise ValueError(f'cond_max must be > 1, got {self.cond_max}')

    @property
    def closure(self) -> ClosureSettings:
        """Algorithm 2's gain and stopping rule."""
        return ClosureSettings(self.ke_dt, self.closure_tolerance, self.max_iterations)

    @property
    def long_axis(self) -> np.ndarray:
        """long_direction as a unit vector (3,)."""
        d = np.asarray(self.long_direction, dtype=float)
        return d / np.linalg.norm(d)

    def solver_settings(self) -> 'SolverSettings':
        """These settings as the solver's own (a copy without a subclass's fields)."""
        return SolverSettings(**{f.name: getattr(self, f.name) for f in fields(SolverSettings)})


@dataclass
class IKResult:
    """A solved path: per point (N) joint positions, velocities and accelerations (N, 7), times,
    closure errors (m and rad, worst circuit), condition number of N_s (the network that made
    the point: 12 x 12, or 18 x 18 with two pairs held), mode (0 free, 1 one pair held, 2 two),
    elbow distance,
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
    distances: Optional[np.ndarray] = None   # (N, P, W) monitored point to wall, m
    active: Optional[np.ndarray] = None      # (N, 2) (point, wall) held in collision mode; -1
    active2: Optional[np.ndarray] = None     # (N, 2) the second pair held with it; -1
    # (N,) in collision mode, the held pair's distance after the free-mode trial of the step
    # into the point (Fig. 7.7): what the collision chain changed is the distance less this;
    # NaN elsewhere (free mode, skipped trials, sub-steps)
    free_distance: Optional[np.ndarray] = None
    # (N, 7) the joints the free-mode trial of the step into each point reached (Fig. 7.7),
    # where one was made: q less this is what the collision chain added; NaN elsewhere
    q_free_step: Optional[np.ndarray] = None

    @property
    def max_closure(self) -> float:
        return float(max(self.closure_pos.max(initial=0.0), self.closure_rot.max(initial=0.0)))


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
