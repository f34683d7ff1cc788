"""Where things are: rigid transforms and frame conventions, the camera, the scene.

* :mod:`~withme.geometry.transforms`: transforms and withme's frame and angle conventions;
* :mod:`~withme.geometry.camera`: camera intrinsics;
* :mod:`~withme.geometry.scene`: the camera and the targets as named frames in a tree;
* :mod:`~withme.geometry.tf`: a small TF buffer, and the scene targets it moves.
"""

from withme._moved import forward

# withme 0.1's ``withme.geometry`` was the module of the transforms: its names are handed on
__getattr__ = forward(__name__, "withme.geometry", "withme.geometry.transforms")
