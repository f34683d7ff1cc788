"""Record withme's outputs on the shared data, and compare two such records byte for byte.

A change that only moves code (the layout of issue 22, a refactor) must leave every output
as it was. This script runs, with the ``withme`` on the PATH:

* ``withme demo --out OUT/demo``;
* ``withme track CLIP --scene hri2016 --out OUT/track/CLIP`` for every clip of
  ``../shared/data/videos``;
* ``withme analyze ../shared/data/hri2016/subject_* --preset hri2016 --out OUT/analyze``;

then compares two records file by file. What legitimately differs from run to run is
blanked before the comparison, and only that: the run's start and end times and the inputs'
modification times in ``session.json`` (and the checksum of the demo's generated input,
whose ELAN file carries its date), the output folder's own path wherever it is written,
the date of a report, of an ELAN file and of a matplotlib SVG, and the timing lines that
``withme`` prints.
Everything else, CSV, JSON, HTML, PNG, MP4, must be equal byte for byte.

Use::

    python tools/compare_outputs.py record /tmp/before     # on the old tree
    python tools/compare_outputs.py record /tmp/after      # on the new tree
    python tools/compare_outputs.py diff /tmp/before /tmp/after

``diff`` prints one line per differing or missing file and exits 1 if there is any, 0 if
the two records are equal.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SHARED = (ROOT.parent / "shared" / "data").resolve()  # one spelling from every checkout

#: keys of session.json (at any depth) whose values are the run's clock, not its result
VOLATILE_KEYS = ("started", "ended", "mtime_ns")
SVG_DATE = re.compile(rb"<dc:date>[^<]*</dc:date>")
HTML_DATE = re.compile(rb"generated \d{4}-\d\d-\d\d \d\d:\d\d UTC")
EAF_DATE = re.compile(rb'DATE="[^"]*"')
#: the report's provenance row of a generated ELAN file (its checksum follows its date)
EAF_ROW = re.compile(rb"(\.eaf</code></td><td class=\"num\">)\d+(</td><td><code>)[0-9a-f]{64}")


def _run(args: list[str], log: Path) -> None:
    """Run one withme command, its output into ``log``; stop on a failure."""
    with log.open("ab") as out:
        out.write(("$ " + " ".join(args) + "\n").encode())
        out.flush()
        done = subprocess.run(args, stdout=out, stderr=subprocess.STDOUT, check=False)
    if done.returncode != 0:
        sys.exit(f"compare_outputs: {' '.join(args)} failed with {done.returncode}; see {log}")


def record(out: Path) -> None:
    """Write every output of the comparison into ``out`` (which must not exist)."""
    if not SHARED.is_dir():
        sys.exit(f"compare_outputs: {SHARED} is absent; the record needs the shared data")
    if out.exists():
        sys.exit(f"compare_outputs: {out} exists; give a new folder")
    out.mkdir(parents=True)
    log = out / "commands.log"
    _run(["withme", "demo", "--out", str(out / "demo"), "--quiet"], log)
    for clip in sorted((SHARED / "videos").iterdir()):
        dest = out / "track" / clip.stem
        _run(["withme", "track", str(clip), "--scene", "hri2016", "--out", str(dest),
              "--no-progress", "--no-show", "--quiet"], log)
    sessions = sorted(str(p) for p in (SHARED / "hri2016").glob("subject_*"))
    _run(["withme", "analyze", *sessions, "--preset", "hri2016",
          "--out", str(out / "analyze"), "--quiet"], log)
    print(f"recorded {sum(1 for p in out.rglob('*') if p.is_file())} files in {out}")


def _blank_json(value: object) -> object:
    if isinstance(value, dict):
        blank = dict(value)
        if isinstance(blank.get("what"), str) and "demo/input" in blank["what"]:
            blank.pop("sha256", None)  # the generated ELAN file carries its date
            blank.pop("size", None)
        return {k: ("<clock>" if k in VOLATILE_KEYS else _blank_json(v)) for k, v in blank.items()}
    if isinstance(value, list):
        return [_blank_json(v) for v in value]
    return value


def normalised(path: Path, root: Path) -> bytes:
    """The bytes of ``path`` with what varies from run to run blanked (see the module)."""
    data = path.read_bytes()
    data = data.replace(str(root).encode(), b"<OUT>")
    if path.name == "session.json":
        data = json.dumps(_blank_json(json.loads(data)), indent=1, sort_keys=True).encode()
    elif path.suffix == ".html":
        data = HTML_DATE.sub(b"generated <date>", data)
        data = EAF_ROW.sub(rb"\1<size>\2<sha256>", data)
    elif path.suffix == ".eaf":
        data = EAF_DATE.sub(b'DATE=""', data, count=1)
    elif path.suffix == ".svg":
        data = SVG_DATE.sub(b"<dc:date/>", data)
    elif path.name == "commands.log":
        data = b"\n".join(line for line in data.splitlines()
                          if not re.search(rb"\d+(\.\d+)? ?(s|ms|fps|frames/s)\b", line))
    return data


def diff(a: Path, b: Path) -> int:
    """Print the files that differ between two records; return the number of them."""
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    bad = 0
    for rel in sorted(files_a | files_b):
        if rel not in files_b or rel not in files_a:
            print(f"only in {a if rel in files_a else b}: {rel}")
            bad += 1
            continue
        da, db = normalised(a / rel, a), normalised(b / rel, b)
        if da != db:
            print(f"differs: {rel} ({hashlib.sha256(da).hexdigest()[:12]} "
                  f"against {hashlib.sha256(db).hexdigest()[:12]})")
            bad += 1
    print(f"{len(files_a | files_b)} files compared, {bad} differ")
    return bad


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="verb", required=True)
    rec = sub.add_parser("record", help="run the commands, outputs into a new folder")
    rec.add_argument("out", type=Path)
    dif = sub.add_parser("diff", help="compare two records")
    dif.add_argument("a", type=Path)
    dif.add_argument("b", type=Path)
    args = parser.parse_args(argv)
    if args.verb == "record":
        record(args.out.resolve())
        return 0
    return 1 if diff(args.a.resolve(), args.b.resolve()) else 0


if __name__ == "__main__":
    raise SystemExit(main())
