"""See, check and fit a scene (``withme scene preview|check|fit``).

* :mod:`~withme.fitting.preview`: the scene's targets drawn into the camera's image and from
  above and the side;
* :mod:`~withme.fitting.check`: is each target where the people of a run look?
* :mod:`~withme.fitting.fit`: where each person's gaze goes for each target, from a coding or
  without one;
* :mod:`~withme.fitting.figures`: the figures of a check.
"""
