"""Triangle meshes of the cell read from STL (binary or ASCII) or PLY files, and checked before
use: a mesh wall is refused with the file's name and the reason, never used in part
(ARCHITECTURE.md, scene v3). Reading is trimesh's; the checks are this module's. No ROS.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

MAX_MESH_BYTES = 64 << 20           # a cell's wall is a few MB at most
MAX_MESH_FACES = 200_000
MERGE_TOLERANCE = 1e-9              # m: corners this close are one vertex (STL repeats them)
MIN_FACE_AREA = 1e-12               # m^2: below this a face has no normal
FORMATS = {'.stl': 'stl', '.ply': 'ply'}


class MeshError(ValueError):
    """A mesh file cannot be used; the message names the file and the reason."""


def _merged(corners: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) of triangle corners (F, 3, 3), equal corners merged."""
    keys = np.round(corners.reshape(-1, 3) / MERGE_TOLERANCE).astype(np.int64)
    _, first, inverse = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return corners.reshape(-1, 3)[first], inverse.reshape(-1, 3)


def check_mesh(vertices: np.ndarray, faces: np.ndarray, where: str) -> None:
    """Raise MeshError unless the mesh is a usable wall: some faces, finite corners, no
    degenerate face, every edge shared by at most two faces, neighbours wound alike (so the
    normals agree on the free side).
    """
    if len(faces) == 0:
        raise MeshError(f'{where}: the mesh has no triangles')
    if len(faces) > MAX_MESH_FACES:
        raise MeshError(f'{where}: {len(faces)} triangles, above the {MAX_MESH_FACES} a wall '
                        'may have')
    bad = np.flatnonzero(~np.all(np.isfinite(vertices), axis=1))
    if bad.size:
        raise MeshError(f'{where}: vertex {int(bad[0])} is not finite')
    t = vertices[faces]
    area = 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)
    bad = np.flatnonzero(~(area > MIN_FACE_AREA))
    if bad.size:
        raise MeshError(f'{where}: triangle {int(bad[0])} is degenerate (area '
                        f'{float(area[bad[0]]):.3g} m^2): it has no normal')
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    owner = np.tile(np.arange(len(faces)), 3)
    undirected = np.sort(directed, axis=1)
    _, inv, count = np.unique(undirected, axis=0, return_inverse=True, return_counts=True)
    over = np.flatnonzero(count[inv] > 2)
    if over.size:
        e = undirected[over[0]]
        raise MeshError(f'{where}: non-manifold: the edge between vertices {int(e[0])} and '
                        f'{int(e[1])} is shared by {int(count[inv[over[0]]])} triangles '
                        f'(triangle {int(owner[over[0]])} among them)')
    _, inv, count = np.unique(directed, axis=0, return_inverse=True, return_counts=True)
    twice = np.flatnonzero(count[inv] > 1)
    if twice.size:
        e = directed[twice[0]]
        pair = sorted(set(owner[twice].tolist()))[:2]
        raise MeshError(f'{where}: non-manifold: triangles {pair} run the edge '
                        f'{int(e[0])}->{int(e[1])} the same way (their normals point to '
                        'opposite sides)')


def _check_binary_stl(path: Path, size: int, where: str) -> None:
    """A binary STL's header must agree with its size (80 bytes, a count, 50 bytes a face);
    an ASCII one starts with 'solid' and is left to the parser.
    """
    with open(path, 'rb') as f:
        start = f.read(4096)
    head = start[:84]
    if head[:5].lower() == b'solid' and b'facet' in start.lower():
        return
    if len(head) < 84:
        raise MeshError(f'{where} is not a valid STL mesh: {size} bytes, shorter than a binary '
                        'STL header (84) and not ASCII')
    count = int.from_bytes(head[80:84], 'little')
    if size != 84 + 50 * count:
        raise MeshError(f'{where} is not a valid STL mesh: its header claims {count} triangles '
                        f'({84 + 50 * count} bytes), the file has {size} bytes')


def read_mesh(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and faces (F, 3) of an STL or PLY file, checked (:func:`check_mesh`).

    Raises MeshError naming the file: unreadable, too large, not a mesh, or failing a check.
    """
    import trimesh
    where = f'mesh file {str(path)!r}'
    kind = FORMATS.get(path.suffix.lower())
    if kind is None:
        raise MeshError(f'{where}: unknown format {path.suffix!r} (expected .stl or .ply)')
    try:
        size = path.stat().st_size
        if size > MAX_MESH_BYTES:
            raise MeshError(f'{where} is {size} bytes, above the {MAX_MESH_BYTES} a wall may have')
        if kind == 'stl':
            _check_binary_stl(path, size, where)
        with open(path, 'rb') as f:
            loaded = trimesh.load(f, file_type=kind, force='mesh', process=False)
    except MeshError:
        raise
    except OSError as e:
        raise MeshError(f'{where} cannot be read: {e.strerror}') from None
    except Exception as e:        # trimesh's parsers raise many kinds on malformed bytes
        raise MeshError(f'{where} is not a valid {kind.upper()} mesh: {e}') from None
    corners = np.asarray(getattr(loaded, 'triangles', np.empty((0, 3, 3))), dtype=float)
    if corners.size == 0:
        raise MeshError(f'{where}: the mesh has no triangles')
    corners = corners.reshape(-1, 3, 3)
    bad = np.flatnonzero(~np.all(np.isfinite(corners), axis=(1, 2)))
    if bad.size:
        raise MeshError(f'{where}: triangle {int(bad[0])} has a corner that is not finite')
    vertices, faces = _merged(corners)
    check_mesh(vertices, faces, where)
    return vertices, faces
