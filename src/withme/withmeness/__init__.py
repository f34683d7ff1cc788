"""With-me-ness: how much of the time the focus is where the task expects it.

* :mod:`~withme.withmeness.hard`: W from a focus label per tick (the paper's measure): over
  a session, an interval, a trailing window, and online;
* :mod:`~withme.withmeness.expected`: W from probabilities per target, and expectations as
  distributions over targets.
"""

from withme._moved import forward

# withme 0.1's ``withme.withmeness`` was the module of hard with-me-ness: its names are handed on
__getattr__ = forward(__name__, "withme.withmeness", "withme.withmeness.hard")
