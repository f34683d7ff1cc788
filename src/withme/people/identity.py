"""People across frames: a person id for every face, stable within a session.

The head-pose estimator numbers faces per track (``HeadPose.face_id``): a track lasts while
the face stays in view, and a new one starts when a face comes back, after a turn it could
not follow, or after a cut. :class:`PersonTracker` turns tracks into **persons**:

* a face whose estimator track continues keeps its person (the estimator follows it from
  frame to frame by overlap);
* a face that starts a new track is **re-identified** against the known persons that are
  not in view: by appearance when an :class:`Appearance` model is given (a face descriptor
  of the track's first frame: dlib's ResNet descriptor in :mod:`withme.people.appearance`, whose
  authors give a Euclidean distance of 0.6 as the threshold between the same and different
  people), else by position (the face's box centre within
  ``position_gate`` box widths of where the person was last seen, at most
  ``position_memory`` seconds ago, and never across a cut);
* a face that matches nobody is a new person, with the next id (ids start at 1 and are
  never reused), while fewer than ``max_people`` persons are in view (largest faces first).

At a shot cut (``cut=True``) every link to a track is dropped, so that only appearance can
carry a person across it: a cut never hands an id to another face by position.

**A budget of descriptors per frame** (``describe_budget``, e.g. 1; ``None``: no bound, each
new track decided in the frame it starts): a descriptor costs 14-40 ms of CPU, and a cut to
four new faces, compared with persons out of view whose samples were never described, asked
for up to eight in one frame. With a budget, a new track whose comparison needs more
descriptors than the frame has left **waits**: its face is not reported (no person yet) while
its descriptor and those of the persons it is compared with are computed, at most
``describe_budget`` a frame (the oldest waiting face first; :meth:`PersonTracker.describe_ahead`
also works on them between frames), and it gets its person (a match, or a new id) in the
frame its last one is computed. Faces wait in the order their tracks started, largest first,
and are decided one after the other, against the persons out of view at that frame; a face
that needs no descriptor (no sample, or nobody out of view with one) does not wait. A frame
where no track starts and whose budget is not used describes a pending sample ahead (as
:meth:`describe_ahead`), so that a later comparison finds the persons described. When no
two waiting faces are near the same person, the ids and means are those of the unbounded
tracker, a few frames later. A waiting face whose track ends, or a cut, drops the wait (the
face is new again if it is seen again).

Only numpy: the appearance model and the cut detector (which need images) are passed in.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from withme.defaults import DEFAULT_MAX_PEOPLE
from withme.errors import ConfigurationError

FloatArray = NDArray[np.float64]



class Appearance(Protocol):
    """A face descriptor in two steps: ``sample(image_bgr, pose)`` cuts out of the frame
    what the descriptor needs (cheap: it runs when a track starts; ``None`` when the face
    cannot be described), ``describe(sample)`` gives the vector (costly: it runs only when a
    comparison needs it). Two faces with descriptors nearer than ``threshold`` (Euclidean)
    are the same person."""

    threshold: float

    def sample(self, image: Any, pose: Any) -> Any | None: ...

    def describe(self, sample: Any) -> FloatArray: ...


@dataclass
class KnownPerson:
    """What the tracker remembers of a person: when and where (box centre and width,
    pixels) they were last seen, the estimator track that shows them now (``None`` once
    lost), and their mean face descriptor (``None`` without an appearance model) over
    ``samples`` appearances, plus the ``pending`` samples not described yet."""

    id: int
    last_t: float
    centre: tuple[float, float]
    width: float
    face_id: int | None
    descriptor: FloatArray | None = None
    samples: int = 0
    in_view: bool = True
    after_cut: int = 0  # the number of the shot they were last seen in
    pending: list[Any] = field(default_factory=list)


@dataclass
class WaitingFace:
    """A face whose track started but whose person is not decided yet (a bounded tracker):
    its estimator track, its latest pose, its sample (``None``: cannot be described) and its
    descriptor once computed; ``frames``: the frames it has waited."""

    face_id: int
    pose: Any
    sample: Any | None
    descriptor: FloatArray | None = None
    frames: int = 0


def _centre(pose: Any) -> tuple[tuple[float, float], float]:
    x, y, w, h = (float(v) for v in pose.box)
    return (x + w / 2.0, y + h / 2.0), max(w, h, 1.0)


class PersonTracker:
    """Person ids for the faces of each frame (see the module docstring).

    ``max_people``: persons in view at once (more faces are ignored, smallest first);
    ``appearance``: an :class:`Appearance` model or ``None`` (position only);
    ``position_gate`` (box widths) and ``position_memory`` (seconds): re-identification by
    position without appearance; ``describe_budget``: descriptors computed at most per
    :meth:`assign` (``None``: no bound; see the module docstring). ``descriptors_computed``
    counts the descriptors, ``waited`` the frames faces waited for their person (a face not
    reported in a frame counts once).
    """

    def __init__(
        self,
        max_people: int = DEFAULT_MAX_PEOPLE,
        appearance: Appearance | None = None,
        position_gate: float = 1.5,
        position_memory: float = 3.0,
        describe_budget: int | None = None,
    ) -> None:
        if not isinstance(max_people, int) or isinstance(max_people, bool) or max_people < 1:
            raise ConfigurationError(f"Expected at least 1 person at once, but got {max_people!r}.")
        if describe_budget is not None and (
            not isinstance(describe_budget, int) or isinstance(describe_budget, bool)
            or describe_budget < 1
        ):
            raise ConfigurationError(
                f"Expected a budget of at least 1 descriptor per frame (or None), "
                f"but got {describe_budget!r}."
            )
        self.describe_budget = describe_budget
        self.max_people = max_people
        self.appearance = appearance
        self.position_gate = float(position_gate)
        self.position_memory = float(position_memory)
        self.known: dict[int, KnownPerson] = {}
        self._next_id = 1
        self._shot = 0
        self.descriptors_computed = 0  # how often the appearance model ran (its cost)
        self.waiting: list[WaitingFace] = []  # new tracks without a person yet (budget only)
        self.waited = 0

    def assign(
        self,
        poses: Sequence[Any],
        t: float,
        image: Any = None,
        cut: bool = False,
    ) -> list[tuple[int, Any]]:
        """``(person id, pose)`` for the faces followed in this frame, largest first.

        ``t`` in seconds (increasing); ``image`` (BGR) lets the appearance model describe
        new faces; ``cut``: a shot cut happened just before this frame.
        """
        if cut:
            self._shot += 1
            self.waiting.clear()
            for person in self.known.values():
                person.face_id = None
                person.in_view = False
        by_track = {p.face_id: p for p in self.known.values() if p.face_id is not None}
        waiting = {w.face_id: w for w in self.waiting}
        order = sorted(poses, key=lambda p: -float(p.box[2]) * float(p.box[3]))
        taken: dict[int, Any] = {}
        fresh: list[Any] = []
        held: set[int] = set()
        for pose in order:
            linked = by_track.get(pose.face_id)
            if linked is not None and linked.id not in taken:
                taken[linked.id] = pose
            elif pose.face_id in waiting and pose.face_id not in held:
                waiting[pose.face_id].pose = pose
                held.add(pose.face_id)
            else:
                fresh.append(pose)
        room = self.max_people - len(taken) - len(held)
        fresh = fresh[: max(room, 0)]
        if self.describe_budget is None or self.appearance is None:  # no descriptor to bound
            if fresh:
                self._reidentify(fresh, t, image, taken)
        else:
            self.waiting = [w for w in self.waiting if w.face_id in held]
            self.waiting += [WaitingFace(p.face_id, p, self._sample(image, p)) for p in fresh]
            self._decide_waiting(t, taken, self.describe_budget, ahead=not fresh)
        for person in self.known.values():
            person.in_view = person.id in taken
        for pid, pose in taken.items():
            person = self.known[pid]
            person.last_t = float(t)
            person.centre, person.width = _centre(pose)
            person.face_id = pose.face_id
            person.after_cut = self._shot
        return sorted(taken.items(), key=lambda item: -float(item[1].box[2]) * item[1].box[3])

    def _sample(self, image: Any, pose: Any) -> Any | None:
        if self.appearance is None or image is None:
            return None
        return self.appearance.sample(image, pose)

    def _describe(self, sample: Any) -> FloatArray:
        assert self.appearance is not None
        self.descriptors_computed += 1
        return np.asarray(self.appearance.describe(sample), dtype=np.float64).reshape(-1)

    def _reference(self, person: KnownPerson) -> FloatArray | None:
        """The person's mean descriptor, their pending samples described first (in the
        order they were seen: the mean is the one an eager tracker would hold)."""
        for sample in person.pending:
            self._fold(person, self._describe(sample))
        person.pending.clear()
        return person.descriptor

    def describe_ahead(self) -> bool:
        """Describe one pending sample now, ahead of the comparison that would need it (the
        person seen first, their oldest sample first): for a caller with time to spare
        between frames (the ROS node when no image waits), so that a frame where faces
        appear does not describe every pending sample at once. The means are those of
        describing at the comparison (the same samples folded in the same order), so the
        ids do not change. False when there is nothing to describe."""
        if self.appearance is None:
            return False
        for face in self.waiting:  # a bounded tracker's waiting faces first
            if face.sample is not None and face.descriptor is None:
                face.descriptor = self._describe(face.sample)
                return True
        for person in self.known.values():
            if person.pending:
                self._fold(person, self._describe(person.pending.pop(0)))
                return True
        return False

    def _decide_waiting(
        self, t: float, taken: dict[int, Any], budget: int, ahead: bool = True
    ) -> None:
        """Decide the waiting faces whose comparisons are computed, computing at most
        ``budget`` descriptors (the oldest face's first: its own, then the pending samples
        of the persons out of view it is compared with); the rest wait. A face that needs
        no descriptor is decided at once; the others in the order they came. Budget left
        describes a pending sample ahead when ``ahead`` (not in a frame where a track
        starts: its detection and landmarks cost most already)."""
        spent = 0
        blocked = False
        still: list[WaitingFace] = []
        for face in self.waiting:
            out = [p for p in self.known.values() if p.id not in taken]
            compare = face.sample is not None and any(
                p.descriptor is not None or p.pending for p in out)
            if compare:
                if blocked:
                    still.append(face)
                    continue
                if face.descriptor is None and spent < budget:
                    face.descriptor = self._describe(face.sample)
                    spent += 1
                for person in out:
                    while person.pending and spent < budget:
                        self._fold(person, self._describe(person.pending.pop(0)))
                        spent += 1
                if face.descriptor is None or any(p.pending for p in out):
                    blocked = True
                    still.append(face)
                    continue
            self._decide(face, out, t, taken)
        for face in still:
            face.frames += 1
        self.waited += len(still)
        self.waiting = still
        while ahead and spent < budget and self.describe_ahead():
            spent += 1

    def _decide(self, face: WaitingFace, out: list[KnownPerson], t: float,
                taken: dict[int, Any]) -> None:
        """A waiting face's person: the nearest of the persons ``out`` of view (by
        appearance, as :meth:`_reidentify`; by position for a face without a sample, from
        persons without a descriptor), else a new person."""
        centre, width = _centre(face.pose)
        best: tuple[float, int] | None = None
        for person in out:
            has_ref = person.descriptor is not None or bool(person.pending)
            cost: float | None = None
            if face.descriptor is not None and person.descriptor is not None:
                assert self.appearance is not None
                dist = float(np.linalg.norm(face.descriptor - person.descriptor))
                if dist < self.appearance.threshold:
                    cost = dist / self.appearance.threshold
            elif face.sample is None and not has_ref:
                recent = t - person.last_t <= self.position_memory
                if person.after_cut != self._shot or not recent:
                    continue
                gap = math.dist(centre, person.centre) / max(width, person.width)
                if gap < self.position_gate:
                    cost = gap / self.position_gate
            if cost is not None and (best is None or cost < best[0]):
                best = (cost, person.id)
        if best is not None:
            pid = best[1]
        else:
            pid = self._next_id
            self._next_id += 1
            self.known[pid] = KnownPerson(pid, float(t), centre, width, face.face_id)
        taken[pid] = face.pose
        person = self.known[pid]
        if face.descriptor is not None:
            self._reference(person)  # earlier samples first
            self._fold(person, face.descriptor)
        elif face.sample is not None:
            person.pending.append(face.sample)

    def _reidentify(self, fresh: list[Any], t: float, image: Any, taken: dict[int, Any]) -> None:
        """Match new tracks to known persons out of view; the rest become new persons.

        Descriptors are computed only for a comparison: a new track's when some person out
        of view has one too, a person's pending samples when a new track is compared with
        them. A track that starts while nobody is out of view (the first face of a
        session) costs only its sample."""
        samples = [self._sample(image, pose) for pose in fresh]
        described: dict[int, FloatArray] = {}
        pairs: list[tuple[float, int, int]] = []  # (cost in [0, 1), fresh index, person id)
        for i, pose in enumerate(fresh):
            centre, width = _centre(pose)
            for person in self.known.values():
                if person.id in taken:
                    continue
                has_ref = person.descriptor is not None or bool(person.pending)
                if samples[i] is not None and has_ref:
                    assert self.appearance is not None
                    if i not in described:
                        described[i] = self._describe(samples[i])
                    ref = self._reference(person)
                    assert ref is not None
                    dist = float(np.linalg.norm(described[i] - ref))
                    if dist < self.appearance.threshold:
                        pairs.append((dist / self.appearance.threshold, i, person.id))
                elif samples[i] is None and not has_ref:
                    recent = t - person.last_t <= self.position_memory
                    if person.after_cut != self._shot or not recent:
                        continue
                    gap = math.dist(centre, person.centre) / max(width, person.width)
                    if gap < self.position_gate:
                        pairs.append((gap / self.position_gate, i, person.id))
        pairs.sort()
        matched: dict[int, int] = {}
        for _cost, i, pid in pairs:
            if i in matched or pid in taken:
                continue
            matched[i] = pid
            taken[pid] = fresh[i]
        for i, pose in enumerate(fresh):
            if i in matched:
                pid = matched[i]
            else:
                pid = self._next_id
                self._next_id += 1
                centre, width = _centre(pose)
                self.known[pid] = KnownPerson(pid, float(t), centre, width, pose.face_id)
                taken[pid] = pose
            person = self.known[pid]
            if i in described:
                self._reference(person)  # earlier samples first
                self._fold(person, described[i])
            elif samples[i] is not None:
                person.pending.append(samples[i])

    @staticmethod
    def _fold(person: KnownPerson, descriptor: FloatArray) -> None:
        """Keep the mean of the descriptors seen of a person."""
        if person.descriptor is None:
            person.descriptor, person.samples = descriptor, 1
        else:
            n = person.samples
            person.descriptor = (person.descriptor * n + descriptor) / (n + 1)
            person.samples = n + 1
