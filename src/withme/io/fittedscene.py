"""Writing a fitted scene: the scene's own TOML, with the fitted eye-head lines and a record.

``withme scene fit`` writes the scene it was given (its TOML text as it is, less any
``[attention]`` and ``[fit]`` tables of an earlier fit) followed by::

    [fit]                                   # what the fit was made on (not read by withme)
    withme = "0.2.0"
    created = "2026-12-23T17:40:00Z"
    command = "withme scene fit ..."
    method = "coding"                       # or "unsupervised"
    poses = { path = "...", bytes = 220222, sha256 = "..." }
    ...

    [attention.people.person_1]
    tolerance = 17.0                        # degrees, with a coding

    [attention.people.person_1.targets.Robot]
    offset = [-2.1, -6.3]                   # pan, tilt (degrees): where the gaze goes
    seconds = 10.2                          # of looks fitted on (the adaptive prior's weight)
    offset_sd = [0.3, 0.1]                  # standard errors (not read by withme)
    frames = 233.0

The result is parsed as a scene before it is written, and written whole (a temporary file
renamed into place): a failure leaves no file, never half of one.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from withme.io.files import read_text, write_text_atomic

if TYPE_CHECKING:
    from withme.attention.adaptive import PersonGaze


class PersonFit(Protocol):
    """What the writer reads of one person's fit (:class:`withme.fitting.fit.PersonFit`,
    from the stage above, which this module does not import): the fitted ``gaze``, and per
    target the offset's standard errors (pan, tilt; degrees) and the frames it used."""

    @property
    def gaze(self) -> PersonGaze: ...

    @property
    def offset_sd(self) -> Mapping[str, tuple[float, float]]: ...

    @property
    def frames(self) -> Mapping[str, float]: ...

_TABLE = re.compile(r"^\s*\[\[?\s*([A-Za-z0-9_.\"' -]+?)\s*\]\]?\s*(#.*)?$")


def file_record(path: Path) -> dict[str, Any]:
    """``path`` (as given), its size in bytes and its SHA-256."""
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return {"path": str(path), "bytes": Path(path).stat().st_size, "sha256": h.hexdigest()}


def scene_text(scene: str | Path) -> tuple[str, Path | None]:
    """The TOML text of a scene (a built-in name or a file) and its file (``None`` for a
    built-in scene)."""
    from withme.io.scenefile import BUILTIN_SCENES

    if isinstance(scene, str) and scene in BUILTIN_SCENES:
        return resources.files("withme.scenes").joinpath(f"{scene}.toml").read_text("utf-8"), None
    p = Path(scene)
    return read_text(p, "Scene file"), p


def without_fit(text: str) -> str:
    """The TOML text less its ``[attention...]`` and ``[fit...]`` tables."""
    out: list[str] = []
    skipping = False
    for line in text.splitlines():
        m = _TABLE.match(line)
        if m:
            head = m.group(1).strip().strip("\"'")
            skipping = head == "fit" or head.startswith(("fit.", "attention"))
        if not skipping:
            out.append(line)
    while out and not out[-1].strip():
        out.pop()
    return "\n".join(out) + "\n"


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            return '"nan"'
        return repr(round(v, 6)) if isinstance(v, float) else str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, Mapping):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    return json.dumps(str(v), ensure_ascii=False)  # a TOML basic string


def _key(k: str) -> str:
    return k if re.fullmatch(r"[A-Za-z0-9_-]+", k) else json.dumps(k, ensure_ascii=False)


def fitted_text(source_text: str, fits: Mapping[str, PersonFit], record: Mapping[str, Any]
                ) -> str:
    """The fitted scene's TOML (see the module)."""
    lines = [without_fit(source_text).rstrip("\n"), "",
             "# Written by `withme scene fit`: per person and target, the offset (pan, tilt;",
             "# degrees) by which the person's estimated gaze misses the target when they",
             "# look at it, and what it was fitted on.", "[fit]"]
    lines += [f"{_key(k)} = {_value(v)}" for k, v in record.items()]
    for name, fit in fits.items():
        lines += ["", f"[attention.people.{_key(name)}]"]
        if fit.gaze.tolerance is not None:
            lines.append(f"tolerance = {_value(float(fit.gaze.tolerance))}")
        for target, offset in fit.gaze.offsets.items():
            lines += ["", f"[attention.people.{_key(name)}.targets.{_key(target)}]",
                      f"offset = {_value([float(v) for v in offset])}",
                      f"seconds = {_value(float(fit.gaze.seconds[target]))}",
                      f"offset_sd = {_value([float(v) for v in fit.offset_sd[target]])}",
                      f"frames = {_value(round(float(fit.frames[target]), 1))}"]
    return "\n".join(lines) + "\n"


def write_fitted_scene(out: Path, text: str, base: Path | None) -> Path:
    """Check ``text`` is a scene (trajectories relative to ``base``), then write it whole."""
    from withme.io.files import parse_toml
    from withme.io.scenefile import scene_from_dict

    data = parse_toml(text, out, "fitted scene")
    scene_from_dict(data, source=str(out), base=base, text=text)  # raises on a problem
    out.parent.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out, text, "fitted scene")
    return out
