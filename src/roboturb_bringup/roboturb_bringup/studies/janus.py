"""Seed 000, chapter 5: the 2-link JANUS arm (Table 5.1) under gravity alone (Figs. 5.1-5.14)
and regulated to (10°, 10°) and (90°, 0°) by the linearizing law (Figs. 5.15-5.26), both
forms: eq. 3.17 (PD inside D) and eq. 3.20 (PD outside D, the law the seed used), at the seed's
gains Kp = 0.063165, Kd = 0.402124 and sample time T = 0.01 s (control computed every T and
held, the plant integrated by RK4 at T).

At T = 0.01 s the two laws differ more than their continuous forms do: holding the gravity
term c(q_k) for T while the arm moves acts as a negative damping of about |dc/dq| T / 2. On
joint 2 (the light link: D22 ~ 5e-3 kg m^2) that is ~1e-3 N m s, the same order as eq. 3.17's
damping torque D22 Kd ~ 2e-3 N m s, so eq. 3.17 overshoots by tens of percent (48 % at
(10°, 10°); 1.5 % with g = 0 or continuous control); eq. 3.20's Kd acts directly (0.4 N m s)
and settles without overshoot in about 25 s, as the seed reports.

Why eq. 3.20 cannot show the design's 1.52 %: the gains were designed for eq. 3.17's error
dynamics e'' + Kd e' + Kp e = 0 (unit inertia, zeta = 0.8). Under eq. 3.20 the error dynamics
is D(q) e'' + Kd e' + Kp e = 0, per joint zeta_j = Kd / (2 sqrt(Kp D_jj)) = 1.7 and 10.9 for
JANUS's D_11 = 0.22, D_22 = 5.4e-3 kg m^2: overdamped, no overshoot, and the settling is set by
the slow poles, near -Kp/Kd as D -> 0, i.e. ln(50) Kd / Kp = 24.9 s: the seed's 25 s.
``eq_3_20_linear`` is that linear model at the reference (an independent reference for the
simulated steps).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional, Sequence

import matplotlib.pyplot as plt
import numpy as np
from scipy.linalg import expm

from roboturb_description.inertia import G0
from roboturb_sim.driver import DriverSettings, JointDriver, Limits
from roboturb_sim.dynamics import ArmModel, energy, janus_model, mass_matrix, simulate_free

from .output import save_png, write_columns

KP, KD, T_SAMPLE = 0.063165, 0.402124, 0.01      # seed 000, §5
LAWS = ('eq_3_17', 'eq_3_20')


def settling_time(t: np.ndarray, e: np.ndarray, band: float = 0.02) -> float:
    """First time after which |e| stays within ``band`` (e normalized by the step)."""
    outside = np.flatnonzero(np.abs(e) > band)
    return float(t[min(outside[-1] + 1, len(t) - 1)]) if outside.size else 0.0


def step_response(plant: ArmModel, q_ref: Sequence[float], settings: DriverSettings,
                  duration: float, sample: float = 0.01, q0: Optional[Sequence[float]] = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The arm from rest at q0 (default zeros) regulated to the constant reference q_ref with
    zero reference velocity and acceleration (seed 000, §5): times (N,), q, qd, u (N, n)
    sampled every ``sample`` s. Limits are wide open: this is a study of the control law.
    """
    n = plant.n
    wide = Limits(np.full(n, -1e3), np.full(n, 1e3), np.full(n, 1e3), np.full(n, 1e6))
    d = JointDriver(plant, wide, settings=settings, q0=q0)
    d.regulate(q_ref, duration + 1.0)
    steps = int(round(duration / sample))
    t, q, qd, u = (np.empty(steps + 1), np.empty((steps + 1, n)), np.empty((steps + 1, n)),
                   np.empty((steps + 1, n)))
    t[0], q[0], qd[0], u[0] = 0.0, d.q, d.qd, 0.0
    for k in range(1, steps + 1):
        d.advance(sample)
        t[k], q[k], qd[k], u[k] = d.t, d.q, d.qd, d.u
    return t, q, qd, u


def end_points(q: np.ndarray) -> np.ndarray:
    """x, y of the arm's tip (N, 2) in the vertical plane (Figs. 5.7, 5.14)."""
    a1, a2 = 0.3, 0.125
    return np.column_stack([a1 * np.cos(q[:, 0]) + a2 * np.cos(q[:, 0] + q[:, 1]),
                            a1 * np.sin(q[:, 0]) + a2 * np.sin(q[:, 0] + q[:, 1])])


def gravity_swing(duration: float, dt: float = T_SAMPLE) -> dict[str, np.ndarray]:
    """Q = 0 (horizontal), u = 0: the arm falls and swings (RK4 at dt)."""
    m = janus_model()
    t, Q, QD = simulate_free(m, [0.0, 0.0], [0.0, 0.0], duration, dt)
    E = np.array([energy(m, Q[k], QD[k]) for k in range(len(t))])
    return {'t': t, 'q': Q, 'qd': QD, 'u': np.zeros_like(Q), 'energy': E}


def energy_drift(duration: float, dt: float) -> float:
    """Largest |E - E0| of the gravity swing, J."""
    E = gravity_swing(duration, dt)['energy']
    return float(np.abs(E - E[0]).max())


def regulation(law: str, ref_deg, duration: float = 50.0, g: float = G0
               ) -> dict[str, np.ndarray]:
    """The step to ``ref_deg`` under ``law`` with control and sampling every T (gravity g,
    m/s^2).
    """
    qr = np.radians(ref_deg)
    s = DriverSettings(controller=law, kp=KP, kd=KD, control_rate=1.0 / T_SAMPLE,
                       encoders=False, path_tolerance=10.0)
    t, q, qd, u = step_response(janus_model(g), qr, s, duration, T_SAMPLE)
    return {'t': t, 'q': q, 'qd': qd, 'u': u, 'ref': qr}


def step_settling(r: dict) -> tuple[float, float]:
    """(2 % settling time s, overshoot %) of a step, over the joints whose reference moves."""
    moving = np.flatnonzero(r['ref'] != 0)
    e = (r['ref'] - r['q'])[:, moving] / r['ref'][moving]
    return (max(settling_time(r['t'], e[:, j]) for j in range(e.shape[1])),
            float(max(0.0, -e.min()) * 100))


def eq_3_20_linear(ref_deg, duration: float = 50.0) -> dict:
    """Eq. 3.20's error dynamics D(q_r) e'' + Kd e' + Kp e = 0 frozen at the reference, from
    rest at q = 0: its poles (1/s), each joint's damping ratio Kd / (2 sqrt(Kp D_jj)), and the
    step's settling time and overshoot (exact discrete solution every T).
    """
    qr = np.radians(ref_deg)
    D = mass_matrix(janus_model(), qr)
    A = np.block([[np.zeros((2, 2)), np.eye(2)],
                  [-KP * np.linalg.inv(D), -KD * np.linalg.inv(D)]])
    t = np.arange(0.0, duration + T_SAMPLE / 2, T_SAMPLE)
    step = expm(A * T_SAMPLE)
    x = np.empty((len(t), 4))
    x[0] = np.concatenate([qr, [0.0, 0.0]])               # e = q_r - q at q = 0, at rest
    for k in range(1, len(t)):
        x[k] = step @ x[k - 1]
    settling, overshoot = step_settling({'t': t, 'q': qr - x[:, :2], 'ref': qr})
    return {'poles': np.sort(np.linalg.eigvals(A).real), 'settling_s': settling,
            'overshoot_pct': overshoot,
            'damping_ratio': KD / (2 * np.sqrt(KP * np.diag(D)))}


def _panel(t, series: dict, ylabel: str, title: str):
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for label, y in series.items():
        ax.plot(t, y, label=label)
    ax.set(xlabel='t (s)', ylabel=ylabel, title=title)
    ax.grid(alpha=0.3)
    if len(series) > 1:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def run(out: Path) -> dict:
    """Write the JANUS figures and CSVs; return the measured figures."""
    out.mkdir(parents=True, exist_ok=True)
    summary: dict = {}
    for duration, first in ((1.0, 1), (50.0, 8)):
        r = gravity_swing(duration)
        tag = f'fig_5_{first:02d}-5_{first + 6:02d}_gravity_{duration:g}s'
        write_columns(out / f'{tag}.csv', {'t': r['t'], 'q': r['q'], 'qd': r['qd'],
                                           'u': r['u'], 'energy': r['energy']})
        names = ('position of joint 1', 'position of joint 2', 'velocity of joint 1',
                 'velocity of joint 2', 'control of joint 1', 'control of joint 2')
        data = (r['q'][:, 0], r['q'][:, 1], r['qd'][:, 0], r['qd'][:, 1], r['u'][:, 0],
                r['u'][:, 1])
        units = ('rad', 'rad', 'rad/s', 'rad/s', 'N m', 'N m')
        for k, (name, y, unit) in enumerate(zip(names, data, units)):
            save_png(_panel(r['t'], {name: y}, f'{name.split(" of ")[0]} ({unit})',
                            f'Fig. 5.{first + k}: {name}, gravity only, {duration:g} s'),
                     out / f'fig_5_{first + k:02d}_gravity_{duration:g}s.png')
        xy = end_points(r['q'])
        fig, ax = plt.subplots(figsize=(5, 5))
        ax.plot(xy[:, 0], xy[:, 1], lw=0.6)
        ax.set(xlabel='x (m)', ylabel='y (m)', aspect='equal',
               title=f'Fig. 5.{first + 6}: tip in the xy plane, gravity only, {duration:g} s')
        save_png(fig, out / f'fig_5_{first + 6:02d}_gravity_{duration:g}s_xy.png')
        summary[f'gravity_{duration:g}s_energy_drift_J'] = float(
            np.abs(r['energy'] - r['energy'][0]).max())
        summary[f'gravity_{duration:g}s_reach_m'] = float(np.linalg.norm(xy, axis=1).max())
    # RK4 is 4th order: halving dt divides the energy error by about 16
    e1, e2 = energy_drift(1.0, T_SAMPLE), energy_drift(1.0, T_SAMPLE / 2)
    summary['energy_order_ratio_T_over_T2'] = e1 / e2
    for ref, first in (((10, 10), 15), ((90, 0), 21)):
        runs = {law: regulation(law, ref) for law in LAWS}
        tag = f'{ref[0]}_{ref[1]}'
        cols = {'t': runs[LAWS[0]]['t']}
        for law, r in runs.items():
            cols.update({f'{law}_q': r['q'], f'{law}_qd': r['qd'], f'{law}_u': r['u']})
            summary[f'{law}_{tag}_settling_s'], summary[f'{law}_{tag}_overshoot_pct'] = \
                step_settling(r)
        lin = eq_3_20_linear(ref)
        summary[f'eq_3_20_{tag}_linear_settling_s'] = lin['settling_s']
        summary[f'eq_3_20_{tag}_damping_ratio'] = lin['damping_ratio'].tolist()
        summary[f'eq_3_20_{tag}_settling_s_without_gravity'] = step_settling(
            regulation('eq_3_20', ref, g=0.0))[0]
        write_columns(out / f'fig_5_{first}-5_{first + 5}_step_{tag}.csv', cols)
        panels = (('position', 'q', 'rad'), ('velocity', 'qd', 'rad/s'), ('control', 'u', 'N m'))
        k = 0
        for what, key, unit in panels:
            for j in range(2):
                series = {f'{law} ({"PD inside D" if law == "eq_3_17" else "PD outside D"})':
                          runs[law][key][:, j] for law in LAWS}
                if key == 'q':
                    series['reference'] = np.full(len(cols['t']), runs[LAWS[0]]['ref'][j])
                save_png(_panel(cols['t'], series, f'{what} ({unit})',
                                f'Fig. 5.{first + k}: {what} of joint {j + 1}, reference '
                                f'({ref[0]}°, {ref[1]}°)'),
                         out / f'fig_5_{first + k}_step_{tag}_{key}{j + 1}.png')
                k += 1
    summary['designed_overshoot_pct'] = 100 * math.exp(-math.pi * 0.8 / math.sqrt(1 - 0.64))
    summary['eq_3_20_slow_pole_settling_s'] = math.log(50.0) * KD / KP   # D -> 0: s = -Kp/Kd
    return summary
