"""Seed 001, §2.4-2.5 on the planner: the layers of the default blade's weld (Figs. 2.17-2.22),
every layer's boundary as the computed intersection curve (Fig. 2.23), and loops in parallel
paths (Figs. 2.24-2.26) on a surface where they form: a wavy reference path whose bends are
tighter than the accumulated offset. Shown without loop removal (loops appear and propagate),
with the removal of §2.5 alone (the points cut out marked) and with the planner's default
3 mm smoothing, which is not in the thesis and keeps loops from forming at all.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from roboturb_planner.bezier import BezierNetwork
from roboturb_planner.paths import PathSettings, find_self_crossing, parallel_paths, resample
from roboturb_planner.planner import plan_weld
from roboturb_sim.blade import blade_grid

from .output import save_png, write_table

U_LABEL, V_LABEL = 'u (patch parameter, 1)', 'v (patch parameter, 1)'

SEED_LAYERS = 6
LOOP_CASES = (('no removal, no smoothing', False, 0.0),
              ('removal of §2.5, no smoothing', True, 0.0),
              ('removal + 3 mm smoothing (planner default)', True, 0.003))


def wavy_plate() -> tuple[BezierNetwork, np.ndarray]:
    """A plate 200 x 150 mm bent 20 mm along x (grid 5 mm) and a reference path across it
    waving 6 mm with a 67 mm period (bend radius about 19 mm: six 3 mm offsets reach it).
    """
    x, y = np.linspace(0.0, 0.2, 41), np.linspace(0.0, 0.15, 31)
    X, Y = np.meshgrid(x, y)
    S = BezierNetwork.from_grid(np.dstack([X, Y, 0.02 * np.sin(np.pi * X / 0.2)]))
    umax, _ = S.domain()
    u = np.linspace(0.0, umax, 400)
    v = 8.0 + 1.2 * np.sin(2 * np.pi * u / (umax / 3))
    return S, resample(S, np.column_stack([u, v]), 0.001)


def loop_study() -> list[dict]:
    """Parallel paths (dc/2 = 3 mm, w = 3 mm) towards decreasing v for each case."""
    S, ref = wavy_plate()
    out = []
    for label, remove, smooth in LOOP_CASES:
        st = PathSettings(dc_path=0.003, w=0.003, dense_step=0.001, remove_loops=remove,
                          smooth_window=smooth, max_paths=25)
        removed: list = []
        paths, cut = parallel_paths(S, ref, st, np.array([0.0, 0.0, 1.0]), -1.0, removed)
        looped = [k for k, p in enumerate(paths) if find_self_crossing(p) is not None]
        out.append({'label': label, 'paths': paths, 'cut': cut, 'removed': removed,
                    'looped': looped})
    return out


def _xyz(S: BezierNetwork, uv: np.ndarray) -> np.ndarray:
    return S.points(uv[:, 0], uv[:, 1])


def _layer_figures(out: Path, summary: dict) -> None:
    """Figs. 2.17-2.23 on the default plan, their CSVs; layer counts into summary."""
    r = plan_weld(blade_grid())
    S = r.eroded
    summary['layers'] = len(r.layers)
    bead_rows, boundary_rows = [], []
    colors = plt.cm.viridis(np.linspace(0, 1, max(len(r.layers), 1)))
    for layer in r.layers:
        for b, bead in enumerate(layer.beads):
            p = _xyz(S, bead.uv)
            bead_rows += [(layer.k, b, bead.path, *x) for x in p]
        for i, lp in enumerate(layer.loops):
            boundary_rows += [(layer.k, i, *x) for x in lp.xyz]
    for layer in r.layers[:SEED_LAYERS]:
        fig, ax = plt.subplots(figsize=(6.5, 5))
        for other in r.layers:
            for lp in other.loops:
                ax.plot(lp.xyz[:, 0], lp.xyz[:, 1], color='0.8', lw=0.6)
        for lp in layer.loops:
            ax.plot(lp.xyz[:, 0], lp.xyz[:, 1], 'k', lw=1.2)
        for bead in layer.beads:
            p = _xyz(S, bead.uv)
            ax.plot(p[:, 0], p[:, 1], color='tab:red' if bead.path % 2 == 0 else 'tab:blue',
                    lw=1)
        ax.set(aspect='equal', xlabel='x (m)', ylabel='y (m)',
               title=f'Fig. 2.{16 + layer.k}: layer {layer.k}: {len(layer.beads)} beads on '
                     f'{"odd" if layer.k % 2 else "even"} paths, offset {layer.offset * 1e3:.0f}'
                     f' mm')
        save_png(fig, out / f'fig_2_{16 + layer.k}_layer_{layer.k}.png')
        summary[f'layer_{layer.k}_beads'] = len(layer.beads)
    fig, ax = plt.subplots(figsize=(6.5, 5))
    for layer, c in zip(r.layers, colors):
        for i, lp in enumerate(layer.loops):
            ax.plot(lp.xyz[:, 0], lp.xyz[:, 1], color=c, lw=1.2,
                    label=f'layer {layer.k}' if i == 0 else None)
    ax.set(aspect='equal', xlabel='x (m)', ylabel='y (m)',
           title='Fig. 2.23: boundary of each layer (computed intersection curves)')
    ax.legend(fontsize=7)
    save_png(fig, out / 'fig_2_23_layer_boundaries.png')
    write_table(out / 'fig_2_17-2_22_beads.csv', ('layer', 'bead', 'path', 'x', 'y', 'z'),
                bead_rows)
    write_table(out / 'fig_2_23_layer_boundaries.csv', ('layer', 'loop', 'x', 'y', 'z'),
                boundary_rows)


def _loop_figures(out: Path, summary: dict) -> None:
    """Figs. 2.24-2.26 on the wavy plate, their CSV; loop counts into summary."""
    cases = loop_study()
    path_rows = []
    for c, case in enumerate(cases):
        for k, p in enumerate(case['paths']):
            path_rows += [(c, k, *x) for x in p]
        summary[f'loops_{c}_paths_with_loops'] = len(case['looped'])
        summary[f'loops_{c}_cut'] = case['cut']
    write_table(out / 'fig_2_24-2_26_paths.csv', ('case', 'path', 'u', 'v'), path_rows)
    raw = cases[0]
    first = raw['looped'][0] if raw['looped'] else None
    fig, ax = plt.subplots(figsize=(7, 4.5))
    if first is not None:
        for k in range(max(first - 2, 0), first + 1):
            p = raw['paths'][k]
            ax.plot(p[:, 0], p[:, 1], lw=1.5 if k == first else 0.8,
                    label=f'path {k}' + (' (first loop)' if k == first else ''))
        j, i = find_self_crossing(raw['paths'][first])
        seg = raw['paths'][first][j:i + 1]
        ax.plot(seg[:, 0], seg[:, 1], 'r.', ms=3, label='the loop')
        lo, hi = seg.min(axis=0), seg.max(axis=0)
        pad = 2.5 * (hi - lo).max() + 0.5
        ax.set(xlim=(lo[0] - pad, hi[0] + pad), ylim=(lo[1] - pad, hi[1] + pad))
    ax.set(xlabel=U_LABEL, ylabel=V_LABEL,
           title='Fig. 2.24: a loop appears where the bend is tighter than the offset')
    ax.legend(fontsize=7)
    save_png(fig, out / 'fig_2_24_loop_appears.png')
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5), sharey=True)
    for ax, case in zip(axes, cases):
        for k, p in enumerate(case['paths']):
            ax.plot(p[:, 0], p[:, 1], color='tab:red' if k in case['looped'] else 'tab:blue',
                    lw=0.7)
        ax.set(xlabel=U_LABEL, title=f'{case["label"]}\n{len(case["looped"])} paths with '
                                     f'loops, {case["cut"]} loops cut')
    axes[0].set_ylabel(V_LABEL)
    fig.suptitle('Fig. 2.25: the set of paths (red: paths with a loop)', fontsize=10)
    fig.tight_layout()
    save_png(fig, out / 'fig_2_25_paths_with_and_without_removal.png')
    fig, ax = plt.subplots(figsize=(9, 4.5))
    case = cases[1]
    for p in case['paths']:
        ax.plot(p[:, 0], p[:, 1], color='tab:blue', lw=0.6)
    for k, pts in enumerate(case['removed']):
        ax.plot(pts[:, 0], pts[:, 1], 'r.', ms=2, label='points eliminated' if k == 0 else None)
    n_removed = sum(len(x) for x in case['removed'])
    ax.set(xlabel=U_LABEL, ylabel=V_LABEL, title=f'Fig. 2.26: points eliminated to cut the loops '
                                         f'({case["cut"]} loops, {n_removed} points)')
    ax.legend(fontsize=7)
    save_png(fig, out / 'fig_2_26_points_eliminated.png')


def run(out: Path) -> dict:
    """Write Figs. 2.17-2.26 and their numbers; return layer and loop counts."""
    out.mkdir(parents=True, exist_ok=True)
    summary: dict = {}
    _layer_figures(out, summary)
    _loop_figures(out, summary)
    return summary
