"""A torch bent off the wrist's last axis, in the default channel (issue 25's two held points).

A weld torch is symmetric about its axis; with the Roboturb's straight torch that axis is
joint 7's, so the roll the 5-D task leaves free turns joint 7 alone and moves no link. A
gooseneck torch (straight along joint 7, then a neck bent by ``bend``) puts the axis off the
wrist centre (0.1 m here): rolling about it moves the wrist, a second self-motion, and the arm
holds two points at two walls at once where one is not enough, or by the roll a point the
rail's self-motion does not move (two_pairs_kernel). This study
solves the default plan's layers in the default scene with such a torch free about its axis,
from the initial posture with joint 7 turned by 0, pi/2, pi and -pi/2 (which way the neck
points; and the 6-D task from the posture itself), and sorts each layer's outcome: solved (with
the share of points held, held at two walls, held by the roll), two walls refused (the one-pair
network), a third wall with two held, the network near a singular posture, a point the
redundancy cannot hold, a joint limit. The straight torch is the reference row. The torch's
volume follows the bend: a capsule along joint 7's axis and one along the neck, both watched.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from roboturb_description.model import (
    Model,
    gooseneck_torch,
    initial_configuration,
    roboturb_model,
)
from roboturb_description.scene import load_scene
from roboturb_ik.plan_ik import solve_layers
from roboturb_ik.roboturb import IKError, RoboturbIK, SolverSettings
from roboturb_ik.solver_state import MODE_FREE, MODE_ROLL, MODE_TWO_PAIRS
from roboturb_planner.planner import plan_weld
from roboturb_sim.blade import blade_grid

from .output import finish_figure, write_table

BEND_DEG, STRAIGHT, NECK = 30.0, 0.20, 0.12     # degrees; m along joint 7, m of neck
TIP_CLEAR = 0.03                                # the torch body stops this short of the tip, m
STARTS = (0.0, math.pi / 2, math.pi, -math.pi / 2)   # joint 7 from the initial posture, rad
OUTCOMES = ('solved', 'two walls', 'third wall', 'singular posture', 'cannot hold',
            'joint limit', 'other')


def bent_torch_model() -> Model:
    """The Roboturb with this study's gooseneck torch (model.gooseneck_torch)."""
    return gooseneck_torch(roboturb_model(), BEND_DEG, STRAIGHT, NECK, TIP_CLEAR)


def outcome(reason: str) -> str:
    """The kind of an IKError's reason (OUTCOMES)."""
    for words, kind in (('both need the collision chain', 'two walls'),
                        ('with two other pairs held', 'third wall'),
                        ('nears a singular posture', 'singular posture'),
                        ('cannot hold it there', 'cannot hold'),
                        ('outside its limits', 'joint limit')):
        if words in reason:
            return kind
    return 'other'


def _solve(ik: RoboturbIK, plan: np.ndarray, layer: int, q0: np.ndarray) -> tuple:
    try:
        sol = solve_layers(ik, plan, [layer], q0)[0]
    except IKError as e:
        return outcome(e.reason), e.point, e.reason
    mode = sol.result.mode
    share = [100 * np.mean(m) for m in (mode != MODE_FREE, mode == MODE_TWO_PAIRS,
                                        mode == MODE_ROLL)]
    return 'solved', len(sol.rows), ('held on {:.0f} %, two walls on {:.1f} %, by the roll on '
                                     '{:.1f} %'.format(*share))


def run(out: Path) -> dict:
    """Each (torch, joint 7 start, task) row over the default plan's layers: outcomes.csv and
    outcomes.png; the summary counts the bent torch's outcomes with the axis free.
    """
    out.mkdir(parents=True, exist_ok=True)
    plan = plan_weld(blade_grid()).plan
    scene = load_scene(None)
    # the neck's capsule watched beside the scene's links (the straight torch has none)
    bent_scene = dataclasses.replace(scene, links=[*scene.links, 'torch_neck'])
    layers = sorted(set(plan['layer'].tolist()))
    bent = bent_torch_model()
    # (torch, model, joint 7's start, the torch free about its axis)
    cases = [('straight', roboturb_model(), 0.0, True), ('bent', bent, 0.0, False)]
    cases += [('bent', bent, s, True) for s in STARTS]
    rows, grid, labels = [], [], []
    for torch, model, start, axis_free in cases:
        q0 = np.array(initial_configuration(model))
        q0[6] += start
        ik = RoboturbIK(model, SolverSettings(torch_axis_free=axis_free),
                        scene=bent_scene if torch == 'bent' else scene)
        task = 'axis free' if axis_free else '6-D'
        line = []
        for layer in layers:
            kind, point, said = _solve(ik, plan, layer, q0)
            rows.append((torch, start, task, layer, kind, point, said))
            line.append(OUTCOMES.index(kind))
        grid.append(line)
        labels.append(f'{torch}, joint 7 {start:+.2f} rad, {task}')
    write_table(out / 'outcomes.csv', ('torch', 'joint_7_start_rad', 'task', 'layer',
                                       'outcome', 'point_or_points', 'reason_or_held'), rows)
    fig, ax = plt.subplots(figsize=(9, 0.45 * len(grid) + 1.5))
    image = ax.imshow(np.array(grid), cmap=plt.get_cmap('tab10', len(OUTCOMES)),
                      vmin=-0.5, vmax=len(OUTCOMES) - 0.5, aspect='auto')
    ax.set_xticks(range(len(layers)), [str(k) for k in layers])
    ax.set_yticks(range(len(labels)), labels, fontsize=7)
    ax.set_xlabel('plan layer (0: the contour)')
    ax.set_ylabel('case (torch, joint 7 start, task)')
    bar = fig.colorbar(image, ticks=range(len(OUTCOMES)))
    bar.ax.set_yticklabels(OUTCOMES, fontsize=7)
    bar.set_label('outcome (kind)')
    finish_figure(fig, [], f'A torch bent {BEND_DEG:g} deg off joint 7 in the default channel: '
                  'each layer\'s outcome', out / 'outcomes.png')
    free = [r for r in rows if r[0] == 'bent' and r[2] == 'axis free']
    return {'layers': len(layers), 'bent_axis_free_layers': len(free),
            **{f'bent_axis_free_{k.replace(" ", "_")}': sum(r[4] == k for r in free)
               for k in OUTCOMES},
            'straight_axis_free_solved': sum(r[4] == 'solved' for r in rows
                                             if r[0] == 'straight')}
