"""The main job's figures (matplotlib, no display): surfaces and boundary, layers and nested
boundaries (Figs. 2.17-2.23), the contour's and layer 1's joint trajectories with and without
collision control (Figs. 7.8-7.19, one file each), planned versus executed tool path, elbow
distance to the plane.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Callable, Optional

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from roboturb_ik.joint_files import write_csv  # noqa: E402
from roboturb_msgs_py.figure_files import write_figure_png  # noqa: E402
from roboturb_msgs_py.layout import KIND_WELD  # noqa: E402


def _save(fig, path: Path) -> None:
    write_figure_png(fig, path, dpi=110)


def _ready() -> None:
    """A worker's first job: it has imported this module (matplotlib) and waits."""


def _worker_start(job_pid: int) -> None:
    """A worker's start: Ctrl-C is the job's to handle (the pool ends its workers), not a
    traceback of every idle worker; a job killed outright (``job_pid``), even while this worker
    was still starting, takes its workers with it.
    """
    import signal

    from roboturb_msgs_py.processes import end_with_parent
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    end_with_parent(job_pid)


class Drawing:
    """The report's figures drawn in worker processes while the job goes on (in the job's own
    process the figures took 4-5 s of each report, the job waiting).

    ``draw(fn, *args)`` queues ``fn(*args)``, a figure function of this module with picklable
    arguments; ``wait()`` returns once the figures queued through this object are written and
    raises the first figure's error; ``close()`` ends the processes.
    """

    def __init__(self, workers: int = 2) -> None:
        self.pool = ProcessPoolExecutor(
            workers, mp_context=multiprocessing.get_context('spawn'), initializer=_worker_start,
            initargs=(os.getpid(),))
        self._pending: list[Future] = []
        self.pool.submit(_ready)       # the workers start now, not at the first figure

    def draw(self, fn: Callable, *args) -> None:
        self._pending.append(self.pool.submit(fn, *args))

    def wait(self) -> None:
        pending, self._pending = self._pending, []
        for f in pending:
            f.result()

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


def _surfaces(out: Path, plan) -> None:
    """The eroded surface (plan points of every layer) with the boundary (contour)."""
    layers = int(plan['layer'].max())
    c = plan[plan['layer'] == 0]
    weld = plan['kind'] == KIND_WELD
    fig = plt.figure(figsize=(8, 6))
    ax = fig.add_subplot(111, projection='3d')
    ax.plot(c['x'], c['y'], c['z'], 'k-', lw=2, label='erosion boundary (contour, layer 0)')
    for k in range(1, layers + 1):
        r = plan[(plan['layer'] == k) & weld]
        ax.scatter(r['x'], r['y'], r['z'], s=1, label=f'layer {k} weld samples')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_zlabel('z (m)')
    ax.set_title('Eroded region: boundary and the layers filling it')
    ax.legend(fontsize=7, loc='upper left')
    _save(fig, out / 'surfaces_boundary.png')


def _layers(out: Path, plan) -> None:
    """Paths of each layer (top view), as Figs. 2.17-2.22, and an outline through each layer's
    bead ends (the job sees the published plan only; the computed per-layer boundary curves of
    Fig. 2.23 are drawn by ``studies layers``), the last panel all nested.
    """
    layers = int(plan['layer'].max())
    c = plan[plan['layer'] == 0]
    n = max(layers, 1)
    cols = min(4, n + 1)
    rows_ = int(np.ceil((n + 1) / cols))
    fig, axs = plt.subplots(rows_, cols, figsize=(4.2 * cols, 3.6 * rows_), squeeze=False)
    outlines = {}
    for k in range(1, n + 1):
        ax = axs[(k - 1) // cols][(k - 1) % cols]
        ax.plot(c['x'], c['y'], 'k-', lw=1)
        r = plan[plan['layer'] == k]
        starts, ends = [], []
        for b in np.unique(r['bead']):
            seg = r[(r['bead'] == b) & (r['kind'] == KIND_WELD)]
            ax.plot(seg['x'], seg['y'], '-', lw=1)
            if len(seg):
                starts.append((seg['x'][0], seg['y'][0]))
                ends.append((seg['x'][-1], seg['y'][-1]))
        if starts:
            ring = np.array(starts + ends[::-1] + starts[:1])
            outlines[k] = ring
            ax.plot(ring[:, 0], ring[:, 1], 'k:', lw=0.8)
        ax.set_title(f'layer {k}: {len(np.unique(r["bead"]))} beads')
        ax.set_aspect('equal')
        ax.set_xlabel('x (m)')
        ax.set_ylabel('y (m)')
    ax = axs[n // cols][n % cols]
    ax.plot(c['x'], c['y'], 'k-', lw=1.5, label='erosion boundary')
    for k, ring in outlines.items():
        ax.plot(ring[:, 0], ring[:, 1], '-', lw=1, label=f'layer {k}')
    ax.set_title('outlines through bead ends (Fig. 2.23: studies layers)')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_aspect('equal')
    ax.legend(fontsize=6, loc='upper left', bbox_to_anchor=(1.02, 1.0))
    for k in range(n + 1, rows_ * cols):
        axs[k // cols][k % cols].axis('off')
    fig.tight_layout()
    _save(fig, out / 'layers_paths.png')


# the thesis's joint figures: positions, velocities, accelerations, each of joints 1-4 then 5-7
JOINT_GROUPS = ((0, 4), (4, 7))
JOINT_QUANTITIES = (('q', 'positions', 'm', 'rad'), ('qd', 'velocities', 'm/s', 'rad/s'),
                    ('qdd', 'accelerations', 'm/s²', 'rad/s²'))


def joint_figure_names(part: str, first: int) -> list[str]:
    """The files of Figs. 7.{first}-7.{first + 5}: part 'contour' (first 8) or 'layer1' (14)."""
    return [f'fig_7_{first + 2 * k + g:02d}_{part}_{quantity}_joints_{lo + 1}-{hi}.png'
            for k, (_, quantity, _, _) in enumerate(JOINT_QUANTITIES)
            for g, (lo, hi) in enumerate(JOINT_GROUPS)]


def _joints(out: Path, runs: tuple[dict, dict], part: str, first: int, what: str,
            group: int) -> None:
    """Joint positions, velocities, accelerations of a path without and with collision
    control (runs), as the thesis draws them: joints 1-4 in one figure and 5-7 in the next,
    one axis per joint (Figs. 7.8-7.13 for the contour, 7.14-7.19 for layer 1); the figures
    of JOINT_GROUPS[group].
    """
    names = joint_figure_names(part, first)
    lo, hi = JOINT_GROUPS[group]
    for k, (key, quantity, unit_rail, unit) in enumerate(JOINT_QUANTITIES):
        number = first + len(JOINT_GROUPS) * k + group
        fig, axs = plt.subplots(hi - lo, 1, figsize=(7.5, 1.7 * (hi - lo) + 1.0), sharex=True)
        for ax, j in zip(axs, range(lo, hi)):
            for run, label in zip(runs, ('without collision control', 'with collision control')):
                ax.plot(run['t'], run[f'{key}_{j + 1}'], lw=0.8, label=label)
            ax.set_ylabel(f'joint {j + 1} ({unit_rail if j == 0 else unit})', fontsize=8)
        axs[-1].set_xlabel('t (s)')
        axs[0].legend(fontsize=7)
        rail = ' (joint 1: the rail)' if lo == 0 else ''
        fig.suptitle(f'Fig. 7.{number}: {what}, {quantity} of joints {lo + 1} to {hi}{rail}',
                     fontsize=10)
        fig.tight_layout()
        _save(fig, out / names[number - first])


def _tool_path(out: Path, plan, tool_exec) -> None:
    """Planned vs executed tool path."""
    r = plan[plan['layer'] == 1]
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot(r['x'], r['y'], '-', lw=2, color='0.7', label='planned (layer 1)')
    if len(tool_exec):
        ax.plot(tool_exec[:, 0], tool_exec[:, 1], '-', lw=0.8, color='C3',
                label='executed (joint driver, forward kinematics)')
    ax.set_aspect('equal')
    ax.set_xlabel('x (m)')
    ax.set_ylabel('y (m)')
    ax.set_title('Torch tip: planned and executed')
    ax.legend()
    _save(fig, out / 'tool_path.png')


def clearances(ik, sol: dict) -> np.ndarray:
    """Distances (N, P, W) of the monitored points to the walls along a solved layer (model
    forward kinematics of its joints).
    """
    Q = np.column_stack([sol[f'q_{k}'] for k in range(1, 8)])
    return np.array([ik.distances(ik.robot.body_poses(q)) for q in Q])


def _clearance(out: Path, free: dict, coll: dict, ik) -> None:
    """Each monitored point's distance to the nearest wall over layer 1, with and without
    collision control; elbow_distance.csv (the elbow) and clearance.csv (every point, wall).
    """
    D_free, D_coll = clearances(ik, free), clearances(ik, coll)
    names = [p[0] for p in ik.points]
    fig, axs = plt.subplots(len(names), 1, figsize=(9, 2.6 * len(names)), squeeze=False,
                            sharex=True)
    for k, (ax, name) in enumerate(zip(axs[:, 0], names)):
        ax.plot(free['t'], D_free[:, k].min(axis=1), lw=1, label='without collision control')
        ax.plot(coll['t'], D_coll[:, k].min(axis=1), lw=1, label='with collision control')
        ax.axhline(ik.settings.distmin, color='k', ls='--', lw=0.8,
                   label='Distmin + the execution margin (the IK keeps)')
        ax.set_ylabel(f'{name} to wall (m)', fontsize=8)
    axs[0, 0].legend(fontsize=7)
    axs[-1, 0].set_xlabel('t (s)')
    fig.suptitle('Layer 1: monitored points to the nearest wall (' +
                 ', '.join(w.name for w in ik.walls) + ')')
    fig.tight_layout()
    _save(fig, out / 'elbow_distance.png')
    write_csv(out / 'elbow_distance.csv', {'t': free['t'], 'free': D_free[:, 0].min(axis=1),
                                           'collision': coll['elbow_distance']})
    cols = {'t': coll['t']}
    for k, name in enumerate(names):
        for w, wall in enumerate(ik.walls):
            cols[f'free_{name}_{wall.name}'] = D_free[:, k, w]
            cols[f'collision_{name}_{wall.name}'] = D_coll[:, k, w]
    write_csv(out / 'clearance.csv', cols)


def loops_cut(out: Path, plan, cut: np.ndarray) -> None:
    """loops_cut.png: the plan's weld beads and contour (x, y) with the points §2.5 cut out
    of the paths' loops (``cut`` (M, 3), m; the planner's markers, namespace loops_cut).
    """
    fig, ax = plt.subplots(figsize=(7, 6))
    weld = plan[(plan['kind'] == KIND_WELD) & (plan['layer'] >= 1)]
    ax.plot(weld['x'], weld['y'], '.', ms=1, color='0.6', label='weld beads, every layer')
    c = plan[plan['layer'] == 0]
    ax.plot(c['x'], c['y'], '-', lw=1, color='C0', label='contour')
    ax.plot(cut[:, 0], cut[:, 1], '.', ms=3, color='C3',
            label=f'cut out of loops (§2.5): {len(cut)} points')
    ax.set_aspect('equal')
    ax.set(xlabel='x (m)', ylabel='y (m)', title='The paths\' loops cut by §2.5 (Fig. 2.26)')
    ax.legend(fontsize=8)
    _save(fig, out / 'loops_cut.png')


def write_all(drawing: Drawing, out: Path, plan, free: dict, coll: dict, tool_exec, ik,
              contour_free: dict, contour_coll: dict) -> None:
    """Every figure of the report, through ``drawing`` but the clearances (their distances
    are the solver's: ``ik``, the solver of the scene, its walls and monitored points).
    """
    drawing.draw(_surfaces, out, plan)
    drawing.draw(_layers, out, plan)
    for group in range(len(JOINT_GROUPS)):
        drawing.draw(_joints, out, (contour_free, contour_coll), 'contour', 8,
                     'the contour of the eroded region', group)
        drawing.draw(_joints, out, (free, coll), 'layer1', 14, 'welding layer 1', group)
    drawing.draw(_tool_path, out, plan, tool_exec)
    _clearance(out, free, coll, ik)


def contact_figures(out: Path, runs) -> None:
    """The contact passes (seed 002; seed 001 Fig. 7.4): the wrist sensor's force along the
    torch axis and the penetration into the true surface (forward kinematics) over time.
    """
    for key, ylabel, name, title in (
            ('force', 'force along the torch axis (N)', 'contact_force.png',
             'Contact passes: wrist-sensor force (setpoint dashed)'),
            ('penetration', 'penetration into the true blade (mm)', 'contact_penetration.png',
             'Contact passes: penetration by forward kinematics (<= 0: out of contact)')):
        fig, axs = plt.subplots(len(runs), 1, figsize=(10, 2.6 * len(runs)), squeeze=False)
        for ax, r in zip(axs[:, 0], runs):
            if key == 'force':
                ax.plot(r.t, r.force, lw=0.7)
                ax.axhline(r.setpoint_n, color='k', ls='--', lw=0.8)
            else:
                ax.plot(r.t_q, 1e3 * r.penetration, lw=0.7)
                ax.axhline(0.0, color='k', lw=0.6)
            ax.axvspan(r.t[0] if len(r.t) else 0.0, r.window[0], color='0.9', lw=0)
            ax.set_title(f'{r.name} ({r.mode}, {r.setpoint_n:g} N)'
                         + (f' - fault: {r.fault}' if r.fault else ''), fontsize=9)
            ax.set_ylabel(ylabel, fontsize=8)
            ax.set_xlabel('t (s, simulated)', fontsize=8)     # each pass has its own span
        axs[-1, 0].set_xlabel('t (s, simulated; grey: the approach to the first point)')
        fig.suptitle(title)
        fig.tight_layout()
        _save(fig, out / name)


def activation(out: Path, free: dict, abrupt: dict, smooth: dict, k: Optional[int]) -> None:
    """Joint velocities around layer 1's point ``k`` (the abrupt switch's largest jump at an
    activation) without collision control, with the abrupt switch and with smooth activation;
    the elbow's distance to its nearest wall; and the rail velocity the collision chain adds
    (the step less the free-mode trial from the same posture: the arm's one redundant motion)
    (issue: collision avoidance, §8.3).
    """
    if k is None:
        return
    window = slice(max(k - 60, 1), k + 60)
    labels = ((free, 'without collision control'), (abrupt, 'abrupt switch'),
              (smooth, 'smooth activation'))
    fig, axs = plt.subplots(3, 3, figsize=(15, 9), sharex=True)
    for j, ax in enumerate(axs.ravel()[:7]):
        for sol, label in labels:
            t = sol['t'][window]
            qd = np.gradient(sol[f'q_{j + 1}'][window], t)
            ax.plot(t, qd, lw=1, label=label)
        ax.set_title(f'joint {j + 1} velocity', fontsize=9)
        ax.set_ylabel('velocity (m/s)' if j == 0 else 'velocity (rad/s)', fontsize=8)
    ax = axs.ravel()[7]
    for sol, label in labels:
        ax.plot(sol['t'][window], sol['elbow_distance'][window] * 1e3, lw=1, label=label)
    ax.set_title('elbow to its nearest wall', fontsize=9)
    ax.set_ylabel('distance (mm)', fontsize=8)
    ax = axs.ravel()[8]
    ax.plot([], [])                      # keep the colours of the other panels
    for sol, label in labels[1:]:
        t = sol['t']
        added = (sol['q_1'][1:] - sol['q_free_step_1'][1:]) / np.diff(t)
        ax.plot(t[1:][window], added[window.start - 1:window.stop - 1], lw=1,
                label=label)
    ax.set_title('rail velocity the collision chain adds', fontsize=9)
    ax.set_ylabel('velocity (m/s)', fontsize=8)
    for ax in axs.ravel():
        ax.axvline(abrupt['t'][k], color='k', lw=0.6, ls=':')
    for ax in axs[-1]:
        ax.set_xlabel('t (s)')
    axs[0, 0].legend(fontsize=7)
    fig.suptitle('Layer 1: where the abrupt switch jumps most at an activation of collision '
                 'control (dotted)')
    fig.tight_layout()
    _save(fig, out / 'activation.png')
