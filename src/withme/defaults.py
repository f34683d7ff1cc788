"""The defaults that several parts of withme share, one named constant each.

This module imports nothing: the command-line parsers and the batch's worker processes
read it before numpy is loaded (a worker limits numpy's BLAS to one thread before its first
import of numpy; importing numpy earlier would start one BLAS thread per core in every
worker). The modules that use a default also export it under the same name
(``withme.data.timeline.MAX_HOLD``, ``withme.attention.cone.DEFAULT_FOV``, ...).
"""

from __future__ import annotations

#: The analysis tick, seconds: the paper's 0.1 s grid (the default of every ``dt`` and of
#: the configuration's ``tick``).
DEFAULT_TICK: float = 0.1

#: Runs of focus shorter than this, seconds, between two targets are gaze shifts
#: (:func:`withme.data.timeline.filter_gaze_shifts`; the HRI 2016 analysis's 0.5 s).
GAZE_SHIFT_THRESHOLD: float = 0.5

#: How long a focus sample holds when samples are put on the tick grid, seconds: a tick
#: whose latest sample is older than this is *unknown*. One value everywhere (the online
#: W, the focus-log reader, :meth:`~withme.data.timeline.FocusTimeline.from_samples`), so that
#: the online and the offline W agree. 0.5 s is the paper's gaze-shift threshold: a gap in
#: the samples shorter than a gaze shift keeps the last focus, a longer one is no estimate.
MAX_HOLD: float = GAZE_SHIFT_THRESHOLD

#: The default sliding window of W and its step, seconds (the configuration's
#: ``[sliding]`` ``window`` and ``step``).
DEFAULT_WINDOW: float = 30.0
DEFAULT_STEP: float = 1.0

#: Aperture of the field of attention, degrees (the paper's value).
DEFAULT_FOV: float = 40.0

#: Faces a head-pose estimator returns per frame, the best-fitting first.
DEFAULT_MAX_FACES: int = 4

#: Faces followed at once (``withme track --max-people``).
DEFAULT_MAX_PEOPLE: int = 4

#: Face descriptors (re-identification) computed at most per frame by ``withme track`` and
#: ``withme ros`` (:class:`~withme.people.identity.PersonTracker`'s ``describe_budget``): one
#: costs 14-40 ms of CPU, and a cut to four new faces asks for four to eight at once.
DESCRIBE_BUDGET: int = 1

#: Default largest time difference between a coded frame and its row of the focus table,
#: seconds (the logs keep times to 0.1 ms; ``withme evaluate-focus --time-tolerance``).
DEFAULT_TIME_TOLERANCE: float = 0.0005

#: The built-in attention models, by name, in the order :mod:`withme.attention.registry`
#: registers them (``--attention`` offers every registered model), and the one used unless
#: one is asked for (:mod:`withme.attention.models`).
ATTENTION_MODELS: tuple[str, ...] = ("paper", "eyehead", "probabilistic", "adaptive")
DEFAULT_ATTENTION: str = "adaptive"

#: Mean duration of a focus episode in the probabilistic model's transitions, seconds
#: (:mod:`withme.attention.probabilistic`; the gaze-shift threshold: a shorter episode is a glance).
DEFAULT_DWELL: float = GAZE_SHIFT_THRESHOLD

#: The fewest coded frames a coded target needs in ``withme scene fit --coding``
#: (``--min-frames``; :mod:`withme.fitting.fit`).
DEFAULT_MIN_FRAMES: int = 20

__all__ = [
    "ATTENTION_MODELS",
    "DEFAULT_ATTENTION",
    "DEFAULT_DWELL",
    "DEFAULT_FOV",
    "DEFAULT_MAX_FACES",
    "DEFAULT_MAX_PEOPLE",
    "DEFAULT_MIN_FRAMES",
    "DEFAULT_STEP",
    "DEFAULT_TICK",
    "DEFAULT_TIME_TOLERANCE",
    "DEFAULT_WINDOW",
    "DESCRIBE_BUDGET",
    "GAZE_SHIFT_THRESHOLD",
    "MAX_HOLD",
]
