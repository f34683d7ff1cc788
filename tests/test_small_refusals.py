"""The smaller cases of the fuzz report: each a clean error or a warning, never a traceback,
a 132 GiB allocation or a 100 kB message."""

from __future__ import annotations

from pathlib import Path

import pytest

from withme.cli import main
from withme.errors import WithmeError
from withme.io.phasestream import parse_phase_line
from withme.synthetic.session import make_session

POSE_HEADER = "source,frame,t,face,yaw,pitch,roll,x,y,z,quality\n"


def test_attend_with_unix_epoch_times_is_refused_before_allocating(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    poses = tmp_path / "epoch.csv"
    poses.write_text(POSE_HEADER + "v,0,1700000000.0,0,0,0,0,0,0,1,1\n"
                     "v,1,1700000000.1,0,0,0,0,0,0,1,1\n", encoding="utf-8")
    assert main(["attend", str(poses), "--scene", "hri2016", "--preset", "hri2016", "--out",
                 str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "epoch.csv:2: time 1.7e+09 s is more than 604800 s (a week) from 0" in err


def test_a_tolerance_for_no_target_warns(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    poses = tmp_path / "p.csv"
    poses.write_text(POSE_HEADER + "v,0,0.0,0,0,0,0,0,0,1,1\nv,1,0.1,0,0,0,0,0,0,1,1\n",
                     encoding="utf-8")
    with pytest.warns(UserWarning, match="--tolerance 'Robto': no target or label"):
        assert main(["attend", str(poses), "--scene", "hri2016", "--out", str(tmp_path / "o"),
                     "--tolerance", "Robto=5", "--quiet"]) == 0


def test_a_bad_byte_of_a_robot_log_is_named_with_its_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder, _ = make_session(tmp_path)
    log = folder / "capturedFoA.csv"
    lines = log.read_bytes().split(b"\n")
    lines[40] = b"40:rob\xffot"
    log.write_bytes(b"\n".join(lines))
    assert main(["analyze", str(folder), "--preset", "hri2016", "--out", str(tmp_path / "o"),
                 "--quiet"]) == 2
    assert "capturedFoA.csv:41: not UTF-8 text (byte 0xff at column 7)" in \
        capsys.readouterr().err


@pytest.mark.parametrize("line", ['{"phase": "' + "x" * 100_000,
                                  '{"phase": 1, "pad": "' + "y" * 100_000 + '"}',
                                  "stage " + "z" * 100_000])
def test_a_huge_live_phase_line_is_cut_in_the_message(line: str) -> None:
    with pytest.raises(WithmeError) as caught:
        parse_phase_line(line)
    assert len(str(caught.value)) < 400  # the line is cut, or not echoed at all
