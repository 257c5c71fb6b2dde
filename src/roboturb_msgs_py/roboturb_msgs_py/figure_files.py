"""Figures as PNG files that say what they plot: each axis's labels are kept in the PNG's text
chunk ``Axes`` (JSON), written atomically; the rule every figure follows (each axis labelled
with its quantity and unit, time in s) checked from the file alone. matplotlib and Pillow are
imported only when a figure is written or read.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from .files import PathLike, atomic_path

UNIT = re.compile(r'\([^()]+\)|\[[^\[\]]+\]')       # "x (m)", "t (s, simulated)", "[mm]"
TIME = re.compile(r'^(t|time)\b', re.IGNORECASE)
SECONDS = re.compile(r'[(\[]s\b')


def axes_labels(fig) -> list[dict]:
    """Per axis of a matplotlib figure: title, x, y (z for 3D) labels, a shared axis's label
    taken from the sibling that carries it, and whether it is a colorbar or switched off.
    """
    out = []
    for ax in fig.axes:
        entry = {'title': ax.get_title(), 'x': _label(ax, 'x'), 'y': _label(ax, 'y'),
                 'colorbar': hasattr(ax, '_colorbar'),
                 'off': not getattr(ax, '_axis3don', ax.axison)}
        if hasattr(ax, 'get_zlabel'):
            entry['z'] = ax.get_zlabel()
        out.append(entry)
    return out


def _label(ax, which: str) -> str:
    own = getattr(ax, f'get_{which}label')()
    if own:
        return own
    shared = getattr(ax, f'get_shared_{which}_axes')().get_siblings(ax)
    return next((getattr(a, f'get_{which}label')() for a in shared
                 if getattr(a, f'get_{which}label')()), '')


def write_figure_png(fig, path: PathLike, dpi: int = 100) -> Path:
    """Save a matplotlib figure as PNG atomically with its axes_labels in the ``Axes`` text
    chunk, and close it.
    """
    import matplotlib.pyplot as plt
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format='png',
                    metadata={'Axes': json.dumps(axes_labels(fig))})
    plt.close(fig)
    return path


def read_axes_labels(path: PathLike) -> list[dict]:
    """The axes_labels a PNG was written with (ValueError if it carries none)."""
    from PIL import Image
    with Image.open(path) as im:
        text = im.info.get('Axes')
    if text is None:
        raise ValueError(f'{path}: no Axes text chunk (not written by write_figure_png)')
    return json.loads(text)


def unlabelled(axes: list[dict]) -> list[str]:
    """What breaks the rule, as 'axis k: x label ...' lines: a shown axis (not a colorbar's
    short side, not switched off) without a label, a label without a unit, time not in s.
    """
    faults = []
    for k, a in enumerate(axes):
        if a['off']:
            continue
        names = [n for n in ('x', 'y', 'z') if n in a]
        if a['colorbar']:
            names = [n for n in names if a[n]] or ['y']
        for n in names:
            label = a[n]
            where = f'axis {k} ({a["title"][:40]!r}): {n} label {label!r}'
            if not label:
                faults.append(f'{where} missing')
            elif not UNIT.search(label):
                faults.append(f'{where} has no unit')
            elif TIME.match(label) and not SECONDS.search(label):
                faults.append(f'{where}: time not in s')
    return faults
