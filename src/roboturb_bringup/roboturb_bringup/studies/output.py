"""Where a study's numbers and figures go: PNG and CSV files, written atomically."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use('Agg')
import numpy as np  # noqa: E402

from roboturb_ik.joint_files import write_csv  # noqa: E402
from roboturb_msgs_py.figure_files import write_figure_png  # noqa: E402
from roboturb_msgs_py.files import write_text_atomic  # noqa: E402


def save_png(fig, path: Path) -> Path:
    """Save and close a matplotlib figure as PNG (atomically, its axes' labels inside)."""
    return write_figure_png(fig, path, dpi=100)


def finish_figure(fig, axes, title: str, path: Path, legend_size: int = 8) -> Path:
    """Grid and legend on each axis, the figure's title, tight layout, saved as PNG."""
    for ax in np.ravel(axes):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=legend_size)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_png(fig, path)


def write_table(path: Path, header: Sequence[str], rows: Sequence[Sequence]) -> Path:
    """CSV of rows (numbers full precision, text quoted where it needs it) under a header."""
    def cell(v) -> str:
        if isinstance(v, (float, np.floating)):
            return repr(float(v))
        return str(v)

    text = io.StringIO()
    writer = csv.writer(text, lineterminator='\n')
    writer.writerow(header)
    writer.writerows([cell(v) for v in r] for r in rows)
    write_text_atomic(path, text.getvalue())
    return path


def write_columns(path: Path, columns: dict[str, np.ndarray]) -> Path:
    """CSV of equal-length numeric columns (a 2-D (N, k) column gives name_1..name_k)."""
    write_csv(path, columns)
    return path
