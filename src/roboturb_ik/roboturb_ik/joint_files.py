"""Joint trajectories in the Roboturb file format (seed 001, §7) and as CSV.

The Roboturb format: three ASCII .dat files (positions, velocities, accelerations), seven
columns (one per joint, joint_1 .. joint_7), one row per trajectory point. Optionally scaled to
encoder counts ("scaled to the range of each joint's encoder", §7.3.1.1) with counts per unit
from the model data. All files are written atomically.
"""

from __future__ import annotations

import io
from pathlib import Path
from typing import Optional, Sequence

import numpy as np

from roboturb_msgs_py.files import write_text_atomic

DAT_KINDS = ('positions', 'velocities', 'accelerations')


def _table(a: np.ndarray, fmt: str) -> str:
    buf = io.StringIO()
    np.savetxt(buf, a, fmt=fmt)
    return buf.getvalue()


def write_dat(folder: Path, stem: str, q: np.ndarray, qd: np.ndarray, qdd: np.ndarray,
              counts_per_unit: Optional[Sequence[float]] = None) -> list[Path]:
    """Write <stem>_positions.dat, _velocities.dat, _accelerations.dat; returns the paths.

    Units SI (m, rad and their rates) or, with counts_per_unit (7,), encoder counts (and
    counts/s, counts/s^2).
    """
    scale = np.ones(q.shape[1]) if counts_per_unit is None else np.asarray(counts_per_unit, float)
    if scale.shape != (q.shape[1],):
        raise ValueError(f'counts_per_unit needs {q.shape[1]} values, got {scale.shape}')
    paths = []
    fmt = '%.6f' if counts_per_unit is not None else '%.12e'
    for kind, a in zip(DAT_KINDS, (q, qd, qdd)):
        path = Path(folder) / f'{stem}_{kind}.dat'
        write_text_atomic(path, _table(a * scale, fmt))
        paths.append(path)
    return paths


def read_dat(folder: Path, stem: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Read the three .dat files back as (N, 7) arrays each."""
    return tuple(np.loadtxt(Path(folder) / f'{stem}_{k}.dat', ndmin=2) for k in DAT_KINDS)


def write_csv(path: Path, columns: dict[str, np.ndarray]) -> None:
    """CSV with a header line from named 1-D (N,) or 2-D (N, k) columns (k -> name_1..name_k)."""
    names, cols = [], []
    for name, a in columns.items():
        a = np.asarray(a, dtype=float)
        if a.ndim == 1:
            names.append(name)
            cols.append(a[:, None])
        else:
            names += [f'{name}_{k + 1}' for k in range(a.shape[1])]
            cols.append(a)
    data = np.hstack(cols)
    buf = io.StringIO()
    buf.write(','.join(names) + '\n')
    np.savetxt(buf, data, delimiter=',', fmt='%.12g')
    write_text_atomic(Path(path), buf.getvalue())


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """Columns of a CSV written by write_csv (or any numeric CSV with a header)."""
    with open(path) as f:
        header = f.readline().strip().split(',')
    data = np.loadtxt(path, delimiter=',', skiprows=1, ndmin=2)
    return {name: data[:, k] for k, name in enumerate(header)}
