"""Where each person looks when they look at a target, learnt from their own head poses.

The eye-head model of :mod:`withme.attention.eyehead` maps a head pose to a gaze with the
literature's share of head turning (0.69 in pan) and a reference, the mean head direction.
That holds for an average person. It does not hold for a person who turns the head less
(Freedman & Sparks 1997 measured the head's share of a gaze shift growing from near 0 to
near 1 with the amplitude of the shift, and people differ widely), who looks down at the
robot, or whose head pose the tracker reads with a bias: their estimated gaze misses a
target they look at by the same angle, look after look.

So each person has, per target, an **offset** (pan and tilt, degrees, in the person frame
of :mod:`withme.attention.eyehead`): the angle by which their estimated gaze misses that target
when they look at it. A target is then where the person's gaze goes when they look at it,
its direction plus the offset: "the target's direction as this person's head shows it".
The offsets are learnt online, as the adaptive VFOA models adapt the head-pose mean of
each target by MAP (Ba & Odobez 2009, IEEE TSMC-B 39(1), "Recognizing visual focus of
attention from head pose in natural meetings"; Gauvain & Lee 1994 for MAP adaptation):

* **which target a sample teaches** (``assign``): by default the target nearest the gaze
  before any offset, when the gaze misses it by less than ``gate`` tolerances (weight 1);
  with ``assign="posterior"``, every target by the filter's posterior ``w_k`` (the states
  of :mod:`withme.attention.probabilistic`: expectation-maximisation proper, where a target can take
  over another's looks: a person who looks down at the robot teaches the tablet);
* **the offset** of ``k`` is the weighted mean of the gaze's miss vectors on the target
  (gaze minus target direction, pan and tilt), each sample weighted by its teaching weight
  and by its duration (seconds, so the frame rate does not matter; at most
  :data:`MAX_SAMPLE_WEIGHT`), with exponential forgetting (time constant ``forget`` s) and
  a prior: ``prior_seconds`` of pseudo-observations at no offset. With no data the adapted
  model is the fixed one exactly.
* **the reference** (``follow_reference``, on by default): the eye-head model
  puts the gaze at ``reference + (head - reference) / share``, its reference the mean head
  direction of the last 30 s. A person who looks at one target for long (the robot while it
  opens the session, then the other person) moves that reference by tens of degrees, and the
  gaze their unchanged head shows for a target moves by ``1 - 1 / share`` degrees per degree
  of reference (-0.45 in pan at the share of 0.69; 0 in tilt, share 1): each learnt miss
  counts moved by that much since its sample, so that an offset learnt before the swing is
  not stale after it.
* **the tolerance** (``narrow``, 0.6 by default; 1, never): a target whose offset is
  learnt from ``n`` seconds of looks has ``narrow + (1 - narrow) * prior / (prior + n)`` of
  its tolerance (the whole of it with no look): the fixed model's tolerance covers where a
  person's looks at a target may land as well as their spread about it; once the offset says
  where, the spread remains, and a narrower tolerance leaves the looks near a target that
  are not at it to *no target*.
* **the target's own move** (``anchor``, 1 by default; 0, none): each learnt miss also
  counts moved by ``-anchor`` times the target's tracked move since its sample, so that
  with 1 the place the person looked at stays put when a target's tracked direction moves
  while their head does not (a tracker that re-detects a face at another distance), and
  with 0 the offset moves with the target.

How the defaults were chosen (on generated people only, then run once on the coded person):
``docs/attention.md`` and ``benchmarks/adaptive_choice.py``.

An offset is kept within :data:`MAX_OFFSET` degrees. Targets are known by name: a person
who leaves the view keeps their offsets. Fitted offsets
(``withme scene fit``) are a :class:`PersonGaze`; the adaptive model starts from them (a
fitted offset, the prior, does not follow the reference: the fit does not record one). Only
the standard library: no file or image library.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

from withme.attention.eyehead import wrap
from withme.errors import ConfigurationError

#: Seconds of pseudo-observations at no offset (see the module). Chosen on generated
#: people (``benchmarks/adaptive_choice.py``), not on a coded recording.
DEFAULT_PRIOR_SECONDS: float = 8.0
#: Time constant (s) of the forgetting of old samples (posture changes over a session).
#: Chosen with :data:`DEFAULT_PRIOR_SECONDS`.
DEFAULT_FORGET: float = 120.0
#: The share of its tolerance a target keeps once its offset is well learnt (see
#: :meth:`TargetOffsets.tolerance_share`; 1 would never narrow). 0.6, with
#: :data:`DEFAULT_FOLLOW_REFERENCE` and :data:`DEFAULT_ANCHOR`, was chosen on generated people
#: only (``benchmarks/adaptive_choice.py``: the choice seeds of four populations, checked on
#: four others; docs/attention.md), then run once on the coded person.
DEFAULT_NARROW: float = 0.6
#: Whether an offset follows the eye-head model's reference (see :meth:`TargetOffsets.offset`):
#: yes, chosen with :data:`DEFAULT_NARROW`.
DEFAULT_FOLLOW_REFERENCE: bool = True
#: The share of a target's own move since a look by which the look's miss counts moved
#: (see :meth:`TargetOffsets.offset`): 1, the place looked at stays put when the target's
#: tracked direction moves (0: the offset is relative to the target wherever it goes). Chosen
#: with :data:`DEFAULT_NARROW`.
DEFAULT_ANCHOR: float = 1.0
#: The largest offset learnt, degrees per axis (beyond, a "target" is another place).
MAX_OFFSET: float = 45.0
#: The longest a single sample counts for, seconds (a gap in the tracking is not a look).
MAX_SAMPLE_WEIGHT: float = 0.25


def _finite_positive(value: object, name: str, allow_inf: bool = False) -> float:
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0 and (
        math.isfinite(value) or allow_inf)
    if not ok:
        raise ConfigurationError(
            f"Expected '{name}' to be a positive number of seconds"
            f"{' (inf for none)' if allow_inf else ''}, but got {value!r}."
        )
    return float(value)  # type: ignore[arg-type]


@dataclass(frozen=True)
class AdaptSettings:
    """How a person's target offsets are learnt (see the module): ``prior_seconds`` (s,
    > 0), ``forget`` (s, > 0; ``math.inf`` keeps every sample) and ``assign``, which
    targets a sample teaches: ``"nearest"`` (the target nearest the gaze before any offset,
    when the gaze misses it by less than ``gate`` times its tolerance) or ``"posterior"``
    (every target, by the filter's posterior: EM proper). The gate of 2 was kept after
    1.5 and 1 did no better on generated people, also with looks at no target as close as
    4 degrees to a target (``python benchmarks/adaptive_choice.py --no-fit --first-seed
    7000 --recordings 8 [--unfocused-clearance 4]``). ``follow_reference``: offsets follow
    the eye-head model's reference; ``narrow`` (above 0, at most 1; 1 = never): the share
    of its tolerance a well-learnt target keeps (see the module; the tolerance of a person
    fitted with one, ``withme scene fit --coding``, is not narrowed); ``anchor`` (0 to 1):
    the share of a target's tracked move since a look by which the look's miss counts moved
    against it (1: the place looked at stays put)."""

    prior_seconds: float = DEFAULT_PRIOR_SECONDS
    forget: float = DEFAULT_FORGET
    assign: str = "nearest"
    gate: float = 2.0
    follow_reference: bool = DEFAULT_FOLLOW_REFERENCE
    narrow: float = DEFAULT_NARROW
    anchor: float = DEFAULT_ANCHOR

    def __post_init__(self) -> None:
        _finite_positive(self.prior_seconds, "prior_seconds")
        if not (isinstance(self.anchor, (int, float)) and 0 <= self.anchor <= 1):
            raise ConfigurationError(
                f"Expected 'anchor' (a share of a target's move) from 0 to 1, but got "
                f"{self.anchor!r}."
            )
        _finite_positive(self.forget, "forget", allow_inf=True)
        if not (isinstance(self.gate, (int, float)) and 0 < self.gate < 10):
            raise ConfigurationError(
                f"Expected 'gate' (tolerances) above 0 and below 10, but got {self.gate!r}."
            )
        if not (isinstance(self.narrow, (int, float)) and 0 < self.narrow <= 1):
            raise ConfigurationError(
                f"Expected 'narrow' (a share of the tolerance) above 0 and at most 1, but "
                f"got {self.narrow!r}."
            )
        if self.assign not in ("posterior", "nearest"):
            raise ConfigurationError(
                f"Expected 'assign' to be 'nearest' or 'posterior', but got {self.assign!r}."
            )


def check_offset(value: object, where: str) -> tuple[float, float]:
    """A ``[pan, tilt]`` offset in degrees, each within :data:`MAX_OFFSET`."""
    try:
        pan, tilt = (float(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError):
        raise ConfigurationError(
            f"{where}: expected [pan, tilt] in degrees, but got {value!r}"
        ) from None
    if not all(math.isfinite(v) and abs(v) <= MAX_OFFSET for v in (pan, tilt)):
        raise ConfigurationError(
            f"{where}: expected [pan, tilt] within {MAX_OFFSET:g} degrees, but got {value!r}"
        )
    return pan, tilt


@dataclass(frozen=True)
class PersonGaze:
    """A person's fitted gaze (``withme scene fit``; ``[attention.people.NAME]`` of a scene
    file): per target name its ``offsets`` (pan, tilt degrees, see the module) and the
    ``seconds`` of looks each was fitted on (its weight as the adaptive model's prior),
    and the person's angular ``tolerance`` (degrees, ``None``: the model's)."""

    offsets: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    seconds: Mapping[str, float] = field(default_factory=dict)
    tolerance: float | None = None

    def __post_init__(self) -> None:
        offsets = {str(k): check_offset(v, f"offset of {k!r}") for k, v in self.offsets.items()}
        seconds = {str(k): _finite_positive(v, f"seconds of {k!r}")
                   for k, v in self.seconds.items()}
        if self.tolerance is not None and not (
                isinstance(self.tolerance, (int, float)) and 0 < self.tolerance < 180):
            raise ConfigurationError(
                f"tolerance: expected degrees above 0 and below 180, but got {self.tolerance!r}"
            )
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "seconds", seconds)


class TargetOffsets:
    """A person's target offsets, learnt online (see the module). :meth:`offset` gives a
    target's current offset; :meth:`learn` adds one sample's E-step weights."""

    def __init__(self, settings: AdaptSettings | None = None, start: PersonGaze | None = None,
                 learn: bool = True, shift: tuple[float, float] = (0.0, 0.0)) -> None:
        self.settings = settings or AdaptSettings()
        self.learning = learn
        #: Degrees the gaze's miss of a target moves per degree the reference moves (pan,
        #: tilt): ``1 - 1 / share`` of the eye-head model (see :meth:`offset`); used when
        #: ``settings.follow_reference``.
        self.shift = shift if self.settings.follow_reference else (0.0, 0.0)
        self._prior: dict[str, tuple[float, float, float]] = {}  # name -> pan, tilt, seconds
        if start is not None:
            for name, (pan, tilt) in start.offsets.items():
                n0 = max(start.seconds.get(name, 0.0), self.settings.prior_seconds)
                self._prior[name] = (pan, tilt, n0)
        # name -> [seconds, pan * s, tilt * s, reference pan * s, reference tilt * s,
        #          target pan * s, target tilt * s] (target pans from the target's first pan)
        self._sums: dict[str, list[float]] = {}
        self._target0: dict[str, float] = {}  # name -> the target's first pan (degrees)
        self._t: float | None = None
        self._origin: float | None = None  # the first reference pan (pans are kept from it)
        self._reference = (0.0, 0.0)  # the last reference, pan from the origin, and tilt

    def _relative(self, reference: tuple[float, float] | None) -> tuple[float, float]:
        """A reference (pan, tilt; degrees) with its pan from the first one (no wrapping);
        ``None``: the last one given."""
        if reference is None:
            return self._reference
        if self._origin is None:
            self._origin = float(reference[0])
        return wrap(float(reference[0]) - self._origin), float(reference[1])

    def _target(self, name: str, where: tuple[float, float]) -> tuple[float, float]:
        """A target's direction (pan, tilt; degrees) with its pan from its first one."""
        origin = self._target0.setdefault(name, float(where[0]))
        return wrap(float(where[0]) - origin), float(where[1])

    def offset(self, name: str, reference: tuple[float, float] | None = None,
               target: tuple[float, float] | None = None) -> tuple[float, float]:
        """The offset (pan, tilt; degrees) of target ``name`` now, the eye-head model's
        reference (pan, tilt; degrees) being ``reference`` (``None``: the last one given).

        Each sample's miss counts moved by ``shift`` times the reference's change since the
        sample: the eye-head model puts the gaze at ``reference + (head - reference) /
        share``, so while the person's head points the same way at a target, the gaze's
        miss of it moves by ``(1 - 1 / share)`` degrees per degree the reference (the mean
        head direction of the last seconds) moves; a look at one target for long moves the
        reference toward it, and an offset learnt before would be stale by that much.

        With ``settings.anchor`` (``c``) and the target's direction now, ``target`` (pan,
        tilt; degrees; ``None``: no anchoring), each miss also counts moved by ``-c`` times
        the target's own move since the sample: with ``c = 1`` the place the person looked
        at stays put when the target's tracked direction moves (a tracker's error), with
        ``c = 0`` it moves with the target (a person who moves and is followed)."""
        r_pan, r_tilt = self._relative(reference)
        p_pan, p_tilt, n0 = self._prior.get(name, (0.0, 0.0, self.settings.prior_seconds))
        s = self._sums.get(name)
        if s is None:
            return p_pan, p_tilt
        total = s[0] + n0
        a_pan, a_tilt = self.shift
        pan = s[1] + a_pan * (r_pan * s[0] - s[3])
        tilt = s[2] + a_tilt * (r_tilt * s[0] - s[4])
        c = self.settings.anchor
        if c and target is not None and name in self._target0:
            t_pan, t_tilt = self._target(name, target)
            pan -= c * (t_pan * s[0] - s[5])
            tilt -= c * (t_tilt * s[0] - s[6])
        pan = (pan + n0 * p_pan) / total
        tilt = (tilt + n0 * p_tilt) / total
        return (min(max(pan, -MAX_OFFSET), MAX_OFFSET), min(max(tilt, -MAX_OFFSET), MAX_OFFSET))

    def learnt_seconds(self, name: str) -> float:
        """Seconds of looks at target ``name`` learnt so far (forgetting included)."""
        s = self._sums.get(name)
        return 0.0 if s is None else s[0]

    def tolerance_share(self, name: str) -> float:
        """The share of its tolerance target ``name`` has now: 1 with no look learnt (nor
        fitted), toward ``settings.narrow`` as looks are learnt, ``narrow + (1 - narrow) *
        prior / (prior + seconds)`` (``prior``: ``settings.prior_seconds``; ``seconds``: the
        looks learnt and the fitted ones beyond the prior)."""
        narrow = self.settings.narrow
        if narrow >= 1.0:
            return 1.0
        n0 = self.settings.prior_seconds
        fitted = self._prior.get(name)
        seconds = self.learnt_seconds(name) + (0.0 if fitted is None else fitted[2] - n0)
        return narrow + (1.0 - narrow) * n0 / (n0 + seconds)

    def learn(self, t: float, misses: Mapping[str, tuple[float, float]],
              weights: Mapping[str, float], reference: tuple[float, float] | None = None,
              targets: Mapping[str, tuple[float, float]] | None = None) -> None:
        """Add the sample at ``t`` (s): per target, the gaze's miss vector (gaze minus the
        target's direction, pan and tilt, degrees, the offset not included) and its E-step
        weight (the posterior; they sum to at most 1); ``reference``: the eye-head model's
        reference (pan, tilt; degrees) of the sample (``None``: the last one given);
        ``targets``: each target's direction (pan, tilt; degrees) in the sample, for
        ``settings.anchor`` (``None``: no anchoring)."""
        if not self.learning:
            return
        dt = 0.0 if self._t is None else t - self._t
        if dt < 0:
            raise ConfigurationError(
                f"Samples must come in time order, but got t={t} after t={self._t}."
            )
        self._reference = r_pan, r_tilt = self._relative(reference)
        if dt > 0 and math.isfinite(self.settings.forget):
            f = math.exp(-dt / self.settings.forget)
            for s in self._sums.values():
                for j in range(7):
                    s[j] *= f
        self._t = t
        span = min(dt, MAX_SAMPLE_WEIGHT) if dt > 0 else MAX_SAMPLE_WEIGHT / 5.0
        for name, w in weights.items():
            if w <= 0:
                continue
            pan, tilt = misses[name]
            pan = min(max(pan, -MAX_OFFSET), MAX_OFFSET)
            tilt = min(max(tilt, -MAX_OFFSET), MAX_OFFSET)
            s = self._sums.setdefault(name, [0.0] * 7)
            ws = w * span
            s[0] += ws
            s[1] += ws * pan
            s[2] += ws * tilt
            s[3] += ws * r_pan
            s[4] += ws * r_tilt
            if targets is not None and name in targets:
                t_pan, t_tilt = self._target(name, targets[name])
                s[5] += ws * t_pan
                s[6] += ws * t_tilt
