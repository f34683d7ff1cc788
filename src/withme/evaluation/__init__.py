"""Measures against a reference (a manual coding): agreement and kappa, per frame, per tick,
per study.

* :mod:`~withme.evaluation.agreement`: an estimate of the focus against a reference on
  one tick grid: agreement, Cohen's kappa, per-phase with-me-ness;
* :mod:`~withme.evaluation.frames`: a focus table against a per-frame coding, with the
  confusion;
* :mod:`~withme.evaluation.statistics`: p-values, kappa and alpha, the block bootstrap;
* :mod:`~withme.evaluation.study`: the paper's measures for one session and across sessions.
"""

from withme._moved import forward

# withme 0.1's ``withme.evaluation`` was the module of the agreement: its names are handed on
__getattr__ = forward(__name__, "withme.evaluation", "withme.evaluation.agreement")
