"""A bounding-volume hierarchy of the scene's triangle meshes, the arrays the compiled distance
(:mod:`roboturb_description.distance_kernel`) walks: axis-aligned boxes split at the median of
the triangles' centroids along the box's longest side, down to a few triangles a leaf (Ericson,
Real-Time Collision Detection, §6.1-6.2). numpy, no ROS.

Every mesh of a scene goes into one :class:`Tree`; a mesh wall's root node is its entry in the
roots that :func:`wall_tree` returns (-1 for a wall that is not a mesh).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from .scene import Mesh

# lo, hi (M, 3) m: each node's box; child (M, 2): its two children (-1, -1: a leaf); start,
# count (M,): a leaf's triangles tri[start:start + count] (F, 3, 3) m with their unit normals
# normal (F, 3) towards the free side.
Tree = namedtuple('Tree', 'lo hi child start count tri normal')

LEAF = 4                      # triangles a leaf holds at most


def empty_tree() -> Tree:
    """A tree with no node (a scene without meshes), typed as the kernels read it."""
    return Tree(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2), np.int64),
                np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros((0, 3, 3)),
                np.zeros((0, 3)))


def _build(T: np.ndarray, nodes: list, order: list, first: int) -> int:
    """The nodes of triangles T (F, 3, 3) (their indices in the tree's triangle order from
    ``first`` on) appended to ``nodes``; returns the root's index.
    """
    centroids = T.mean(axis=1)
    todo = [(np.arange(len(T)), -1, 0)]           # (triangles, parent, which child)
    root = len(nodes)
    while todo:
        idx, parent, side = todo.pop()
        k = len(nodes)
        corners = T[idx].reshape(-1, 3)
        nodes.append([corners.min(axis=0), corners.max(axis=0), [-1, -1], 0, 0])
        if parent >= 0:
            nodes[parent][2][side] = k
        if len(idx) <= LEAF:
            nodes[k][3], nodes[k][4] = first + len(order), len(idx)
            order.extend(idx.tolist())
            continue
        c = centroids[idx]
        axis = int(np.argmax(c.max(axis=0) - c.min(axis=0)))
        ranked = idx[np.argsort(c[:, axis], kind='stable')]
        half = len(ranked) // 2
        todo += [(ranked[half:], k, 1), (ranked[:half], k, 0)]
    return root


def mesh_tree(meshes: list[Mesh]) -> tuple[list[int], Tree]:
    """One tree of all ``meshes``: each mesh's root node, and the tree."""
    if not meshes:
        return [], empty_tree()
    nodes: list = []
    roots, tris, normals = [], [], []
    count = 0
    for mesh in meshes:
        order: list = []
        T = mesh.triangles
        roots.append(_build(T, nodes, order, count))
        tris.append(T[order])
        normals.append(mesh.normals[order])
        count += len(order)
    return roots, Tree(np.array([n[0] for n in nodes], dtype=float),
                       np.array([n[1] for n in nodes], dtype=float),
                       np.array([n[2] for n in nodes], dtype=np.int64),
                       np.array([n[3] for n in nodes], dtype=np.int64),
                       np.array([n[4] for n in nodes], dtype=np.int64),
                       np.ascontiguousarray(np.concatenate(tris), dtype=float),
                       np.ascontiguousarray(np.concatenate(normals), dtype=float))


def wall_tree(walls: list) -> tuple[np.ndarray, Tree]:
    """Per wall its root in the tree of the walls' meshes (W,) (-1: not a mesh), and the tree."""
    meshes = [w for w in walls if isinstance(w, Mesh)]
    roots, tree = mesh_tree(meshes)
    at = dict(zip(map(id, meshes), roots))
    return np.array([at.get(id(w), -1) for w in walls], dtype=np.int64), tree
