"""Content hashes of a session's inputs and settings, and the stamp that marks it complete.

A session folder is complete when its ``session.json`` (the record ``withme track`` writes,
:mod:`withme.io.record`, which the batch completes with its stamp, written last,
atomically; folders of withme 0.1 have ``withme-batch.json``, still read) has a key that
matches the current inputs and settings, and every output file it lists is there
with the size and SHA-256 recorded. The key is the SHA-256 of the inputs' content hashes
(video or image folder, scene, configuration, phases, coding, camera: the files, not their
names or times) and of the settings (rate, method, fov, options, withme's version).

Hashing reads the whole video (SHA-256 ran at 250 MB/s here, 4 s per GB, on a loaded
machine); a file whose size and modification time (ns) are those recorded in the stamp
keeps its recorded hash, so a rerun reads no video.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from withme.io.files import write_text_atomic
from withme.io.manifest import SessionSpec

#: The stamp in each session folder: the session's record.
STAMP = "session.json"
#: The stamp of withme 0.1 (read when a folder has no record).
OLD_STAMP = "withme-batch.json"
_CHUNK = 1 << 20


def sha256_file(path: Path) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with path.open("rb") as f:
        while chunk := f.read(_CHUNK):
            h.update(chunk)
    return h.hexdigest()


def _stat(path: Path) -> tuple[int, int]:
    """(size, mtime_ns) of a file, or of a folder's files summed / latest."""
    if path.is_dir():
        files = sorted(q for q in path.iterdir() if q.is_file())
        stats = [q.stat() for q in files]
        return (sum(s.st_size for s in stats) + len(files),
                max((s.st_mtime_ns for s in stats), default=0))
    st = path.stat()
    return st.st_size, st.st_mtime_ns


def hash_path(path: Path) -> str:
    """SHA-256 of a file, or of a folder's file names and contents (name order)."""
    if not path.is_dir():
        return sha256_file(path)
    h = hashlib.sha256()
    for q in sorted(q for q in path.iterdir() if q.is_file()):
        h.update(q.name.encode("utf-8") + b"\0" + sha256_file(q).encode("ascii") + b"\n")
    return h.hexdigest()


def _builtin(package: str, name: str) -> str:
    text = resources.files(package).joinpath(f"{name}.toml").read_bytes()
    return hashlib.sha256(text).hexdigest()


@dataclass(frozen=True)
class InputRecord:
    """One input of a session: what it is (path or built-in name) and its content hash."""

    what: str
    size: int
    mtime_ns: int
    sha256: str

    def to_dict(self) -> dict[str, Any]:
        return {"what": self.what, "size": self.size, "mtime_ns": self.mtime_ns,
                "sha256": self.sha256}


def input_records(
    spec: SessionSpec, known: Mapping[str, Any] | None = None
) -> dict[str, InputRecord]:
    """The content hash of every input of ``spec``; ``known`` (a stamp's ``inputs``) gives
    hashes to reuse for files whose path, size and modification time are unchanged."""
    known = known or {}
    out: dict[str, InputRecord] = {}

    def file(role: str, path: Path | None) -> None:
        if path is None:
            return
        size, mtime = _stat(path)
        old = known.get(role)
        if (isinstance(old, dict) and old.get("what") == str(path) and old.get("size") == size
                and old.get("mtime_ns") == mtime and isinstance(old.get("sha256"), str)):
            out[role] = InputRecord(str(path), size, mtime, old["sha256"])
        else:
            out[role] = InputRecord(str(path), size, mtime, hash_path(path))

    file("video", spec.video)
    if isinstance(spec.scene, Path):
        file("scene", spec.scene)
    else:
        out["scene"] = InputRecord(f"built-in {spec.scene}", 0, 0,
                                   _builtin("withme.scenes", spec.scene))
    if spec.preset is not None:
        out["config"] = InputRecord(f"preset {spec.preset}", 0, 0,
                                    _builtin("withme.presets", spec.preset))
    file("config", spec.config)
    file("phases", spec.phases)
    file("coding", spec.coding)
    file("camera", spec.camera)
    return out


def session_key(inputs: Mapping[str, InputRecord], settings: Mapping[str, Any],
                fps: float | None) -> str:
    """SHA-256 of the inputs' content hashes and the settings (what the outputs depend on)."""
    data = {
        "inputs": {role: rec.sha256 for role, rec in sorted(inputs.items())},
        "settings": dict(sorted(settings.items())),
        "fps": fps,
    }
    return hashlib.sha256(json.dumps(data, sort_keys=True).encode("utf-8")).hexdigest()


def read_stamp(folder: Path) -> dict[str, Any] | None:
    """The stamp of a session folder, or None (absent or unreadable: not complete)."""
    for name in (STAMP, OLD_STAMP):
        try:
            data = json.loads((folder / name).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            continue
        return data if isinstance(data, dict) else None
    return None


def output_records(folder: Path) -> dict[str, dict[str, Any]]:
    """Size and SHA-256 of every file of a session folder but the stamp (name order)."""
    return {
        q.name: {"size": q.stat().st_size, "sha256": sha256_file(q)}
        for q in sorted(folder.iterdir())
        if q.is_file() and q.name not in (STAMP, OLD_STAMP)
    }


def write_stamp(folder: Path, key: str, inputs: Mapping[str, InputRecord],
                settings: Mapping[str, Any], frames: int, with_face: int) -> None:
    """Mark ``folder`` complete: its key, inputs, settings and outputs (atomically, last),
    added to the record the run wrote (the tracker's settings kept, the batch's added)."""
    try:
        record = json.loads((folder / STAMP).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        record = {}
    record = record if isinstance(record, dict) else {}
    old_settings = record.get("settings")
    data = {
        **record,
        "complete": True,
        "key": key,
        "inputs": {role: rec.to_dict() for role, rec in sorted(inputs.items())},
        "settings": dict(sorted(settings.items())),
        "track_settings": old_settings if isinstance(old_settings, dict) else {},
        "frames": frames,
        "with_face": with_face,
        "outputs": output_records(folder),
    }
    write_text_atomic(folder / STAMP, json.dumps(data, indent=1, sort_keys=True) + "\n",
                      "session record")


def is_complete(folder: Path, key: str) -> tuple[bool, str]:
    """Whether ``folder`` holds complete outputs for ``key``, and if not, why."""
    stamp = read_stamp(folder)
    if stamp is None or stamp.get("complete") is not True:
        return False, "not run yet" if not folder.exists() else "incomplete (cut off?)"
    if stamp.get("key") != key:
        return False, "inputs or settings changed"
    outputs = stamp.get("outputs")
    if not isinstance(outputs, dict) or not outputs:
        return False, "incomplete (no outputs recorded)"
    for name, rec in outputs.items():
        q = folder / name
        if not q.is_file() or not isinstance(rec, dict) or q.stat().st_size != rec.get("size"):
            return False, f"output {name} missing or changed"
        if sha256_file(q) != rec.get("sha256"):
            return False, f"output {name} changed"
    return True, "complete, inputs and settings unchanged"
