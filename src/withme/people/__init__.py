"""People across frames: a stable person id per face, re-identification by appearance, and
where a video cuts to another shot.

* :mod:`~withme.people.identity`: person ids for the faces of every frame;
* :mod:`~withme.people.appearance`: what a face looks like, and shot cuts;
* :mod:`~withme.people.dlibresnet`: dlib's face-recognition network, run with numpy.
"""
