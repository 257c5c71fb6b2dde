"""Seed 002: active impedance of one degree of freedom (eq. 1-6) and hybrid position/force
control by feedback compensation (eq. 24-29) on the JANUS arm pressed on a compliant floor.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from roboturb_sim.dynamics import janus_model
from roboturb_sim.operational import tool_position

from .contact_1dof import JANUS_START, JANUS_TOOL, janus_on_floor, simulate_1dof
from .force_laws import Impedance1
from .output import finish_figure, write_columns

PLANT = Impedance1(2.0, 3.0, 100.0)          # kg, N s/m, N/m
K_D = 800.0
F_STEP = 8.0


def run(out: Path) -> dict:
    """Write the seed-002 figures (PNG, CSV); return the measured figures."""
    out.mkdir(parents=True, exist_ok=True)
    summary: dict = {}
    cols: dict = {}
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for zeta in (0.7, 1.0):
        target = Impedance1.from_zeta(PLANT.m, K_D, zeta)
        t, x = simulate_1dof(PLANT, target, '4', 0.0, 1.0, 1.5)
        cols['t'] = t
        cols[f'law4_step_zeta_{zeta}'] = x
        axes[0].plot(t, x, label=f'law 4, zeta = {zeta}')
        summary[f'law4_zeta_{zeta}_overshoot_pct'] = float(max(0.0, x.max() - 1.0) * 100)
    summary['designed_overshoot_zeta_0.7_pct'] = 100 * math.exp(-math.pi * 0.7 / math.sqrt(0.51))
    target = Impedance1.from_zeta(1.0, K_D, 0.9)
    t, x = simulate_1dof(PLANT, target, '3b', F_STEP, 0.0, 1.5)
    cols['law3b_force_step'] = x
    axes[1].plot(t, x * 1e3, label=f'law 3b, F = {F_STEP} N')
    axes[1].axhline(F_STEP / K_D * 1e3, color='k', ls=':', label='F / k_d')
    summary['law3b_steady_state_m'] = float(x[-1])
    summary['law3b_expected_m'] = F_STEP / K_D
    axes[0].set(xlabel='t (s)', ylabel='x (m)', title='eq. 2 by law 4 (m_d = m_a): step of x_d')
    axes[1].set(xlabel='t (s)', ylabel='x (mm)', title='eq. 2 by law 3b: force step, x_d = 0')
    finish_figure(fig, axes, 'Seed 002 §2.2: active impedance, one degree of freedom (eq. 1-6)',
                  out / 'seed002_eq_1-6_impedance_1dof.png')
    write_columns(out / 'seed002_eq_1-6_impedance_1dof.csv', cols)

    x0 = tool_position(janus_model(), JANUS_START, JANUS_TOOL)[0]

    def path(t: float) -> float:
        return x0 + 0.02 * min(t / 3.0, 1.0)

    fig, axes = plt.subplots(1, 3, figsize=(15, 4))
    hcols: dict = {}
    for integrate in ('task', 'joint'):
        r = janus_on_floor(6.0, 5.0, path, integrate=integrate)
        late = r['t'] > 5.0
        label = 'force integral in task space' if integrate == 'task' else \
            'eq. 28 as printed (joint space)'
        axes[0].plot(r['t'], r['normal_force'], label=label)
        axes[1].plot(r['t'], (r['x'] - r['x_ref']) * 1e3, label=label)
        axes[2].plot(r['t'], r['penetration'] * 1e3, label=label)
        hcols['t'] = r['t'][::10]
        for key in ('normal_force', 'x', 'x_ref', 'penetration'):
            hcols[f'{integrate}_{key}'] = r[key][::10]
        summary[f'hybrid_{integrate}_force_error_N'] = float(
            np.abs(r['normal_force'][late] - 5.0).max())
        summary[f'hybrid_{integrate}_tangent_error_m'] = float(
            np.abs(r['x'][late] - r['x_ref'][late]).max())
        summary[f'hybrid_{integrate}_time_out_of_contact_s'] = float(
            np.sum(r['penetration'] <= 0) * (r['t'][1] - r['t'][0]))
    axes[0].axhline(5.0, color='k', ls=':')
    axes[0].set(xlabel='t (s)', ylabel='normal force (N)', title='force (setpoint 5 N)')
    axes[1].set(xlabel='t (s)', ylabel='x - x_ref (mm)', title='tangential error (20 mm slide)')
    axes[2].set(xlabel='t (s)', ylabel='penetration (mm)', title='floor 3e4 N/m')
    finish_figure(fig, axes, 'Seed 002 §3.1: hybrid control by feedback compensation (eq. '
                  '24-29), JANUS tip pressed on a floor while sliding',
                  out / 'seed002_eq_24-29_hybrid_floor.png')
    write_columns(out / 'seed002_eq_24-29_hybrid_floor.csv', hcols)
    return summary
