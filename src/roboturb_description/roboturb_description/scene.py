"""The scene as data: obstacle planes the arm must keep away from and the monitored points of
the arm (ARCHITECTURE.md, "The robot and the cell as data"; seed 001, §4.4, §7.3). No ROS.

A scene file::

    distmin: 0.03                 # m, distance below which a collision chain holds a point
    planes:                       # a point on the plane and its unit normal to the free side
      - {name: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 1.0, 0.0]}
    monitored:                    # points of the arm: URDF link + offset in the link frame
      - {name: elbow, link: forearm, xyz: [0.0, 0.0, 0.0]}
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import yaml

from .model import number, unit, vector


class SceneError(ValueError):
    """A scene file or value is malformed; the message names the file, entry and field."""


@dataclass
class Plane:
    """An obstacle plane: a point on it and its unit normal towards the free side (m)."""

    name: str
    point: np.ndarray
    normal: np.ndarray

    def __post_init__(self) -> None:
        self.point = np.asarray(self.point, dtype=float).reshape(3)
        if not np.all(np.isfinite(self.point)):
            raise SceneError(f'plane {self.name!r}: point must be finite')
        try:
            self.normal = unit(self.normal, f'plane {self.name!r} normal')
        except ValueError as e:
            raise SceneError(str(e)) from None

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance (m) of points p (..., 3): positive on the free side."""
        return (np.asarray(p, dtype=float) - self.point) @ self.normal


@dataclass
class MonitoredPoint:
    """A point of the arm kept Distmin away from every plane: a URDF link and an offset (m)."""

    name: str
    link: str
    xyz: np.ndarray


@dataclass
class Scene:
    """Obstacle planes, monitored points and Distmin."""

    distmin: float = 0.03
    planes: list[Plane] = field(default_factory=list)
    monitored: list[MonitoredPoint] = field(default_factory=list)
    source: str = ''
    digest: str = ''                  # sha256 of the file's bytes (first 12 hex digits)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.distmin) and self.distmin > 0):
            raise SceneError(f'{self.source or "scene"}: distmin must be positive, '
                             f'got {self.distmin}')


def default_scene_path() -> Path:
    """The installed default scene (``share/roboturb_description/config/scene.yaml``), or the
    source tree's when the package is not installed.
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('roboturb_description')) / 'config' / 'scene.yaml'
    except (ImportError, LookupError, ValueError):
        here = Path(str(resources.files('roboturb_description')))
        return here.parent / 'config' / 'scene.yaml'


def _entries(data: dict, key: str, where: str) -> list[dict]:
    items = data.get(key) or []
    if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
        raise SceneError(f'{where}: {key} must be a list of mappings')
    return items


def scene_from_dict(data: Any, where: str = 'scene') -> Scene:
    """Build and validate a Scene from parsed YAML (raises SceneError naming entry and field)."""
    if not isinstance(data, dict):
        raise SceneError(f'{where}: expected a mapping with distmin, planes, monitored')
    try:
        distmin = number(data.get('distmin', 0.03), f'{where}: distmin')
        planes = []
        for k, p in enumerate(_entries(data, 'planes', where)):
            w = f'{where}: planes[{k}]'
            planes.append(Plane(str(p.get('name', f'plane_{k}')),
                                vector(p.get('point'), 3, f'{w}.point'),
                                vector(p.get('normal'), 3, f'{w}.normal')))
        monitored = []
        for k, m in enumerate(_entries(data, 'monitored', where)):
            w = f'{where}: monitored[{k}]'
            if 'link' not in m:
                raise SceneError(f'{w}: missing key \'link\'')
            monitored.append(MonitoredPoint(str(m.get('name', f'point_{k}')), str(m['link']),
                                            vector(m.get('xyz', [0, 0, 0]), 3, f'{w}.xyz')))
    except SceneError:
        raise
    except ValueError as e:
        raise SceneError(str(e)) from None
    names = [p.name for p in planes]
    if len(set(names)) != len(names):
        raise SceneError(f'{where}: plane names must be unique, got {names}')
    return Scene(distmin, planes, monitored, where)


MAX_SCENE_BYTES = 1 << 20             # a scene file is a few kB; larger is not a scene

# the value of a node's ``scene_file`` parameter that means "no obstacles" (contract v3); the
# empty string means the installed default scene
NO_SCENE = 'none'


def load_scene(path: Union[str, Path, None] = None) -> Scene:
    """Load a scene file (default: the installed default scene)."""
    path = Path(path) if path else default_scene_path()
    try:
        size = path.stat().st_size
        if size > MAX_SCENE_BYTES:
            raise SceneError(f'scene file {str(path)!r} is {size} bytes, above the '
                             f'{MAX_SCENE_BYTES} bytes a scene may have')
        raw = path.read_bytes()
    except OSError as e:
        raise SceneError(f'scene file {str(path)!r} cannot be read: {e.strerror}') from None
    try:
        data = yaml.safe_load(raw.decode('utf-8'))
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise SceneError(f'scene file {str(path)!r} is not valid YAML: {e}') from None
    scene = scene_from_dict(data, str(path))
    scene.digest = hashlib.sha256(raw).hexdigest()[:12]
    return scene


def scene_parameter(value: str) -> Optional[Scene]:
    """The scene a node's ``scene_file`` parameter names: '' the installed default scene,
    ``none`` no obstacles (None), anything else a file (raises SceneError with the reason).
    """
    if value.strip().lower() == NO_SCENE:
        return None
    return load_scene(value or None)


def describe_scene(scene: Optional[Scene]) -> str:
    """One line for logs and /diagnostics: the file and its hash, or 'no obstacles'."""
    if scene is None:
        return f'no obstacles (scene_file:={NO_SCENE})'
    return (f'scene {scene.source} (sha256 {scene.digest}): {len(scene.planes)} walls, '
            f'{len(scene.monitored)} monitored points, distmin {scene.distmin:g} m')
