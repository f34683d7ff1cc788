"""``withme track --no-mesh-mirror``: the face mesh without its mirror image on a real clip,
recorded in ``session.json``."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from conftest import shared_path
from withme.cli import main
from withme.pose import unavailable_reason

pytestmark = pytest.mark.skipif(unavailable_reason("mesh") is not None,
                                reason=str(unavailable_reason("mesh")))


def _track(tmp_path: Path, *flags: str) -> tuple[list[dict[str, str]], dict[str, object]]:
    clip = shared_path("videos", "pyfeat_single_face.mp4")
    out = tmp_path / ("-".join(flags) or "default")
    assert main(["track", str(clip), "--scene", "hri2016", "--out", str(out), "--quiet",
                 *flags]) == 0
    rows = list(csv.DictReader((out / "pose.csv").read_text().splitlines()))
    return rows, json.loads((out / "session.json").read_text())["settings"]


def test_no_mesh_mirror_tracks_the_same_face_with_one_run_per_keyframe(tmp_path: Path) -> None:
    both, with_mirror = _track(tmp_path)
    once, without = _track(tmp_path, "--no-mesh-mirror")
    assert with_mirror["mesh_mirror"] is True and without["mesh_mirror"] is False
    assert with_mirror["method"] == without["method"] == "mesh"
    assert len(both) == len(once) > 60  # a face on the same frames
    assert [r["frame"] for r in both] == [r["frame"] for r in once]
    yaw = [(float(a["yaw"]), float(b["yaw"])) for a, b in zip(both, once, strict=True)]
    assert max(abs(a - b) for a, b in yaw) < 10.0  # the same face, turned alike
    assert sum(abs(a - b) > 0.05 for a, b in yaw) > len(yaw) // 2  # not the same runs
    paper, settings = _track(tmp_path, "--method", "paper")
    assert settings["mesh_mirror"] is None and len(paper) > 0
