"""The anthropometric adult head model of the paper, and landmark index tables.

Eight points of an adult male head in millimetres, in the face frame (origin at the sellion,
x forward, y to the face's left, z up), exactly as in the paper's public implementation
(gazr, ``head_pose_estimation.hpp``), whose authors took them from anthropometric tables of
the adult head (Wikipedia, "Human head", after the U.S. head-and-face anthropometric surveys).
The zero pose of every method in withme is the pose in which this model looks along the
camera's axis: the sellion-menton line vertical, the eye corners level.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: The 8 model points, mm, face frame: sellion, right eye (outer corner), left eye, right
#: side (ear level), left side, menton, nose tip, stommion.
HEAD_MODEL_MM: FloatArray = np.array(
    [
        [0.0, 0.0, 0.0],  # sellion
        [-20.0, -65.5, -5.0],  # right eye, outer corner
        [-20.0, 65.5, -5.0],  # left eye, outer corner
        [-100.0, -77.5, -6.0],  # right side of the face (ear)
        [-100.0, 77.5, -6.0],  # left side
        [0.0, 0.0, -133.0],  # menton
        [21.0, 0.0, -48.0],  # nose tip
        [10.0, 0.0, -75.0],  # stommion
    ],
    dtype=np.float64,
)
HEAD_MODEL_NAMES = (
    "sellion",
    "right_eye",
    "left_eye",
    "right_side",
    "left_side",
    "menton",
    "nose",
    "stommion",
)

#: Indices of the 68-point iBUG/dlib scheme for the model points; the stommion is the
#: midpoint of 62 and 66 (inner lips).
DLIB_INDICES = (27, 36, 45, 0, 16, 8, 30)
STOMMION_DLIB = (62, 66)

#: MediaPipe FaceMesh vertex for each of the 68 iBUG points (the correspondence widely used
#: with the 468-vertex canonical mesh).
MESH_TO_68 = (
    162, 234, 93, 58, 172, 136, 149, 148, 152, 377, 378, 365, 397, 288, 323, 454, 389,
    71, 63, 105, 66, 107, 336, 296, 334, 293, 301,
    168, 197, 5, 4, 75, 97, 2, 326, 305,
    33, 160, 158, 133, 153, 144, 362, 385, 387, 263, 373, 380,
    61, 39, 37, 0, 267, 269, 291, 405, 314, 17, 84, 181,
    78, 82, 13, 312, 308, 317, 14, 87,
)  # fmt: skip

#: FaceMesh vertices for the 8 model points: sellion 168, outer eye corners 33 / 263, face
#: sides at ear level 234 / 454, menton 152, nose tip 4 (pronasale 1 is the mesh's
#: frontmost point; 4 matches iBUG 30), stommion = midpoint of 13 and 14.
MESH_MODEL_INDICES = (168, 33, 263, 234, 454, 152, 4)
MESH_STOMMION = (13, 14)
#: The same 8 points as indices into the 68 mesh vertices picked by :data:`MESH_TO_68`.
MESH68_MODEL_INDICES = (27, 36, 45, 1, 15, 8, 30)
MESH68_STOMMION = (62, 66)


def model_points_from_68(landmarks: FloatArray) -> FloatArray:
    """The 8 image points (pixels) of the model, from 68 iBUG landmarks."""
    pts = np.asarray(landmarks, dtype=np.float64)
    out = np.empty((8, pts.shape[1]), dtype=np.float64)
    out[:7] = pts[list(DLIB_INDICES)]
    out[7] = 0.5 * (pts[STOMMION_DLIB[0]] + pts[STOMMION_DLIB[1]])
    return out


def model_points_from_mesh(mesh: FloatArray) -> FloatArray:
    """The 8 model points from the 468 FaceMesh vertices, or from the 68 of them picked by
    :data:`MESH_TO_68` (any number of columns)."""
    pts = np.asarray(mesh, dtype=np.float64)
    idx, st = (
        (MESH68_MODEL_INDICES, MESH68_STOMMION)
        if len(pts) == 68
        else (MESH_MODEL_INDICES, MESH_STOMMION)
    )
    out = np.empty((8, pts.shape[1]), dtype=np.float64)
    out[:7] = pts[list(idx)]
    out[7] = 0.5 * (pts[st[0]] + pts[st[1]])
    return out
