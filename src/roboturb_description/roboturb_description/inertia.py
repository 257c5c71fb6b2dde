"""Inertial data of the Roboturb's links (``data/roboturb_dynamics.yaml``, estimates). No ROS."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np
import yaml

from .model import data_path

G0 = 9.81   # m/s^2 (the seeds do not state their value)


def box_inertia(m: float, L: float, H: float, W: float) -> np.ndarray:
    """Inertia (3, 3) at the centre of a uniform box of mass m, L along x, H along y, W along z."""
    return np.diag([m * (H ** 2 + W ** 2) / 12, m * (L ** 2 + W ** 2) / 12,
                    m * (L ** 2 + H ** 2) / 12])


@dataclass
class LinkInertia:
    """Mass (kg), centre of mass (3,) in the link frame (m), inertia at the com (3, 3)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray


def load_inertias(path: Optional[Path] = None) -> tuple[dict[str, LinkInertia], float]:
    """The links' inertial data {link: LinkInertia} and gravity (m/s^2)."""
    path = Path(path) if path else data_path('roboturb_dynamics')
    with open(path) as f:
        data = yaml.safe_load(f)
    out = {}
    for name, d in (data.get('links') or {}).items():
        m = float(d['mass'])
        if 'box' in d:
            inertia = box_inertia(m, *[float(v) for v in d['box']])
        elif 'inertia_diag' in d:
            inertia = np.diag([float(v) for v in d['inertia_diag']])
        else:
            raise ValueError(f'{path}: link {name!r} needs box or inertia_diag')
        out[name] = LinkInertia(m, np.array([float(v) for v in d['com']]), inertia)
    return out, float(data.get('gravity', G0))
