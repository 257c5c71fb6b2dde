"""The scene as data: the obstacles the arm must keep away from (planes, cylinders, triangle
meshes), the arm's volumes kept away from them and its monitored points (ARCHITECTURE.md, "The
robot and the cell as data", scene v3; seed 001, §4.4, §7.3). No ROS.

A scene file::

    distmin: 0.03                 # m, distance below which a collision chain holds a point
    planes:                       # a point on the plane and its unit normal to the free side
      - {name: wall, point: [0.0, 0.0, 0.0], normal: [0.0, 1.0, 0.0]}
    cylinders:                    # axis point, axis direction, radius; free: inside | outside
      - {name: band, point: [0, 0, 0], axis: [0, 0, 1], radius: 1.2, free: inside}
    meshes:                       # binary/ASCII STL or PLY, path relative to the scene file;
      - {name: next_blade, file: next_blade.stl}     # free side: where the normals point
    links: [arm, forearm]         # capsules of roboturb_description's volumes kept Distmin away
    monitored:                    # points of the arm: URDF link + offset in the link frame
      - {name: elbow, link: forearm, xyz: [0.0, 0.0, 0.0]}

A mesh's triangle normals follow its vertex order (right-hand rule, as STL's normals must).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np
import yaml

from .mesh_file import MeshError, read_mesh
from .model import number, unit, vector


class SceneError(ValueError):
    """A scene file or value is malformed; the message names the file, entry and field."""


def _point_and_direction(what: str, point, direction, name: str
                         ) -> tuple[np.ndarray, np.ndarray]:
    """An obstacle's finite point (3,) and unit ``name`` direction (3,); SceneError naming
    ``what`` otherwise.
    """
    point = np.asarray(point, dtype=float).reshape(3)
    if not np.all(np.isfinite(point)):
        raise SceneError(f'{what}: point must be finite')
    try:
        return point, unit(direction, f'{what} {name}')
    except ValueError as e:
        raise SceneError(str(e)) from None


@dataclass
class Plane:
    """An obstacle plane: a point on it and its unit normal towards the free side (m)."""

    name: str
    point: np.ndarray
    normal: np.ndarray

    def __post_init__(self) -> None:
        self.point, self.normal = _point_and_direction(f'plane {self.name!r}', self.point,
                                                       self.normal, 'normal')

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance (m) of points p (..., 3): positive on the free side."""
        return (np.asarray(p, dtype=float) - self.point) @ self.normal

    def summary(self) -> dict:
        """The plane as plain data (reports)."""
        return {'kind': 'plane', 'point': self.point.tolist(), 'normal': self.normal.tolist()}


FREE_SIDES = ('inside', 'outside')


@dataclass
class Cylinder:
    """An obstacle cylinder (infinite): a point on its axis, the unit axis, the radius (m) and
    the side the arm lives on (``inside``: a band around the arm; ``outside``: a post).
    """

    name: str
    point: np.ndarray
    axis: np.ndarray
    radius: float
    free: str = 'inside'

    def __post_init__(self) -> None:
        self.point, self.axis = _point_and_direction(f'cylinder {self.name!r}', self.point,
                                                     self.axis, 'axis')
        if not (np.isfinite(self.radius) and self.radius > 0):
            raise SceneError(f'cylinder {self.name!r}: radius must be positive, '
                             f'got {self.radius}')
        if self.free not in FREE_SIDES:
            raise SceneError(f'cylinder {self.name!r}: free must be one of {FREE_SIDES}, '
                             f'got {self.free!r}')

    def distance(self, p: np.ndarray) -> np.ndarray:
        """Signed distance (m) of points p (..., 3) to the surface: positive on the free side."""
        v = np.asarray(p, dtype=float) - self.point
        rho = np.linalg.norm(v - (v @ self.axis)[..., None] * self.axis, axis=-1)
        return self.radius - rho if self.free == 'inside' else rho - self.radius

    def summary(self) -> dict:
        """The cylinder as plain data (reports)."""
        return {'kind': 'cylinder', 'point': self.point.tolist(), 'axis': self.axis.tolist(),
                'radius': float(self.radius), 'free': self.free}


@dataclass
class Mesh:
    """An obstacle surface of triangles: vertices (V, 3) m in roboturb_base, faces (F, 3)
    vertex indices; the free side is where the face normals (right-hand rule) point.
    """

    name: str
    file: str
    vertices: np.ndarray
    faces: np.ndarray

    @property
    def triangles(self) -> np.ndarray:
        """(F, 3, 3): the corners of each face, m."""
        return self.vertices[self.faces]

    @property
    def normals(self) -> np.ndarray:
        """(F, 3) unit face normals by the vertex order."""
        t = self.triangles
        n = np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0])
        return n / np.linalg.norm(n, axis=1)[:, None]

    def summary(self) -> dict:
        """The mesh as plain data (reports): its file, size and bounding box."""
        return {'kind': 'mesh', 'file': self.file, 'triangles': int(len(self.faces)),
                'box_min': self.vertices.min(axis=0).tolist(),
                'box_max': self.vertices.max(axis=0).tolist()}


# a wall's kind in the compiled kernels (kernels.wall_distance, distance_kernel)
PLANE, BAND, POST, MESH = 0, 1, 2, 3


def _wall_row(w) -> tuple[int, np.ndarray, float, np.ndarray]:
    if isinstance(w, Plane):
        return PLANE, w.normal, float(w.normal @ w.point), w.point
    if isinstance(w, Cylinder):
        return (BAND if w.free == 'inside' else POST), w.axis, w.radius, w.point
    return MESH, np.zeros(3), 0.0, np.zeros(3)


def wall_arrays(walls: list) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The walls an avoider keeps away from, in order, as the arrays the kernels read
    (distance_kernel.segment_distance): kind (W,); a plane's normal, a cylinder's axis (W, 3);
    n . point or the radius (W,); a point of the plane or of the axis (W, 3); a mesh's rows are
    zeros (its triangles are in mesh_tree.wall_tree's tree).
    """
    rows = [_wall_row(w) for w in walls]
    return (np.array([r[0] for r in rows], dtype=np.int64),
            np.array([r[1] for r in rows], dtype=float).reshape(-1, 3),
            np.array([r[2] for r in rows], dtype=float),
            np.array([r[3] for r in rows], dtype=float).reshape(-1, 3))


@dataclass
class MonitoredPoint:
    """A point of the arm kept Distmin away from every plane: a URDF link and an offset (m)."""

    name: str
    link: str
    xyz: np.ndarray


# m: the clearance a scene file keeps when it names none (the thesis's 30 mm, §7.3)
DISTMIN_DEFAULT = 0.03


@dataclass
class Scene:
    """Obstacles (planes, cylinders, meshes), the arm's volumes and points kept away, Distmin."""

    distmin: float = DISTMIN_DEFAULT
    planes: list[Plane] = field(default_factory=list)
    monitored: list[MonitoredPoint] = field(default_factory=list)
    cylinders: list[Cylinder] = field(default_factory=list)
    meshes: list[Mesh] = field(default_factory=list)
    links: list[str] = field(default_factory=list)
    source: str = ''
    digest: str = ''                  # sha256 of the file's bytes (first 12 hex digits)

    def __post_init__(self) -> None:
        if not (np.isfinite(self.distmin) and self.distmin > 0):
            raise SceneError(f'{self.source or "scene"}: distmin must be positive, '
                             f'got {self.distmin}')

    @property
    def walls(self) -> list:
        """What the IK and the guard keep the arm from: every obstacle (planes, cylinders,
        meshes).
        """
        return self.obstacles

    @property
    def slides(self) -> bool:
        """Whether a capsule's point nearest a wall can be inside its segment (a post or a
        mesh), so that its two ends are not enough to watch (volumes.watched_points).
        """
        return bool(self.meshes) or any(c.free != 'inside' for c in self.cylinders)

    @property
    def obstacles(self) -> list:
        """Every obstacle: planes, then cylinders, then meshes."""
        return [*self.planes, *self.cylinders, *self.meshes]


def default_scene_path(name: str = 'scene.yaml') -> Path:
    """The installed default scene (``share/roboturb_description/config/scene.yaml``), or the
    source tree's when the package is not installed; ``name``: another of the installed scenes
    (``scene_planes.yaml``, ``scene_chapter7.yaml``).
    """
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('roboturb_description')) / 'config' / name
    except (ImportError, LookupError, ValueError):
        here = Path(str(resources.files('roboturb_description')))
        return here.parent / 'config' / name


def _entries(data: dict, key: str, where: str) -> list[dict]:
    items = data.get(key) or []
    if not isinstance(items, list) or not all(isinstance(x, dict) for x in items):
        raise SceneError(f'{where}: {key} must be a list of mappings')
    return items


def _planes(data: dict, where: str) -> list[Plane]:
    out = []
    for k, p in enumerate(_entries(data, 'planes', where)):
        w = f'{where}: planes[{k}]'
        out.append(Plane(str(p.get('name', f'plane_{k}')), vector(p.get('point'), 3, f'{w}.point'),
                         vector(p.get('normal'), 3, f'{w}.normal')))
    return out


def _cylinders(data: dict, where: str) -> list[Cylinder]:
    out = []
    for k, c in enumerate(_entries(data, 'cylinders', where)):
        w = f'{where}: cylinders[{k}]'
        out.append(Cylinder(str(c.get('name', f'cylinder_{k}')),
                            vector(c.get('point'), 3, f'{w}.point'),
                            vector(c.get('axis'), 3, f'{w}.axis'),
                            number(c.get('radius'), f'{w}.radius'),
                            str(c.get('free', 'inside'))))
    return out


def _meshes(data: dict, where: str, folder: Path) -> list[Mesh]:
    out = []
    for k, m in enumerate(_entries(data, 'meshes', where)):
        w = f'{where}: meshes[{k}]'
        if not isinstance(m.get('file'), str) or not m['file'].strip():
            raise SceneError(f'{w}: missing key \'file\' (a path relative to the scene file)')
        name = str(m.get('name', f'mesh_{k}'))
        try:
            vertices, faces = read_mesh(folder / m['file'])
        except MeshError as e:
            raise SceneError(f'{w} ({name}): {e}') from None
        out.append(Mesh(name, m['file'], vertices, faces))
    return out


def _monitored(data: dict, where: str) -> list[MonitoredPoint]:
    out = []
    for k, m in enumerate(_entries(data, 'monitored', where)):
        w = f'{where}: monitored[{k}]'
        if 'link' not in m:
            raise SceneError(f'{w}: missing key \'link\'')
        out.append(MonitoredPoint(str(m.get('name', f'point_{k}')), str(m['link']),
                                  vector(m.get('xyz', [0, 0, 0]), 3, f'{w}.xyz')))
    return out


def _links(data: dict, where: str) -> list[str]:
    links = data.get('links') or []
    if not isinstance(links, list) or not all(isinstance(x, str) for x in links):
        raise SceneError(f'{where}: links must be a list of volume names, got {links!r}')
    return list(links)


def scene_from_dict(data: Any, where: str = 'scene', folder: Optional[Path] = None) -> Scene:
    """Build and validate a Scene from parsed YAML (raises SceneError naming entry and field).

    folder: where mesh files are looked up (the scene file's folder; default the working one).
    """
    if not isinstance(data, dict):
        raise SceneError(f'{where}: expected a mapping with distmin, planes, cylinders, meshes, '
                         'links, monitored')
    try:
        distmin = number(data.get('distmin', DISTMIN_DEFAULT), f'{where}: distmin')
        planes, cylinders = _planes(data, where), _cylinders(data, where)
        meshes = _meshes(data, where, folder or Path.cwd())
        monitored, links = _monitored(data, where), _links(data, where)
    except SceneError:
        raise
    except ValueError as e:
        raise SceneError(str(e)) from None
    names = [o.name for o in (*planes, *cylinders, *meshes)]
    if len(set(names)) != len(names):
        raise SceneError(f'{where}: obstacle names must be unique, got {names}')
    return Scene(distmin, planes, monitored, cylinders, meshes, links, where)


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
    scene = scene_from_dict(data, str(path), path.parent)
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
    parts = [f'{len(scene.planes)} planes']
    parts += [f'{len(items)} {kind}' for kind, items in
              (('cylinders', scene.cylinders), ('meshes', scene.meshes),
               ('link volumes', scene.links)) if items]
    return (f'scene {scene.source} (sha256 {scene.digest}): {", ".join(parts)}, '
            f'{len(scene.monitored)} monitored points, distmin {scene.distmin:g} m')
