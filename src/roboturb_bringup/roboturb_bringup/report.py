"""The main job's report: files, figures and the summary, computed from the whole recorded
execution; an inconsistent report (a non-finite figure, missing samples) fails the job.
"""

from __future__ import annotations

import math
import time
from types import SimpleNamespace

import numpy as np
from scipy.spatial import cKDTree

from roboturb_description.scene import load_scene
from roboturb_ik.activation_metrics import (
    activation_jumps,
    engaged_velocity_change,
    switch_velocity_change,
)
from roboturb_ik.joint_files import read_csv, write_csv
from roboturb_ik.roboturb import MODE_COLLISION, RoboturbIK
from roboturb_msgs_py.layout import LAYER_CONTOUR
from roboturb_msgs_py.names import NS_LOOPS_CUT

from . import figures
from .contact_pass import write_contact_report
from .job import JobFailed
from .link_clearance import link_clearance_report
from .thesis import THESIS, WHY, rail_at_activation, rail_reversal, rail_reversal_figure
from .torch_axis import torch_axis_summary


def planned_polyline(plan: np.ndarray, layer: int, per_segment: int = 20) -> np.ndarray:
    """The layer's torch-tip path, densified (per_segment points between samples), (M, 3)."""
    rows = plan[plan['layer'] == layer]
    P = np.stack([rows['x'], rows['y'], rows['z']], axis=1).astype(float)
    f = np.linspace(0, 1, per_segment, endpoint=False)[None, :, None]
    dense = (P[:-1, None] + f * (P[1:] - P[:-1])[:, None]).reshape(-1, 3)
    return np.vstack([dense, P[-1:]])


def _solution(sol: dict) -> SimpleNamespace:
    """A layer CSV as arrays: t, q (N, 7), q_free_step (N, 7), active (N, 2), the activations."""
    def cols(name, n):
        return np.column_stack([sol[f'{name}_{k}'] for k in range(1, n + 1)])
    active = cols('active', 2)
    held = active[:, 0] >= 0
    return SimpleNamespace(t=sol['t'], q=cols('q', 7), q_free_step=cols('q_free_step', 7),
                           active=active, on=list(np.flatnonzero(~held[:-1] & held[1:]) + 1))


def activation_figures(free: dict, sols: dict) -> dict:
    """The velocity jumps of collision control on layer 1 for the solutions ``sols`` (name ->
    layer CSV): at activation (the criterion), while engaged, and the raw change across the
    switch less the free solution's (rad/s; m/s for the rail); and, per solution, the point
    of its largest jump at activation (None without one).
    """
    f = _solution(free)
    out: dict = {'at_activation': {}, 'while_engaged': {}, 'raw_less_free_solution': {},
                 'worst_point': {}}
    for name, sol in sols.items():
        r = _solution(sol)
        args = (r.t, r.q, r.q_free_step, r.active)
        jumps = activation_jumps(*args)
        out['at_activation'][name] = max((j for _, j in jumps), default=0.0)
        out['worst_point'][name] = max(jumps, key=lambda kj: kj[1], default=(None, 0.0))[0]
        out['while_engaged'][name] = engaged_velocity_change(*args)
        out['raw_less_free_solution'][name] = switch_velocity_change(r.t, r.q, r.on, f.t, f.q)
    return out


def _activation_summary(jumps: dict, smooth: bool, accel: float) -> dict:
    """The summary's ``activation_jump`` section from :func:`activation_figures`."""
    return {**jumps['at_activation'],
            'unit': 'rad/s (m/s for joint 1): at each collision activation of layer 1, the '
            'joint velocity the collision chain adds on the step into its first point (the '
            'step less the free-mode trial from the same posture); the largest',
            'while_engaged': jumps['while_engaged'],
            'while_engaged_note': 'the largest change per point of that velocity while '
            'collision control stays on: holding a point at a wall it cancels what the path '
            "asks, so it follows the path (the beads' turn-arounds)",
            'raw_less_free_solution': jumps['raw_less_free_solution'],
            'raw_note': "the largest change of a joint velocity across an activation less the "
            "free solution's change there (a different posture once collision control has "
            'acted)',
            'smooth_activation': smooth,
            'activation_accel_m_s2': accel}


def _held_share(sol: dict, ik: RoboturbIK) -> dict:
    """{watched point: {wall: {'pct': share of the points held there, 'first_t_s': t}}} of a
    solved layer (its active_1/2 columns: the held point and wall indices, -1 none).
    """
    p, w = sol['active_1'].astype(int), sol['active_2'].astype(int)
    out: dict = {}
    for k, name in enumerate(ik.points):
        for j, wall in enumerate(ik.walls):
            at = (p == k) & (w == j)
            if at.any():
                out.setdefault(name[0], {})[wall.name] = {
                    'pct': float(100 * at.mean()), 'first_t_s': float(sol['t'][np.argmax(at)])}
    return out


def _beside_the_thesis(work, ik: RoboturbIK, plan, rec, paths: dict, abrupt: bool) -> dict:
    """What the thesis's chapter-7 figures are compared with (thesis.py): the points, the
    rail at the first activation of each path (``paths``: name -> (plan layer, free, held)),
    why it reverses as it does (with the thesis's ``abrupt`` switch only: smooth activation
    does not hold the distance from the first step), and the points cut out of loops
    (loops_cut.png).
    """
    cut = rec.marker_points(NS_LOOPS_CUT)
    figures.loops_cut(work, plan, cut)
    return {
        'points_note': (f"the thesis had {THESIS['points']['contour']} points for the "
                        f"contour and {THESIS['points']['layer_1']} for layer 1; "
                        + WHY['points']),
        'thesis_points': THESIS['points'],
        # the rail (joint 1) before the first activation and while held, as published
        'rail_velocity_at_activation_m_s': {
            name: rail_at_activation(held['t'], held['q_1'], held['mode'])
            for name, (_, _, held) in paths.items()},
        'rail_reversal': _rail_reversals(work, ik, plan, paths) if abrupt else None,
        'loops_cut_points': int(len(cut)),
    }


def _rail_reversals(work, ik: RoboturbIK, plan, paths: dict) -> dict:
    """The rail at the first abrupt switch of each path (``paths``: name -> (plan layer, free
    solution, held solution)) explained by the held point's free approach (thesis.rail_reversal),
    at the plan's times; rail_reversal.png. A path without a switch maps to None.
    """
    out, drawn = {}, {}
    for name, (layer, free, held) in paths.items():
        t = np.asarray(plan['t'][plan['layer'] == layer], float)
        on = np.flatnonzero(held['active_1'] >= 0)
        if not on.size or len(t) != len(held['t']) or len(t) != len(free['t']):
            out[name] = None
            continue
        p, w = int(held['active_1'][on[0]]), int(held['active_2'][on[0]])
        d_free = figures.clearances(ik, free)[:, p, w]
        d_held = figures.clearances(ik, held)[:, p, w]
        r = rail_reversal(t, free['q_1'], held['q_1'], d_free, d_held, held['mode'])
        if r is not None:
            r[0].update(point=ik.points[p][0], wall=ik.walls[w].name)
            drawn[name] = r
        out[name] = None if r is None else r[0]
    if drawn:
        rail_reversal_figure(work, drawn)
    return out


def _executed_joints(job) -> tuple[np.ndarray, np.ndarray]:
    """The recorded joint states: t (M,) s from the execution's start, q (M, 7)."""
    js = job.recorder.joint_states
    return (np.array([(t - job.exec_start) * job.time_scale for t, _ in js]),
            np.array([q for _, q in js]).reshape(-1, 7))


def _executed_tool(job, ik: RoboturbIK) -> tuple[np.ndarray, np.ndarray]:
    """executed.csv from the recorded joint states; (tool tip positions (M, 3), their
    distances to the planned layer-1 path (M,), inf if nothing was recorded).
    """
    t_js, q_js = _executed_joints(job)
    tool = np.array([ik.tool_pose(q)[:3, 3] for q in q_js]).reshape(-1, 3)
    write_csv(job.work / 'executed.csv', {'t': t_js, 'q': q_js, 'tool': tool})
    dev = (cKDTree(planned_polyline(job.plan, 1)).query(tool)[0] if len(tool)
           else np.array([np.inf]))
    return tool, dev


def _check(summary: dict) -> None:
    bad = [k for k, v in summary.items() if isinstance(v, float) and not math.isfinite(v)]
    if bad:
        raise JobFailed(f'the report has non-finite figures: {bad}')
    if summary['executed_samples'] < 10:
        raise JobFailed(f'only {summary["executed_samples"]} executed samples were recorded')


def write_report(job) -> dict:
    """Write executed.csv, the figures and return the summary (checked for consistency)."""
    work, plan, rec = job.work, job.plan, job.recorder
    free = read_csv(work / 'ik_free' / 'layer_1.csv')
    coll = read_csv(work / 'ik_collision' / 'layer_1.csv')
    contour = read_csv(work / 'ik_free' / f'layer_{LAYER_CONTOUR}.csv')
    scene = load_scene(job.scene_file)
    ik = RoboturbIK(scene=scene)
    tool, dev = _executed_tool(job, ik)
    mode = coll['mode']
    rows = plan[plan['layer'] == 1]
    switch = np.flatnonzero(np.diff(mode) > 0) + 1
    contour_coll = read_csv(work / 'ik_collision' / f'layer_{LAYER_CONTOUR}.csv')
    figures.write_all(job.drawing, work, plan, free, coll, tool, ik, contour, contour_coll)
    abrupt = read_csv(work / 'ik_collision_abrupt' / 'layer_1.csv')
    smooth = job.config.smooth_activation              # the executed solution's activation
    jumps = activation_figures(free, {'abrupt': abrupt, **({'smooth': coll} if smooth else {})})
    job.drawing.draw(figures.activation, work, free, abrupt, coll,
                     jumps['worst_point']['abrupt'])
    D = {'layer_1': figures.clearances(ik, coll), 'contour': figures.clearances(ik, contour_coll)}
    layers = int(plan['layer'].max())
    summary = {
        'points_per_layer': {f'layer_{k}': int((plan['layer'] == k).sum())
                             for k in range(layers + 1)},
        'layers': layers,
        'ik_points': {'contour': int(len(contour['t'])), 'layer_1': int(len(coll['t']))},
        'max_closure_error': max(float(np.max(c[k])) for c in (free, coll, contour)
                                 for k in ('closure_pos', 'closure_rot')),
        'min_elbow_distance_m': float(np.nanmin(coll['elbow_distance'])),
        'distmin_m': scene.distmin,
        'ik_keeps_m': ik.settings.distmin,         # Distmin + the IK's execution margin
        'scene_file': job.scene_file,
        'walls': {w.name: w.summary() for w in ik.walls},
        'min_clearance_m': {path: {p[0]: {w.name: float(d[:, k, j].min())
                                          for j, w in enumerate(ik.walls)}
                                   for k, p in enumerate(ik.points)}
                            for path, d in D.items()},
        'activation_jump': _activation_summary(jumps, smooth, ik.settings.activation_accel),
        'collision_share_pct': {'layer_1': float(100 * np.mean(mode == MODE_COLLISION)),
                                'contour': float(100 * np.mean(contour_coll['mode']
                                                               == MODE_COLLISION))},
        'config': job.config.name,
        'ros_domain_id': job.launcher.domain_id,
        'wall_unix_s': [job.started, time.time()],      # the job's start, its report
        'collision_starts_at_bead': int(rows['bead'][switch[0]]) if switch.size else None,
        'collision_points': int((mode == MODE_COLLISION).sum()),
        'held_pct': {'layer_1': _held_share(coll, ik), 'contour': _held_share(contour_coll, ik)},
        'held_note': 'per watched point (a monitored point, or a link capsule\'s end "link:a" / '
                     '"link:b"): the share of the path\'s points where the collision chain holds '
                     'it at a wall, and where it is first held (t, s)',
        'max_tool_tracking_error_m': float(dev.max()),
        'executed_samples': int(len(tool)),
        'driver_tracking_error_max': rec.number('joint_driver', 'tracking_error_max'),
        'driver_real_time_factor': rec.number('joint_driver', 'real_time_factor'),
        'joint_2_max_change_with_plane_rad': float(np.abs(coll['q_2'] - free['q_2']).max()),
        'planner': {k: _typed(v) for k, v in sorted(rec.diag.get('planner', {}).items())
                    if not k.startswith('_')},
        'stage_wall_s': dict(job.stage_s),
    }
    summary.update(_beside_the_thesis(work, ik, plan, rec, {
        'contour': (LAYER_CONTOUR, contour, contour_coll), 'layer_1': (1, free, coll)},
        not smooth))
    Q = {'layer_1': _solution(coll).q, 'contour': _solution(contour_coll).q}
    summary['link_clearance_m'] = link_clearance_report(work, scene, {
        'layer_1': (coll['t'], Q['layer_1']), 'contour': (contour_coll['t'], Q['contour']),
        'executed': _executed_joints(job)})
    summary['torch_axis'] = torch_axis_summary(
        ik.model, scene,
        {k: np.array([ik.tool_pose(q) for q in v]) for k, v in Q.items()},
        {'layer_1': rows, 'contour': plan[plan['layer'] == LAYER_CONTOUR]}, Q,
        job.config.torch_axis_free)
    if job.contact_runs:
        summary['contact'] = write_contact_report(job)
    _check(summary)
    print_table(summary)
    return summary


def _typed(text: str):
    """A diagnostics value (a string on the wire) as the JSON value it stands for: an integer,
    a finite number, None for nan, else the text.
    """
    try:
        return int(text)
    except ValueError:
        pass
    try:
        v = float(text)
    except ValueError:
        return text
    return v if math.isfinite(v) else None


def print_table(s: dict) -> None:
    rows = [('layers', s['layers']),
            *[(f'points {k}', v) for k, v in s['points_per_layer'].items()],
            ('max closure error', f'{s["max_closure_error"]:.2e}'),
            ('min elbow distance (m)', f'{s["min_elbow_distance_m"]:.6f}'),
            ('collision control from bead', s['collision_starts_at_bead']),
            *[(f'collision control, {k} (% of points)', f'{v:.1f}')
              for k, v in s['collision_share_pct'].items()],
            ('velocity jump at activation, abrupt / smooth',
             f'{s["activation_jump"]["abrupt"]:.4f} / '
             + (f'{s["activation_jump"]["smooth"]:.4f}' if 'smooth' in s['activation_jump']
                else 'n/a (abrupt configuration)')),
            ('max tool tracking error (m)', f'{s["max_tool_tracking_error_m"]:.2e}'),
            ('executed samples', s['executed_samples']),
            ('joint 2 change with plane (rad)', f'{s["joint_2_max_change_with_plane_rad"]:.2e}'),
            *[(f'contact {k}', f'mean {v["mean_force_n"]:.2f} N (set {v["setpoint_n"]:g}), '
                               f'largest deviation {v["largest_force_deviation_n"]:.2f} N, out '
                               f'of contact {v["out_of_contact_pct"]:.1f} %')
              for k, v in s.get('contact', {}).items() if isinstance(v, dict) and 'mode' in v],
            *[(f'wall {k}', f'{v:.1f}') for k, v in s['stage_wall_s'].items()]]
    w = max(len(r[0]) for r in rows)
    print('\n'.join(f'  {k:<{w}}  {v}' for k, v in rows), flush=True)
