"""Generated inputs whose answers are known by construction.

* :mod:`~withme.synthetic.session`: a session (robot log, coding, phases) and videos;
* :mod:`~withme.synthetic.gaze`: people looking at targets with a known focus, for choosing
  and checking the attention models' defaults.
"""

from withme._moved import forward

# withme 0.1's ``withme.synthetic`` was the module of generated sessions: its names are handed on
__getattr__ = forward(__name__, "withme.synthetic", "withme.synthetic.session")
