"""The attention models: from a person's head poses to their focus of attention.

* :mod:`~withme.attention.cone`: the paper's field of attention, a cone along the face's
  forward axis (``--attention paper``), and the focus it gives;
* :mod:`~withme.attention.eyehead`: an eye-head model with a moving reference (``eyehead``);
* :mod:`~withme.attention.eyes`: the eye-in-head direction from the iris points (``--eyes``);
* :mod:`~withme.attention.probabilistic`: a probability per target, smoothed in time
  (``probabilistic``);
* :mod:`~withme.attention.adaptive`: per-person target offsets learnt online (``adaptive``,
  the default);
* :mod:`~withme.attention.models`: the interface every model follows;
* :mod:`~withme.attention.registry`: the models by name, and what each needs (a light module:
  listing the models imports none).
"""

from withme._moved import forward

# withme 0.1's ``withme.attention`` was the cone's module: its names are handed on
__getattr__ = forward(__name__, "withme.attention", "withme.attention.cone")
