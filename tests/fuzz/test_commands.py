"""Every command on mutated inputs, in this process (``withme.cli.main``): each run exits 0, or
exits 2 with exactly one ``error:`` line; never another exception, never a traceback."""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path

import pytest

import hardening as h
from fuzz.engine import TALLY, Tally, assert_no_findings, count, mutate, rng_for, run_cli, run_one
from fuzz.test_readers import POSE_CSV

pytestmark = pytest.mark.filterwarnings("ignore::withme.errors.WithmeWarning")


def fuzz_command(name: str, n: int, folder: Path, files: dict[str, bytes],
                 argv: Callable[[Path, int], list[str]], binary: frozenset[str] = frozenset()
                 ) -> Tally:
    """``n`` runs of a command; before each, one of ``files`` (name -> seed bytes, written
    under ``folder``) is replaced by a mutated copy. ``argv(folder, k)`` gives the command."""
    tally = TALLY.setdefault(name, Tally())
    rng = rng_for(name)
    names = sorted(files)
    for k in range(n):
        if folder.exists():
            shutil.rmtree(folder)
        for file, data in files.items():
            h.write(folder / file, data)
        target = rng.choice(names)
        data, ops = mutate(rng, files[target], binary=target in binary)
        h.write(folder / target, data)
        keep = folder.parent / f"{name.replace(' ', '_')}_finding_{k}_{Path(target).name}"
        before = len(tally.findings)
        run_one(tally, f"{name} #{k} ({target}: {ops})", lambda k=k: run_cli(argv(folder, k)),
                keep)
        if len(tally.findings) > before:
            keep.write_bytes(data)
    return tally


def test_analyze(tmp_path: Path) -> None:
    files = {"s/capturedFoA.csv": h.ROBOT_LOG.encode(), "s/coding.eaf": h.EAF.encode(),
             "study.toml": h.CONFIG.encode(), "s/phases.csv": h.PHASES_CSV.encode()}

    def argv(folder: Path, k: int) -> list[str]:
        report = [] if k % 10 == 0 else ["--no-report"]  # the report (figures) now and then
        return ["analyze", str(folder / "s"), "--config", str(folder / "study.toml"), "--out",
                str(folder / "out"), "--quiet", *report]

    assert_no_findings(fuzz_command("command analyze", count(50), tmp_path / "run", files, argv))


def test_attend(tmp_path: Path) -> None:
    files = {"poses.csv": POSE_CSV.encode(), "scene.toml": h.SCENE.encode(),
             "tablet.csv": h.TRAJECTORY.encode(), "study.toml": h.CONFIG.encode(),
             "phases.csv": h.PHASES_CSV.encode()}

    def argv(folder: Path, k: int) -> list[str]:
        return ["attend", str(folder / "poses.csv"), "--scene", str(folder / "scene.toml"),
                "--config", str(folder / "study.toml"), "--phases", str(folder / "phases.csv"),
                "--out", str(folder / "out")]

    assert_no_findings(fuzz_command("command attend", count(60), tmp_path / "run", files, argv))


def test_pose(tmp_path: Path) -> None:
    files = {"a.png": h.png_bytes(), "cam.yml": h.OPENCV_CAMERA.encode()}

    def argv(folder: Path, k: int) -> list[str]:
        return ["pose", str(folder / "a.png"), "--camera-info", str(folder / "cam.yml"),
                "--out", str(folder / "p.csv"), "--no-progress"]

    assert_no_findings(fuzz_command("command pose", count(20), tmp_path / "run", files, argv,
                                    binary=frozenset({"a.png"})))


def test_track(tmp_path: Path) -> None:
    """Scene, configuration, phases, camera file and the video itself mutated."""
    video = h.write_video(tmp_path / "seed.mp4", frames=4, size=(96, 72), faststart=True)
    files = {"v.mp4": video.read_bytes(), "scene.toml": h.SCENE.encode(),
             "tablet.csv": h.TRAJECTORY.encode(), "study.toml": h.CONFIG.encode(),
             "phases.csv": h.PHASES_CSV.encode(), "cam.yaml": h.ROS_CAMERA.encode()}

    def argv(folder: Path, k: int) -> list[str]:
        return ["track", str(folder / "v.mp4"), "--scene", str(folder / "scene.toml"),
                "--config", str(folder / "study.toml"), "--phases", str(folder / "phases.csv"),
                "--camera-info", str(folder / "cam.yaml"), "--out", str(folder / "out"),
                "--no-progress"]

    assert_no_findings(fuzz_command("command track", count(25), tmp_path / "run", files, argv,
                                    binary=frozenset({"v.mp4"})))


def test_scene(tmp_path: Path) -> None:
    """``scene check`` (now and then with its figures) and ``scene preview`` on a blank
    image, with the poses, scene, configuration and camera file mutated."""
    files = {"poses.csv": POSE_CSV.encode(), "scene.toml": h.SCENE.encode(),
             "tablet.csv": h.TRAJECTORY.encode(), "study.toml": h.CONFIG.encode(),
             "cam.yml": h.OPENCV_CAMERA.encode(), "a.png": h.png_bytes()}

    def argv(folder: Path, k: int) -> list[str]:
        common = ["--scene", str(folder / "scene.toml"), "--config", str(folder / "study.toml"),
                  "--camera-info", str(folder / "cam.yml")]
        if k % 4 == 3:
            return ["scene", "preview", str(folder / "a.png"), "--poses",
                    str(folder / "poses.csv"), *common, "--out", str(folder / "out")]
        figures = [] if k % 4 == 0 else ["--no-figures"]
        return ["scene", "check", str(folder / "poses.csv"), *common, "--out",
                str(folder / "out"), "--quiet", *figures]

    assert_no_findings(fuzz_command("command scene", count(24), tmp_path / "run", files, argv,
                                    binary=frozenset({"a.png"})))
