"""Outputs never overwrite inputs, and a failed write leaves the old file or none.

Built from the cases of the fuzz report: ``pose img.jpg --out img.jpg``, ``pose DIR
--annotate DIR``, ``analyze S --out S``, ``track v.mp4 --annotate v.mp4``, ``attend ...
--phases S/phases.csv --out S``, through a symlink and another letter case; a full disk
(a small tmpfs when mounting is allowed, else a file-size limit) during ``analyze`` and
``export-elan``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from withme.cli import main
from withme.errors import WithmeError
from withme.io.files import atomic_open, refuse_overwriting_inputs
from withme.synthetic.session import make_session


def _jpeg(path: Path) -> Path:
    import cv2

    image = np.full((48, 64, 3), 128, np.uint8)
    image[10:30, 20:40] = (20, 200, 40)
    assert cv2.imwrite(str(path), image)
    return path


def _snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def test_pose_refuses_writing_its_image(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    img = _jpeg(tmp_path / "img.jpg")
    before = img.read_bytes()
    assert main(["pose", str(img), "--out", str(img)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "Traceback" not in err
    assert err.count(str(img)) >= 2  # both the output and the input named
    assert img.read_bytes() == before


def test_pose_refuses_annotating_into_its_folder(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    photos = tmp_path / "photos"
    photos.mkdir()
    _jpeg(photos / "a.jpg")
    _jpeg(photos / "b.jpg")
    before = _snapshot(photos)
    assert main(["pose", str(photos), "--out", str(tmp_path / "p.csv"),
                 "--annotate", str(photos)]) == 2
    assert "photos" in capsys.readouterr().err
    assert _snapshot(photos) == before
    assert not (tmp_path / "p.csv").exists()  # refused before any work


def test_analyze_refuses_its_session_folder_as_out(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    session, _ = make_session(tmp_path)
    before = _snapshot(session)
    for out in (session, session / "results"):
        assert main(["analyze", str(session), "--preset", "hri2016", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert str(session) in err and "input" in err
    assert _snapshot(session) == before


def test_the_same_file_under_another_name_is_refused(tmp_path: Path) -> None:
    session, _ = make_session(tmp_path)
    link = tmp_path / "link"
    link.symlink_to(session, target_is_directory=True)
    with pytest.raises(WithmeError, match="input"):
        refuse_overwriting_inputs([session], [(link, "output folder")])
    with pytest.raises(WithmeError, match="inside the input"):
        refuse_overwriting_inputs([link], [(session / "new" / "x.csv", "table")])
    (tmp_path / "sub").mkdir()
    with pytest.raises(WithmeError, match="input"):
        refuse_overwriting_inputs([tmp_path / "sub" / ".." / session.name],
                                  [(session, "output folder")])
    other = tmp_path / session.name.upper()
    if other.exists():  # a case-insensitive file system: the other case is the same folder
        with pytest.raises(WithmeError, match="input"):
            refuse_overwriting_inputs([session], [(other, "output folder")])
    # beside an input (not in it) is fine, and so is a folder holding an input file
    refuse_overwriting_inputs([session], [(tmp_path / "out", "output folder")])
    refuse_overwriting_inputs([session / "robot.log"], [(session, "output folder")])


def test_track_refuses_annotating_over_its_video(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    video = tmp_path / "v.mp4"
    video.write_bytes(b"not really a video, but an input all the same")
    before = video.read_bytes()
    assert main(["track", str(video), "--scene", "hri2016", "--out", str(tmp_path / "o"),
                 "--annotate", str(video), "--no-show"]) == 2
    assert "v.mp4" in capsys.readouterr().err
    assert video.read_bytes() == before
    out = tmp_path / "o"
    assert main(["track", str(video), "--scene", "hri2016", "--out", str(out),
                 "--annotate", str(out), "--no-show"]) == 2
    assert "--annotate" in capsys.readouterr().err


def test_attend_refuses_writing_over_its_phase_file(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    s = tmp_path / "S"
    s.mkdir()
    (s / "pose.csv").write_text("source,frame,t,face,yaw,pitch,roll,x,y,z,quality\n"
                                "v,0,0.0,0,0,0,0,0,0,1,1\n", encoding="utf-8")
    phases = s / "phases.csv"
    phases.write_text("start,end,phase\n0,1,Presentation\n", encoding="utf-8")
    before = phases.read_bytes()
    assert main(["attend", str(s / "pose.csv"), "--scene", "hri2016", "--preset", "hri2016",
                 "--phases", str(phases), "--out", str(s)]) == 2
    assert "phases.csv" in capsys.readouterr().err
    assert phases.read_bytes() == before


def test_atomic_open_keeps_the_old_file_when_the_write_fails(tmp_path: Path) -> None:
    target = tmp_path / "summary.csv"
    target.write_text("old,whole\n", encoding="utf-8")
    with pytest.raises(RuntimeError), atomic_open(target, "summary table") as f:
        f.write("new,half")
        raise RuntimeError("interrupted")
    assert target.read_text(encoding="utf-8") == "old,whole\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["summary.csv"]  # no temp left


_FULL_DISK = textwrap.dedent("""
    import resource, sys
    from withme.cli import main
    resource.setrlimit(resource.RLIMIT_FSIZE, (BYTES, BYTES))
    sys.exit(main(sys.argv[1:]))
""")


def _small_disk(tmp_path: Path) -> tuple[Path, str]:
    """A folder on a 64 kB tmpfs (mounted when allowed: root), else a plain folder where
    the command runs under a file-size limit (writes past it fail with EFBIG)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    if os.geteuid() == 0:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(disk)],
                              capture_output=True)
        if done.returncode == 0:
            return disk, "tmpfs"
    return disk, "rlimit"


def _run_on_small_disk(kind: str, args: list[str]) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    code = (_FULL_DISK.replace("BYTES", str(64 << 10)) if kind == "rlimit" else
            _FULL_DISK.replace("resource.setrlimit(resource.RLIMIT_FSIZE, (BYTES, BYTES))", ""))
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          env=env, timeout=300)


def _fill(disk: Path, leave: int) -> None:
    """Fill the file system of ``disk`` up to ``leave`` bytes free."""
    free = os.statvfs(disk).f_bavail * os.statvfs(disk).f_frsize
    if free > leave:
        (disk / "filler").write_bytes(b"\0" * (free - leave))


def test_a_full_disk_is_a_clean_error_and_leaves_no_truncated_table(tmp_path: Path) -> None:
    session, _ = make_session(tmp_path)
    disk, kind = _small_disk(tmp_path)
    try:
        out = disk / "out"
        out.mkdir()
        old = "session,person\nold,whole\n"
        (out / "summary.csv").write_text(old, encoding="utf-8")
        done = _run_on_small_disk(kind, ["analyze", str(session), "--preset", "hri2016",
                                         "--out", str(out), "--quiet"])
        assert done.returncode == 2, done.stderr
        assert done.stderr.startswith("error: ") and "Traceback" not in done.stderr
        assert str(out) in done.stderr  # the file it could not write is named
        # the summary is written last: the old one is still there, whole
        assert (out / "summary.csv").read_text(encoding="utf-8") == old
        # every table there is whole (a header and complete rows), no temporary file left
        for table in out.rglob("*.csv"):
            text = table.read_text(encoding="utf-8")
            assert text.endswith("\n"), table
        assert not [p for p in out.rglob("*") if ".tmp" in p.name]
        # export-elan on a disk with 8 kB left (the file is larger): no .eaf at all
        if kind == "tmpfs":
            for table in out.rglob("*.csv"):
                table.unlink()
            _fill(disk, leave=8 << 10)
        video = tmp_path / "v.mp4"
        video.write_bytes(b"linked, not read")
        eaf = disk / "s.eaf"
        done = _run_on_small_disk(kind, ["export-elan", str(session), "--preset", "hri2016",
                                         "--video", str(video), "--out", str(eaf)])
        assert done.returncode == 2 and "Traceback" not in done.stderr, done.stderr
        assert "s.eaf" in done.stderr and not eaf.exists()
        assert not [p for p in disk.rglob("*") if ".tmp" in p.name]
    finally:
        if kind == "tmpfs":
            subprocess.run(["umount", str(disk)], check=False)


def test_a_full_disk_under_a_frame_by_frame_log_names_the_file(tmp_path: Path) -> None:
    from withme.io.tracklogs import PersonFocusWriter

    disk, kind = _small_disk(tmp_path)
    if kind != "tmpfs":
        pytest.skip("needs a small tmpfs (root): the file-size limit acts in a subprocess")
    try:
        log = disk / "focus.csv"
        rows = [(f"{k / 10:.4f}", "person_1", "-", "Robot") for k in range(1000)]
        with pytest.raises(WithmeError, match=r"focus\.csv: cannot write the CSV file \(No "
                                              r"space left on device\)"):
            with PersonFocusWriter(log) as writer:
                for _ in range(100):  # 2.5 MB, on 64 kB
                    writer.write_rows(rows)
        assert log.read_text(encoding="utf-8").startswith("t,person,role,targets")
    finally:
        subprocess.run(["umount", str(disk)], check=False)
