"""ELAN ``.eaf`` annotation files, through pympi-ling.

Times in ELAN are integer milliseconds; withme works in float seconds.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from withme.data.timeline import MAX_SESSION
from withme.errors import InputFileError, require_module

#: One annotation: ``(start_s, end_s, value)``, half-open ``[start, end)``.
Annotation = tuple[float, float, str]


def _load(path: Path):  # type: ignore[no-untyped-def]
    require_module("pympi", "analysis")
    import pympi

    if not path.is_file():
        raise InputFileError(f"ELAN file not found: {path}")
    if path.stat().st_size == 0:
        raise InputFileError(f"{path}: the ELAN file is empty.")
    try:
        # pympi prints version notes on stdout; keep our output clean
        with contextlib.redirect_stdout(io.StringIO()):
            return pympi.Elan.Eaf(str(path), suppress_version_warning=True)
    except Exception as exc:  # pympi raises whatever its XML parser raises
        reason = f"{type(exc).__name__}: {exc}"
        raise InputFileError(f"{path}: not a readable ELAN file ({reason})") from None


_Item = tuple[int | None, int | None, str]

#: Latest time an annotation may have (ms): the longest session withme reads.
_MAX_MS = int(MAX_SESSION * 1000)


def _tier_data(eaf: Any, tier: str) -> tuple[list[_Item], list[str]]:
    """``(start_ms, end_ms, value)`` of every annotation of a tier, and the problems of a
    hand-edited file that pympi's own getters would raise ``KeyError`` or recurse forever on:
    a time slot the ``TIME_ORDER`` lacks, a reference to a missing annotation, a cycle of
    references. A reference annotation takes the times of the aligned one it refers to."""
    aligned, refs = eaf.tiers[tier][0], eaf.tiers[tier][1]
    out: list[_Item] = []
    problems: list[str] = []

    def times(aid: str, ts1: str, ts2: str) -> tuple[int | None, int | None] | None:
        missing = [ts for ts in (ts1, ts2) if ts not in eaf.timeslots]
        if missing:
            problems.append(
                f"annotation {aid!r} refers to time slot {', '.join(map(repr, missing))}, which "
                "the file's TIME_ORDER does not have"
            )
            return None
        values = eaf.timeslots[ts1], eaf.timeslots[ts2]
        bad = [v for v in values if v is not None and not 0 <= v <= _MAX_MS]
        if bad:
            problems.append(
                f"annotation {aid!r} has the time {bad[0]} ms, outside 0 to {_MAX_MS} ms "
                "(7 days)"
            )
            return None
        return values

    for aid, (ts1, ts2, value, *_) in aligned.items():
        found = times(aid, ts1, ts2)
        if found is not None:
            out.append((found[0], found[1], "" if value is None else str(value)))
    for aid, (ref, value, *_) in refs.items():
        seen = {aid}
        current = ref
        found = None
        while True:
            owner = eaf.annotations.get(current)
            if current in seen or owner not in eaf.tiers:
                what = "a cycle of references" if current in seen else "a missing annotation"
                problems.append(f"reference annotation {aid!r} leads to {what} ({current!r})")
                break
            seen.add(current)
            owner_aligned, owner_refs = eaf.tiers[owner][0], eaf.tiers[owner][1]
            if current in owner_aligned:
                found = times(current, owner_aligned[current][0], owner_aligned[current][1])
                break
            if current not in owner_refs:
                problems.append(f"reference annotation {aid!r} leads to a missing annotation "
                                f"({current!r})")
                break
            current = owner_refs[current][0]
        if found is not None:
            out.append((found[0], found[1], "" if value is None else str(value)))
    return out, problems


def _xml_problems(path: Path, tiers: Sequence[str]) -> list[str]:
    """What pympi's dictionaries would hide, read from the XML itself (quotes, spaces
    around ``=`` and entities are the parser's business, not a byte search's): several
    tiers named like one of ``tiers`` (pympi keeps the last), and an ``ANNOTATION_ID``
    used twice in those tiers (pympi keeps one of the annotations)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError):  # pympi read it; nothing more to say here
        return []
    problems = []
    wanted = set(tiers)
    named: dict[str, int] = {}
    ids: dict[str, list[str]] = {}
    for el in root.iter("TIER"):
        tier = el.get("TIER_ID", "")
        named[tier] = named.get(tier, 0) + 1
        for ann in el.iter():
            if ann.tag in ("ALIGNABLE_ANNOTATION", "REF_ANNOTATION"):
                ids.setdefault(ann.get("ANNOTATION_ID", ""), []).append(tier)
    for tier in tiers:
        if named.get(tier, 0) > 1:
            problems.append(f"{named[tier]} tiers are named {tier!r}; a tier read must be one "
                            "tier (rename or delete the others in ELAN)")
    for aid, owners in ids.items():
        if len(owners) > 1 and wanted.intersection(owners):
            problems.append(f"the annotation id {aid!r} is used {len(owners)} times (tiers "
                            f"{', '.join(map(repr, dict.fromkeys(owners)))}): one of them "
                            "would be lost; give each annotation its own id")
    return problems


def elan_tier_names(path: str | Path) -> list[str]:
    """Names of the tiers of an ELAN file."""
    return list(_load(Path(path)).get_tier_names())


def read_elan(path: str | Path, tiers: Sequence[str]) -> dict[str, list[Annotation]]:
    """Annotations of the named tiers, sorted by start time, in seconds.

    A missing tier, an annotation that ends before it starts, and overlapping annotations
    in one tier are errors naming the file, the tier and the times.
    """
    p = Path(path)
    eaf = _load(p)
    available = list(eaf.get_tier_names())
    missing = [t for t in tiers if t not in available]
    if missing:
        raise InputFileError(
            f"{p}: no tier named {', '.join(repr(t) for t in missing)}; "
            f"the file has: {', '.join(repr(t) for t in available) or 'no tiers'}."
        )
    duplicated = _xml_problems(p, tiers)
    if duplicated:
        from withme.errors import collect

        raise collect(duplicated, f"Invalid ELAN file {p}", kind=InputFileError)
    out: dict[str, list[Annotation]] = {}
    for tier in tiers:
        raw: list[tuple[int, int, str]] = []
        items, problems = _tier_data(eaf, tier)
        for item in items:
            if item[0] is None or item[1] is None:
                problems.append(
                    f"annotation {item[2]!r} is not aligned to a time (a subdivision tier "
                    "with unaligned time slots: align it in ELAN, or code on a time-aligned tier)"
                )
            else:
                raw.append((int(item[0]), int(item[1]), item[2]))
        raw.sort(key=lambda a: (a[0], a[1]))
        annotations: list[Annotation] = []
        for item in raw:
            start_ms, end_ms, value = int(item[0]), int(item[1]), str(item[2])
            if end_ms <= start_ms:
                problems.append(
                    f"annotation {value!r} at {start_ms / 1000:.3f} s ends at {end_ms / 1000:.3f} s"
                )
                continue
            if annotations and start_ms / 1000 < annotations[-1][1]:
                prev = annotations[-1]
                problems.append(
                    f"annotation {value!r} [{start_ms / 1000:.3f}, {end_ms / 1000:.3f}) s overlaps "
                    f"{prev[2]!r} [{prev[0]:.3f}, {prev[1]:.3f}) s"
                )
            annotations.append((start_ms / 1000, end_ms / 1000, value))
        if problems:
            from withme.errors import collect

            raise collect(problems, f"{p}: tier {tier!r}", kind=InputFileError)
        out[tier] = annotations
    return out


#: MIME types ELAN knows for linked media, by file suffix.
MIME_TYPES = {".mp4": "video/mp4", ".m4v": "video/mp4", ".mov": "video/quicktime",
              ".mpg": "video/mpeg", ".mpeg": "video/mpeg", ".avi": "video/x-msvideo",
              ".wav": "audio/x-wav", ".mp3": "audio/mpeg", ".ogg": "video/ogg",
              ".webm": "video/webm", ".mkv": "video/x-matroska"}
#: The linguistic type of every tier withme writes (time-aligned, no constraint).
LINGUISTIC_TYPE = "default-lt"
#: ELAN's four constraint stereotypes, declared as ELAN itself writes them.
_CONSTRAINTS = (
    ("Time_Subdivision", "Time subdivision of parent annotation's time interval, no time gaps "
     "allowed within this interval"),
    ("Symbolic_Subdivision", "Symbolic subdivision of a parent annotation. Annotations "
     "refering to the same parent are ordered"),
    ("Symbolic_Association", "1-1 association with a parent annotation"),
    ("Included_In", "Time alignable annotations within the parent annotation's time interval, "
     "gaps are allowed"),
)


def write_elan(
    path: str | Path,
    tiers: Mapping[str, Sequence[Annotation]],
    media: str | Path | None = None,
    author: str = "withme",
) -> Path:
    """Write tiers of ``(start_s, end_s, value)`` annotations as an ELAN 3.0 file.

    The document follows ELAN's EAF 3.0 schema (``EAFv3.0.xsd``): ``HEADER`` (milliseconds;
    with ``media``, one ``MEDIA_DESCRIPTOR`` with the absolute file URL, the URL relative to
    the file written, and the MIME type), ``TIME_ORDER`` (one time slot per distinct time,
    in time order), one ``TIER`` per entry of ``tiers`` with ``ALIGNABLE_ANNOTATION``s,
    one time-aligned ``LINGUISTIC_TYPE`` and ELAN's ``CONSTRAINT`` stereotypes. Times are
    rounded to whole milliseconds; an annotation must end after it starts.
    """
    import os
    import xml.etree.ElementTree as ET
    from datetime import datetime, timezone

    p = Path(path)
    problems = []
    for tier, items in tiers.items():
        for start, end, value in items:
            if not (round(end * 1000) > round(start * 1000) >= 0):
                problems.append(f"tier {tier!r}: annotation {value!r} [{start}, {end}) s")
    if problems:
        from withme.errors import collect

        raise collect(
            problems, f"{p}: annotations must end after they start, at t >= 0", kind=InputFileError
        )
    stamp = datetime.now(timezone.utc).astimezone().isoformat(timespec="seconds")
    root = ET.Element("ANNOTATION_DOCUMENT", {
        "AUTHOR": author, "DATE": stamp, "FORMAT": "3.0", "VERSION": "3.0",
        "xmlns:xsi": "http://www.w3.org/2001/XMLSchema-instance",
        "xsi:noNamespaceSchemaLocation": "http://www.mpi.nl/tools/elan/EAFv3.0.xsd",
    })
    header = ET.SubElement(root, "HEADER", {"MEDIA_FILE": "", "TIME_UNITS": "milliseconds"})
    if media is not None:
        m = Path(media).resolve()
        try:
            rel = os.path.relpath(m, p.resolve().parent)
        except ValueError:  # another drive (Windows)
            rel = m.name
        ET.SubElement(header, "MEDIA_DESCRIPTOR", {
            "MEDIA_URL": m.as_uri(),
            "MIME_TYPE": MIME_TYPES.get(m.suffix.lower(), "unknown"),
            "RELATIVE_MEDIA_URL": "./" + Path(rel).as_posix(),
        })
    n_annotations = sum(len(items) for items in tiers.values())
    ET.SubElement(header, "PROPERTY", {"NAME": "lastUsedAnnotationId"}).text = str(n_annotations)
    times = sorted({round(t * 1000) for items in tiers.values() for a, b, _ in items
                    for t in (a, b)})
    slot = {ms: f"ts{k}" for k, ms in enumerate(times, start=1)}
    order = ET.SubElement(root, "TIME_ORDER")
    for ms in times:
        ET.SubElement(order, "TIME_SLOT", {"TIME_SLOT_ID": slot[ms], "TIME_VALUE": str(ms)})
    k = 0
    for tier, items in tiers.items():
        el = ET.SubElement(root, "TIER", {"LINGUISTIC_TYPE_REF": LINGUISTIC_TYPE,
                                          "TIER_ID": tier})
        for start, end, value in sorted(items):
            k += 1
            ann = ET.SubElement(ET.SubElement(el, "ANNOTATION"), "ALIGNABLE_ANNOTATION", {
                "ANNOTATION_ID": f"a{k}",
                "TIME_SLOT_REF1": slot[round(start * 1000)],
                "TIME_SLOT_REF2": slot[round(end * 1000)],
            })
            ET.SubElement(ann, "ANNOTATION_VALUE").text = str(value)
    ET.SubElement(root, "LINGUISTIC_TYPE", {"GRAPHIC_REFERENCES": "false",
                                            "LINGUISTIC_TYPE_ID": LINGUISTIC_TYPE,
                                            "TIME_ALIGNABLE": "true"})
    for stereotype, description in _CONSTRAINTS:
        ET.SubElement(root, "CONSTRAINT", {"DESCRIPTION": description, "STEREOTYPE": stereotype})
    ET.indent(root, space="    ")
    from withme.io.files import atomic_open

    with atomic_open(p, "ELAN file", binary=True) as f:  # the old file or the new, whole
        f.write(b'<?xml version="1.0" encoding="UTF-8"?>\n')
        ET.ElementTree(root).write(f, encoding="utf-8", xml_declaration=False)
    return p
