"""Whether the driver's control law can hold the arm: the stability of its sampled error
dynamics (seed 000, eq. 3.17-3.20), decided before the law may act. No ROS.

Each law makes a joint's error a double integrator under a PD, e'' = -a e - b e' (eq. 3.17:
a = (1 + eps) kp, b = (1 + eps) kd with the controller's masses (1 + eps) x the plant's, since
D* = (1 + eps) D; the PD with gravity compensation: the same with its diagonal D*_jj / D_jj;
eq. 3.20, the PD outside D: a = kp / D_jj, b = kd / D_jj at the current posture). The digital
controller holds its torque over a control period dt (zero-order hold), so the error advances
by x+ = Phi x with

    Phi = [[1 - a dt^2 / 2, dt - b dt^2 / 2], [-a dt, 1 - b dt]],

and an ideal continuous-time controller integrated by RK4 by the RK4 polynomial of
dt [[0, 1], [-a, -b]]. The law holds the arm only where every joint's spectral radius is below
one; at one or above, a count of encoder noise grows (kp = 1e6 at 1 kHz, or eq. 3.20 with
gains meant for eq. 3.17, drove the idle arm past its limits before the brakes existed).
"""

from __future__ import annotations

from typing import Optional

import numpy as np

RADIUS_MAX = 1.0 - 1e-9          # asymptotically stable, with a hair of margin


def spectral_radius(a: np.ndarray, b: np.ndarray, dt: float, continuous: bool = False
                    ) -> np.ndarray:
    """Largest |eigenvalue| (n,) of the sampled error dynamics e'' = -a e - b e' per joint."""
    a = np.atleast_1d(np.asarray(a, float))
    b = np.atleast_1d(np.asarray(b, float))
    if continuous:
        A = np.zeros((len(a), 2, 2))
        A[:, 0, 1] = 1.0
        A[:, 1, 0], A[:, 1, 1] = -a, -b
        Z = dt * A
        eye = np.eye(2)
        Z2 = Z @ Z
        Phi = eye + Z + Z2 / 2 + Z2 @ Z / 6 + Z2 @ Z2 / 24
    else:
        Phi = np.empty((len(a), 2, 2))
        Phi[:, 0, 0] = 1 - a * dt * dt / 2
        Phi[:, 0, 1] = dt - b * dt * dt / 2
        Phi[:, 1, 0] = -a * dt
        Phi[:, 1, 1] = 1 - b * dt
    return np.abs(np.linalg.eigvals(Phi)).max(axis=1)


def error_gains(controller: str, kp: float, kd: float, mass_error: float,
                D_plant: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) (n,) of each joint's error dynamics under a control law (module docstring);
    D_plant: the plant's joint-space inertia matrix (n, n) at the posture.
    """
    d = np.diag(np.asarray(D_plant, float))
    if controller == 'eq_3_20':
        return kp / d, kd / d
    f = np.full(len(d), 1.0 + mass_error)
    return f * kp, f * kd


def control_law_refusal(controller: str, kp: float, kd: float, mass_error: float,
                        rate: float, continuous: bool, D_plant: np.ndarray,
                        joint_names: list[str]) -> Optional[str]:
    """Why this control law cannot hold the arm (a joint's sampled error dynamics not
    asymptotically stable), or None.
    """
    a, b = error_gains(controller, kp, kd, mass_error, D_plant)
    rho = spectral_radius(a, b, 1.0 / rate, continuous)
    bad = np.flatnonzero(rho >= RADIUS_MAX)
    if bad.size == 0:
        return None
    j = int(bad[np.argmax(rho[bad])])
    units = 'N m/rad' if controller == 'eq_3_20' else '1/s^2'
    return (f'controller {controller} with kp {kp:g} {units}, kd {kd:g}, controller_mass_error '
            f'{mass_error:g} at control_rate {rate:g} Hz cannot hold the arm: the sampled error '
            f'dynamics of {joint_names[j]} are not stable (spectral radius {rho[j]:.4g}, must be '
            'below 1; kp and kd must be positive and kd / control_rate well below 2)')
