"""The left-right symmetry of MediaPipe's 468-vertex face mesh: which vertex is which
vertex's mirror image.

Derived from the network itself, not written by hand (:func:`derive_mirror_map`): the mesh
of a crop and the mesh of the crop's mirror image, mirrored back, put each vertex on its
partner's place; the assignment of least total squared distance over the 35 faces of the
shared group photos pairs the vertices. The result has the mesh's own order: 28 vertices on
the face's midline (:data:`MESH_MIDLINE`) are their own mirrors, and the other vertices
below 248 pair, in increasing order, with vertices 248 to 467 (the mesh's second half is
its first half's mirror, vertex by vertex). The known pairs of MediaPipe's documentation
follow: the eye corners 33 / 263 and 133 / 362, the face's sides 234 / 454, the mouth
corners 61 / 291; the nose tip 4, the sellion 168 and the menton 152 on the midline.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

MESH_VERTICES = 468
#: The vertices on the face's midline (each its own mirror image), found by
#: :func:`derive_mirror_map`.
MESH_MIDLINE = (
    0, 1, 2, 4, 5, 6, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 94, 151, 152, 164, 168,
    175, 195, 197, 199, 200,
)  # fmt: skip
#: The first vertex of the mesh's mirrored half.
MIRROR_HALF_START = 248


def mirror_map() -> IntArray:
    """(468,) the index of each vertex's mirror image: the midline vertices fixed, the
    others below :data:`MIRROR_HALF_START` paired in order with those from it on."""
    out = np.arange(MESH_VERTICES)
    side = [i for i in range(MIRROR_HALF_START) if i not in set(MESH_MIDLINE)]
    other = np.arange(MIRROR_HALF_START, MESH_VERTICES)
    if len(side) != len(other):
        raise AssertionError("the mesh's two halves differ in size")  # pragma: no cover
    out[side] = other
    out[other] = side
    return out


#: :func:`mirror_map`, computed once.
MIRROR_MAP: IntArray = mirror_map()


def derive_mirror_map(pairs: list[tuple[FloatArray, FloatArray]]) -> IntArray:
    """The vertex pairing from meshes of mirrored crops: each pair is (the mesh of a crop,
    the mesh of its mirror image already mirrored back into the first crop's pixels), x, y
    (n, >= 2). Vertex i of the first goes to the vertex j of the second that the assignment
    of least total squared distance (over all pairs, each scaled by its median nearest
    distance) gives it: a vertex and its mirror image's partner lie on the same place."""
    from scipy.optimize import linear_sum_assignment

    cost = np.zeros((MESH_VERTICES, MESH_VERTICES))
    for a, b in pairs:
        d = np.sum((a[:, None, :2] - b[None, :, :2]) ** 2, axis=-1)
        cost += d / max(float(np.median(np.sqrt(d.min(axis=1)))), 1e-9) ** 2
    rows, cols = linear_sum_assignment(cost)
    out = np.empty(MESH_VERTICES, dtype=np.intp)
    out[rows] = cols
    return out
