"""ELAN ``.eaf`` annotation files, through pympi-ling.

Times in ELAN are integer milliseconds; withme works in float seconds.
"""

from __future__ import annotations

import contextlib
import io
from collections.abc import Mapping, Sequence
from pathlib import Path

from withme.errors import WithmeError, require_module

#: One annotation: ``(start_s, end_s, value)``, half-open ``[start, end)``.
Annotation = tuple[float, float, str]


def _load(path: Path):  # type: ignore[no-untyped-def]
    require_module("pympi", "analysis")
    import pympi

    if not path.is_file():
        raise WithmeError(f"ELAN file not found: {path}")
    if path.stat().st_size == 0:
        raise WithmeError(f"{path}: the ELAN file is empty.")
    try:
        # pympi prints version notes on stdout; keep our output clean
        with contextlib.redirect_stdout(io.StringIO()):
            return pympi.Elan.Eaf(str(path), suppress_version_warning=True)
    except Exception as exc:  # pympi raises whatever its XML parser raises
        reason = f"{type(exc).__name__}: {exc}"
        raise WithmeError(f"{path}: not a readable ELAN file ({reason})") from None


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
        raise WithmeError(
            f"{p}: no tier named {', '.join(repr(t) for t in missing)}; "
            f"the file has: {', '.join(repr(t) for t in available) or 'no tiers'}."
        )
    out: dict[str, list[Annotation]] = {}
    for tier in tiers:
        problems = []
        raw = []
        for item in eaf.get_annotation_data_for_tier(tier):
            if item[0] is None or item[1] is None:
                problems.append(
                    f"annotation {item[2]!r} is not aligned to a time (a subdivision tier "
                    "with unaligned time slots: align it in ELAN, or code on a time-aligned tier)"
                )
            else:
                raw.append(item)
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

            raise collect(problems, f"{p}: tier {tier!r}")
        out[tier] = annotations
    return out


def write_elan(
    path: str | Path, tiers: Mapping[str, Sequence[Annotation]], media: str | None = None
) -> Path:
    """Write tiers of ``(start_s, end_s, value)`` annotations to an ELAN file."""
    require_module("pympi", "analysis")
    import pympi

    eaf = pympi.Elan.Eaf(author="withme")
    if media:
        eaf.add_linked_file(media)
    for tier, items in tiers.items():
        eaf.add_tier(tier)
        for start, end, value in items:
            eaf.add_annotation(tier, round(start * 1000), round(end * 1000), value)
    if "default" in eaf.get_tier_names() and "default" not in tiers:
        eaf.remove_tier("default")
    p = Path(path)
    with contextlib.redirect_stdout(io.StringIO()):
        eaf.to_file(str(p), pretty=True)
    return p
