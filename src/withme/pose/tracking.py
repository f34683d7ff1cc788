"""Face identities across frames: greedy matching of boxes by overlap."""

from __future__ import annotations

from dataclasses import dataclass, field

from withme.pose.filters import PoseFilter

Box = tuple[float, float, float, float]


def iou(a: Box, b: Box) -> float:
    """Intersection over union of two (x, y, w, h) boxes."""
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[0] + a[2], b[0] + b[2]), min(a[1] + a[3], b[1] + b[3])
    inter = max(0.0, x1 - x0) * max(0.0, y1 - y0)
    union = a[2] * a[3] + b[2] * b[3] - inter
    return inter / union if union > 0 else 0.0


@dataclass
class Track:
    face_id: int
    box: Box
    missed: int = 0
    filter: PoseFilter = field(default_factory=PoseFilter)


@dataclass
class IdAssigner:
    """Gives each face a stable id while it stays in view.

    A face keeps its id when its box overlaps (IoU >= ``min_iou``) the box of a face of the
    previous frames; a track unseen for more than ``max_missed`` frames is forgotten, and a
    new face gets the next unused id (ids are never reused).
    """

    min_iou: float = 0.3
    max_missed: int = 3
    tracks: list[Track] = field(default_factory=list)
    next_id: int = 0

    def reset(self) -> None:
        self.tracks.clear()
        self.next_id = 0

    def assign(self, boxes: list[Box]) -> list[Track]:
        pairs = sorted(
            (
                (iou(tr.box, b), ti, bi)
                for ti, tr in enumerate(self.tracks)
                for bi, b in enumerate(boxes)
            ),
            reverse=True,
        )
        matched: dict[int, Track] = {}
        used_tracks: set[int] = set()
        for score, ti, bi in pairs:
            if score < self.min_iou:
                break
            if ti in used_tracks or bi in matched:
                continue
            used_tracks.add(ti)
            matched[bi] = self.tracks[ti]
        for ti, tr in enumerate(self.tracks):
            if ti not in used_tracks:
                tr.missed += 1
        self.tracks = [tr for tr in self.tracks if tr.missed <= self.max_missed]
        out: list[Track] = []
        for bi, b in enumerate(boxes):
            found = matched.get(bi)
            if found is None:
                tr = Track(self.next_id, b)
                self.next_id += 1
                self.tracks.append(tr)
            else:
                tr = found
            tr.box = b
            tr.missed = 0
            out.append(tr)
        return out
