"""Adaptive triangle and tetrahedral meshes with guaranteed angles (dcmesh).

``tri(contours, **options)`` meshes closed polygons, ``tet(vertices, faces, **options)`` a
closed triangle surface, ``check(points, cells)`` judges any triangle or tet mesh. Keyword
options are named like the command line's flags: ``region="both"``, ``max_level=7``,
``min_level``, ``tolerance``, ``threads``, ``no_quality``, ``no_extra_minimizers``, ``no_repair``. Bad input
raises ``ValueError`` with the command line's message.
"""

import json
from typing import NamedTuple

import numpy as np

from . import _dcmesh

__version__ = _dcmesh.__version__
__all__ = ["Mesh", "tri", "tet", "check"]


class Mesh(NamedTuple):
    """A mesh as numpy arrays, and its quality report (the keys of ``--report``)."""

    points: np.ndarray
    """``(n, 2)`` or ``(n, 3)`` float64 vertex coordinates."""
    cells: np.ndarray
    """``(m, 3)`` triangles or ``(m, 4)`` tetrahedra, uint32 vertex indices, positively oriented."""
    tags: np.ndarray
    """``(m,)`` uint32 region tag per cell: 1 interior, 2 exterior."""
    facets: np.ndarray
    """``(k, 2)`` edges or ``(k, 3)`` triangles on interfaces and the root box, uint32."""
    facet_tags: np.ndarray
    """``(k,)`` uint32 boundary tag per facet."""
    report: dict
    """The quality report: vertices, elements, angle extremes, histogram, validity, ..."""


def _mesh(arrays):
    *arrays, report = arrays
    return Mesh(*arrays, json.loads(report))


def tri(contours, **options):
    """Meshes closed polygons: a list of ``(n, 2)`` arrays (or one such array)."""
    if np.ndim(contours) == 2:
        contours = [contours]
    contours = [np.ascontiguousarray(c, dtype=np.float64) for c in contours]
    for i, c in enumerate(contours):
        if c.ndim != 2:
            raise ValueError(f"contour {i} must be an array of shape (n, 2), not {c.shape}")
    return _mesh(_dcmesh.tri(contours, **options))


def tet(vertices, faces, **options):
    """Meshes a closed surface: ``(n, 3)`` vertices and ``(m, 3)`` triangles indexing them."""
    vertices = _matrix(vertices, np.float64, "vertices")
    faces = _matrix(faces, np.int64, "faces")
    return _mesh(_dcmesh.tet(vertices, faces, **options))


def _matrix(array, dtype, what):
    array = np.ascontiguousarray(array, dtype=dtype)
    if array.ndim != 2:
        raise ValueError(f"{what} must be a 2-dimensional array, not of shape {array.shape}")
    return array


def check(points, cells, tags=None):
    """The report of any triangle or tet mesh, as ``dcmesh check`` writes it: ``(n, 2)`` or
    ``(n, 3)`` points, ``(m, 3)`` triangles or ``(m, 4)`` tetrahedra, and optionally a region
    tag per cell (1 interior, 2 exterior; other tags count as interior)."""
    points = _matrix(points, np.float64, "points")
    cells = _matrix(cells, np.int64, "cells")
    if tags is not None:
        tags = np.ascontiguousarray(tags, dtype=np.int64).reshape(-1)
    return json.loads(_dcmesh.check(points, cells, tags))
