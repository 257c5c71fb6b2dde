"""Contact with the blade and the wrist force/torque sensor (seed 002, §1; issue: force control).

* :class:`CompliantSurface`: the true surface as a compliant environment acting on the tool tip
  (normal stiffness and damping, Coulomb friction regularized at a small sliding speed), given by
  a signed distance and its normal: a plane here, any surface with the same two functions.
* :class:`WristSensor`: the Maltese-cross transducer of seed 002, Fig. 1: four deflection bars
  (along +x, +y, -x, -y at radius r), each with two strain-gauge pairs measuring the bar's
  bending across it (along z and in the plane), i.e. eight readings w; the wrench is recovered
  by the 6 x 8 calibration matrix C: (F; M) = C w. A bar carries no force along itself, so its
  two readings are the two force components across it; C follows from statics (sum of bar forces
  = F, sum of their moments about the centre = M) and the readings a wrench produces are the
  minimum-norm split s = C^+ W (equal bars); gauge gain, bias and noise are parameters.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Optional

import numpy as np


@dataclass
class PlaneSurface:
    """A plane through ``point`` with unit ``normal`` pointing out of the material (m)."""

    point: np.ndarray
    normal: np.ndarray

    def __post_init__(self) -> None:
        self.point = np.asarray(self.point, float).reshape(3)
        n = np.asarray(self.normal, float).reshape(3)
        if not np.isfinite(n).all() or np.linalg.norm(n) < 1e-12:
            raise ValueError(f'plane normal must be a finite non-zero 3-vector, got {n}')
        self.normal = n / np.linalg.norm(n)

    def signed_distance(self, p: np.ndarray) -> float:
        """Distance of p above the surface (negative inside the material), m."""
        return float(self.normal @ (np.asarray(p, float) - self.point))

    def normal_at(self, p: np.ndarray) -> np.ndarray:
        return self.normal


@dataclass
class CompliantSurface:
    """Normal force k delta + d delta' (delta = penetration > 0, never pulling), tangential
    Coulomb friction mu F_n against the sliding velocity (regularized below ``v_slip`` m/s).
    """

    surface: PlaneSurface
    stiffness: float = 3e4        # N/m
    damping: float = 100.0        # N s/m
    friction: float = 0.3
    v_slip: float = 1e-4          # m/s

    def __post_init__(self) -> None:
        for name in ('stiffness', 'damping', 'friction', 'v_slip'):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f'{name} must be finite and >= 0, got {v}')

    def force_on_tool(self, p: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float]:
        """(force the surface exerts on the tool tip (3,), N; penetration, m) at tip position p
        and velocity v (base frame).
        """
        v = np.asarray(v, float)
        depth = -self.surface.signed_distance(p)
        if depth <= 0.0:
            return np.zeros(3), depth
        n = self.surface.normal_at(p)
        fn = max(0.0, self.stiffness * depth - self.damping * float(n @ v))
        vt = v - (n @ v) * n
        speed = float(np.linalg.norm(vt))
        ft = -self.friction * fn * vt / np.hypot(speed, self.v_slip)
        return fn * n + ft, depth


def maltese_cross_calibration(radius: float) -> np.ndarray:
    """C (6, 8): (F; M) = C w for the readings w = (bar k: across-in-plane, along-z), k = 1..4
    for the bars along +x, +y, -x, -y at ``radius`` m (statics of seed 002, Fig. 1).
    """
    C = np.zeros((6, 8))
    z = np.array([0.0, 0.0, 1.0])
    for k, a in enumerate(np.array([0.0, 0.5, 1.0, 1.5]) * np.pi):
        b = np.array([np.cos(a), np.sin(a), 0.0])           # the bar's direction
        perp = np.cross(z, b)                               # across it, in the plane
        r = radius * b
        for j, d in enumerate((perp, z)):
            C[:3, 2 * k + j] = d
            C[3:, 2 * k + j] = np.cross(r, d)
    return C


@dataclass
class WristSensor:
    """The eight-gauge wrist sensor: readings (V) = gain * C^+ W + bias + noise; the wrench
    reported is C (readings - tare) / gain (tare: the bias measured at rest, :meth:`tare`).
    """

    radius: float = 0.03                  # m, bar length to the gauges
    gain: float = 0.01                    # V per N of bar force
    noise: float = 0.0                    # V, standard deviation per gauge
    bias: np.ndarray = field(default_factory=lambda: np.zeros(8))   # V
    seed: Optional[int] = 0

    def __post_init__(self) -> None:
        self.C = maltese_cross_calibration(self.radius)
        self.C_pinv = np.linalg.pinv(self.C)
        self.bias = np.asarray(self.bias, float).reshape(8)
        self.offset = np.zeros(8)
        self.rng = np.random.default_rng(self.seed)

    def readings(self, wrench: np.ndarray) -> np.ndarray:
        """Gauge voltages (8,) for the wrench (F; M) (6,) at the sensor centre, sensor frame."""
        s = self.gain * (self.C_pinv @ np.asarray(wrench, float)) + self.bias
        if self.noise > 0:
            s = s + self.rng.normal(0.0, self.noise, 8)
        return s

    def tare(self, samples: int = 100) -> None:
        """Measure the offset with no load (the mean of ``samples`` readings)."""
        self.offset = np.mean([self.readings(np.zeros(6)) for _ in range(samples)], axis=0)

    def measure(self, wrench: np.ndarray) -> np.ndarray:
        """The wrench (F; M) the sensor reports (6,)."""
        return self.C @ (self.readings(wrench) - self.offset) / self.gain


def wrench_at(force: np.ndarray, point: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """(F; M) about ``centre`` of a force applied at ``point`` (base frame)."""
    f = np.asarray(force, float)
    return np.concatenate([f, np.cross(np.asarray(point, float) - centre, f)])
