"""Seed 001, Appendix B on the Roboturb: singularities by reciprocal screws (Nokleby and
Podhorodeski). J_sub = the six revolute screws (the rail redundant); det J_sub found by the
analysis and checked against its closed form a1 a2 cos q6 sin q4 (a1 cos q3 + a2 cos(q3 + q4))
(the B.5 of this robot); on each family where J_sub degenerates, W_recip . $_rail (eq. B.2)
tells whether the rail restores the lost direction; the robot's singular configurations are
where both conditions hold, confirmed by the smallest singular value of the whole 6 x 7 J.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from roboturb_ik.network import KinematicNetwork
from roboturb_ik.roboturb import RoboturbIK

from .output import finish_figure, save_png, write_table
from .reciprocal_screws import NOISE, ReciprocalScrewAnalysis, joint_screws

SAMPLES = 91
FAMILIES = (  # name, joint index that carries the root, where to start, what it means
    ('wrist', 5, {5: np.pi / 2}, 'cos q6 = 0: joint_5 and joint_7 aligned'),
    ('elbow', 3, {3: 0.0}, 'sin q4 = 0: forearm in line with body 3'),
    ('shoulder', 2, {}, 'a1 c3 + a2 c34 = 0: wrist centre over the shoulder'),
)


def det_closed_form(q: np.ndarray, a1: float, a2: float) -> float:
    """The Roboturb's det J_sub (rail redundant), by hand from its geometry."""
    return a1 * a2 * np.cos(q[5]) * np.sin(q[3]) * (a1 * np.cos(q[2])
                                                     + a2 * np.cos(q[2] + q[3]))


def families_at(q: np.ndarray, a1: float, a2: float) -> str:
    """Which factors of det J_sub vanish at q (a point can lie on two families)."""
    on = [name for name, f in (('wrist', np.cos(q[5])), ('elbow', np.sin(q[3])),
                               ('shoulder', a1 * np.cos(q[2]) + a2 * np.cos(q[2] + q[3])))
          if abs(f) < 1e-6]
    return '+'.join(on)


def analysis() -> tuple[ReciprocalScrewAnalysis, RoboturbIK]:
    ik = RoboturbIK()
    m = ik.model
    net = KinematicNetwork(m.joints, m.root, np.zeros(7))
    return ReciprocalScrewAnalysis(net, [m.joints[0].name]), ik


def family_start(A: ReciprocalScrewAnalysis, q0: np.ndarray, on: int, fixed: dict,
                 lower: float, upper: float) -> np.ndarray:
    """A configuration on the family through joint ``on``: q0 with ``fixed`` values, or the
    first root of det J_sub in joint ``on`` between lower and upper.
    """
    q = q0.copy()
    for k, v in fixed.items():
        q[k] = v
    if fixed:
        return q
    roots = A.roots(q, on, lower, upper)
    if not roots:
        raise ValueError(f'no root of det J_sub in joint {on + 1}')
    return roots[-1]


def _draw(ax, net: KinematicNetwork, q: np.ndarray, title: str) -> None:
    T = net.body_poses(q, net.local_transforms(q))
    p = T[:, :3, 3]
    ax.plot(p[:, 0], p[:, 1], p[:, 2], 'o-', lw=2, ms=3)
    ax.set(title=title, xlabel='x (m)', ylabel='y (m)', zlabel='z (m)')
    ax.set_box_aspect((1, 1, 1))


def run(out: Path) -> dict:
    """Write the Appendix-B figures and table; return the singular configurations found."""
    out.mkdir(parents=True, exist_ok=True)
    A, ik = analysis()
    m = ik.model
    names = [j.name for j in m.joints]
    lim = [m.limits[n] for n in names]
    a1, a2 = float(m.data['lengths']['a1']), float(m.data['lengths']['a2'])
    q0 = np.array(m.data['initial'], float)
    rng = np.random.default_rng(1)
    samples = rng.uniform([x.lower for x in lim], [x.upper for x in lim], (200, 7))
    dets = A.det_sub(samples)
    closed = np.array([det_closed_form(q, a1, a2) for q in samples])
    summary: dict = {'det_closed_form_max_error': float(np.abs(dets - closed).max())}
    rows, examples = [], []
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5))
    for ax, (family, on, fixed, meaning) in zip(axes, FAMILIES):
        start = family_start(A, q0, on, fixed, lim[on].lower, lim[on].upper)
        always = []
        for along in range(1, 7):
            if along == on:
                continue
            xs = np.linspace(lim[along].lower, lim[along].upper, SAMPLES)
            scan = A.products_along(start, on, along, xs)
            g, ons = scan[0], scan[2]
            qs = np.tile(start, (len(xs), 1))
            qs[:, along], qs[:, on] = xs, ons
            followed = np.isfinite(ons)
            smin = np.full(len(xs), np.nan)
            smin[followed] = np.linalg.svd(joint_screws(A.net, qs[followed]),
                                           compute_uv=False)[:, -1]
            line, = ax.semilogy(xs, np.maximum(np.abs(g), 1e-17), lw=1,
                                label=f'along {names[along]}')
            ax.semilogy(xs, np.maximum(smin, 1e-17), ':', color=line.get_color(), lw=1)
            points, identically = A.robot_singularities(start, on, along, lim[along].lower,
                                                        lim[along].upper, family, SAMPLES,
                                                        scan)
            if identically:
                always.append(names[along])
            for p in points:
                rows.append((family, names[along], 'point', families_at(p.q, a1, a2), *p.q,
                             float(p.redundant_products[0]), p.sigma_min_full))
                examples.append(p)
        if len(always) == 5:
            rows.append((family, 'all', 'whole family', family, *start, 0.0,
                         float(A.analyse(start).sigma_min_full)))
            examples.append(A.analyse(start, family))
        summary[f'{family}_robot_singular_everywhere'] = len(always) == 5
        summary[f'{family}_robot_singular_points'] = sum(1 for r in rows if r[0] == family
                                                         and r[2] == 'point')
        ax.axhline(NOISE, color='k', lw=0.5)
        ax.set(xlabel='joint value on the family (m or rad)',
               ylabel='|W_recip . $_rail| (solid), sigma_min(J) (dotted) (1, unit screws)',
               title=f'{family}: {meaning}')
    finish_figure(fig, axes, 'Appendix B on the Roboturb (rail redundant): where J_sub is '
                  'singular, the rail helps unless W_recip . $_rail = 0 (eq. B.2)',
                  out / 'app_b_singular_families.png', legend_size=7)
    write_table(out / 'app_b_singularities.csv',
                ('family', 'scanned_joint', 'kind', 'on_families', *names, 'W_dot_rail',
                 'sigma_min_J'), rows)
    summary['robot_singular_sigma_min_max'] = float(max(p.sigma_min_full for p in examples))
    pick = {}
    for p in examples:
        pick.setdefault(p.family, p)
    fig = plt.figure(figsize=(5 * len(pick), 4.8))
    for k, (family, p) in enumerate(pick.items()):
        ax = fig.add_subplot(1, len(pick), k + 1, projection='3d')
        _draw(ax, A.net, p.q, f'{family}: q = {np.round(p.q, 3).tolist()}\n'
                              f'sigma_min(J) = {p.sigma_min_full:.1e}')
    fig.suptitle('Appendix B: singular configurations of the Roboturb (joint origins)',
                 fontsize=10)
    save_png(fig, out / 'app_b_singular_configurations.png')
    write_table(out / 'app_b_det_check.csv', ('det_J_sub', 'closed_form'),
                np.column_stack([dets, closed]).tolist())
    return summary
