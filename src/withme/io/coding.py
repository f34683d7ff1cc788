"""A manual coding of who looks at what, whatever file it comes in: one reader for the four.

:func:`read_coding` recognises

* an ELAN file (``.eaf``): one tier (``tier``, default the configuration's focus tier) of
  one person (``person``; needed when the poses have several people);
* a BORIS tabular events export (a header row naming ``Time``, ``Subject`` and
  ``Behavior``): each subject is a person (by name, or ``1`` for ``person_1``);
* a per-frame coding ``frame,t,person,vfoa`` (the ``vfoa_idiap`` format);
* a focus table ``t,person,targets`` (``focus.csv``'s own format; ``?`` = not coded);

and gives, per coded person, labelled times (frames) or labelled intervals, each with
where it was read (``file:line``, or ``file@seconds``) for messages. Labels stay text: the
study configuration reads them (:func:`withme.evaluation.frames.resolve`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from withme.errors import InputFileError

#: Kinds of coding files, by what :func:`read_coding` found.
CODING_KINDS: tuple[str, ...] = ("elan", "boris", "frames", "focus")


@dataclass
class Coding:
    """A read coding: per person (as written in the file), ``frames``: ``(t, label,
    where)`` and ``intervals``: ``(start, end, label, where)`` (seconds); ``label`` is
    ``""`` for a focus table's empty cell (no target); its ``?`` rows (unknown) are not
    coded."""

    source: str
    kind: str
    frames: dict[str, list[tuple[float, str, str]]] = field(default_factory=dict)
    intervals: dict[str, list[tuple[float, float, str, str]]] = field(default_factory=dict)

    @property
    def persons(self) -> list[str]:
        return sorted({*self.frames, *self.intervals})

    def __len__(self) -> int:
        return sum(map(len, self.frames.values())) + sum(map(len, self.intervals.values()))


def read_coding(path: str | Path, tier: str | None = None, person: str | None = None,
                default_tier: str | None = None) -> Coding:
    """The coding in ``path`` (see the module); an ELAN tier belongs to ``person``."""
    from withme.io.files import parse_csv, read_text

    p = Path(path)
    if not p.is_file():
        raise InputFileError(f"Coding file not found: {p}")
    if p.suffix.lower() == ".eaf":
        from withme.io.elan import read_elan

        name = tier or default_tier
        if not name:
            raise InputFileError(f"{p}: say which tier holds the coding (--tier).")
        if person is None:
            raise InputFileError(f"{p}: say whose coding the ELAN tier {name!r} is (--person).")
        items = read_elan(p, [name])[name]
        return Coding(str(p), "elan", intervals={person: [
            (a, b, lab, f"{p}@{a:.3f}s") for a, b, lab in items]})
    text = read_text(p, "Coding").lstrip("\ufeff")  # read once, to tell the kinds apart
    first = text.split("\n", 1)[0]
    head = [c.strip() for c in first.replace("\t", ",").split(",")]
    if head[:4] == ["frame", "t", "person", "vfoa"]:
        from withme.io.focustable import read_frame_coding

        frames: dict[str, list[tuple[float, str, str]]] = {}
        for row in read_frame_coding(p):
            frames.setdefault(row.person, []).append((row.t, row.label, f"{p}:{row.line}"))
        return Coding(str(p), "frames", frames=frames)
    if head[:3] == ["t", "person", "targets"] or head[:4] == ["t", "person", "role", "targets"]:
        from withme.io.files import RowTally
        from withme.io.focustable import read_focus_table

        frames = {}
        tally = RowTally(p, "focus table read as a coding")
        for r in read_focus_table(p):
            if r.targets is None:
                tally.drop("with targets '?' (not coded)", r.line)
                continue
            label = "|".join(r.targets)  # "" = no target (an empty cell)
            frames.setdefault(r.subject, []).append((r.t, label, f"{p}:{r.line}"))
            tally.keep()
        tally.report()
        return Coding(str(p), "focus", frames=frames)
    delimiter = "\t" if p.suffix.lower() == ".tsv" or "\t" in first else ","  # as read_boris
    rows = parse_csv("\n".join(text.splitlines()[:50]), p, delimiter)
    if any({"Time", "Subject", "Behavior"} <= {c.strip() for c in r} for r in rows[:50]):
        from withme.io.boris import read_boris

        return Coding(str(p), "boris", intervals={
            subject: [(a, b, lab, f"{p}@{a:.3f}s") for a, b, lab in items]
            for subject, items in read_boris(p).items()})
    raise InputFileError(
        f"{p}:1: not a coding withme reads: expected an ELAN .eaf file, a BORIS tabular "
        "export (Time, Subject, Behavior), 'frame,t,person,vfoa' or 't,person,targets', "
        f"got {','.join(head)[:80]!r}."
    )
