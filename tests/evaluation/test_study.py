"""Whole sessions: the generated session with known answers, and the HRI 2016 results."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import shared_path
from withme.data.config import load_preset
from withme.errors import WithmeWarning
from withme.evaluation.study import analyze_session, summarize
from withme.io.session import load_session
from withme.synthetic.session import KnownAnswer, make_session

#: Table I and III of the paper (EXPECTED.md): agreement %, kappa, W coding %, W robot %.
PUBLISHED = {
    "subject_1": (58.9, 0.48, 79.4, 52.6),
    "subject_2": (67.1, 0.56, 81.6, 55.3),
    "subject_3": (79.2, 0.68, 90.5, 74.3),
    "subject_4": (48.3, 0.26, 87.9, 52.9),
}


def test_generated_session_gives_the_known_answer(tmp_path: Path) -> None:
    folder, known = make_session(tmp_path)
    cfg = load_preset("hri2016")
    result = analyze_session(load_session(folder, cfg), cfg)
    assert 100 * result.withmeness_truth == pytest.approx(known.withmeness_truth_pct)
    assert 100 * result.withmeness_robot == pytest.approx(known.withmeness_robot_pct)
    assert 100 * result.withmeness_robot_no_other == pytest.approx(
        known.withmeness_robot_no_other_pct
    )
    assert 100 * result.agreement == pytest.approx(known.agreement_pct)
    assert known == KnownAnswer()
    assert 0.8 < result.kappa < 1.0
    # 620 s session, 30 s windows every 1 s
    assert len(result.sliding_robot) == 620 - 30 + 1
    assert result.sliding_r.df == len(result.sliding_robot) - 2


def test_shared_sessions_reproduce_the_published_figures() -> None:
    root = shared_path("hri2016")
    cfg = load_preset("hri2016")
    results = []
    for name, (agree, kappa, w_truth, w_robot) in PUBLISHED.items():
        r = analyze_session(load_session(root / name, cfg), cfg)
        results.append(r)
        assert 100 * r.agreement == pytest.approx(agree, abs=1.0), name
        assert r.kappa == pytest.approx(kappa, abs=0.02), name
        assert 100 * r.withmeness_truth == pytest.approx(w_truth, abs=0.2), name
        assert 100 * r.withmeness_robot == pytest.approx(w_robot, abs=0.2), name
    # subject 2, 30 s sliding window, 1 s step: r(973) = 0.58, p < .001
    s2 = results[1].sliding_r
    assert s2.df == 973 and s2.r == pytest.approx(0.58, abs=0.01) and s2.p < 0.001
    summary = summarize(results)
    assert summary.truth_vs_robot.df == 2
    assert not math.isnan(summary.mean["withmeness_robot_no_other_pct"])


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "withme", *args], capture_output=True, text=True, check=False
    )


def test_bad_input_exits_non_zero_with_a_message_and_no_traceback(tmp_path: Path) -> None:
    folder, _ = make_session(tmp_path / "in")
    log = folder / "capturedFoA.csv"
    lines = log.read_text().splitlines()
    lines[41] = "41;robot"
    log.write_text("\n".join(lines) + "\n")
    proc = run_cli("analyze", str(folder), "--preset", "hri2016", "--out", str(tmp_path / "o"))
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    assert f"error: Malformed robot focus log {log}" in proc.stderr
    assert f"{log}:42: expected 'TICK:LABEL'" in proc.stderr


def test_unknown_labels_warn_or_fail_with_strict(tmp_path: Path) -> None:
    folder, _ = make_session(tmp_path / "in")
    log = folder / "capturedFoA.csv"
    log.write_text(log.read_text().replace(":observer", ":sofa"))
    args = ("analyze", str(folder), "--preset", "hri2016", "--out", str(tmp_path / "o"))
    proc = run_cli(*args, "--no-report", "--quiet")
    assert proc.returncode == 0
    assert "warning:" in proc.stderr and "'sofa' x450" in proc.stderr
    strict = run_cli(*args, "--no-report", "--quiet", "--strict")
    assert strict.returncode == 2 and "error:" in strict.stderr and "'sofa' x450" in strict.stderr


def test_session_errors(tmp_path: Path) -> None:
    cfg = load_preset("hri2016")
    from withme.errors import WithmeError

    with pytest.raises(WithmeError, match="Session folder not found"):
        load_session(tmp_path / "nope", cfg)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(WithmeError, match="no robot focus log"):
        load_session(empty, cfg)
    (empty / "capturedFoA.csv").write_text("0:robot\n")
    with pytest.warns(WithmeWarning, match="no phases .* with-me-ness is undefined"):
        result = analyze_session(load_session(empty, cfg), cfg)
    assert math.isnan(result.withmeness_robot) and result.tracking == 1.0
    folder, _ = make_session(tmp_path / "in")
    (folder / "second.eaf").write_text((folder / "demo_session.eaf").read_text())
    with pytest.raises(WithmeError, match="several files match ELAN coding pattern"):
        load_session(folder, cfg)


def test_logs_that_do_not_overlap_in_time(tmp_path: Path) -> None:
    from withme.errors import WithmeError
    from withme.io.elan import write_elan

    folder = tmp_path / "late"
    folder.mkdir()
    (folder / "capturedFoA.csv").write_text("".join(f"{i}:robot\n" for i in range(100)))
    write_elan(
        folder / "late.eaf",
        {"Attention focus": [(50.0, 60.0, "robot")], "Robot state": [(50.0, 60.0, "Bye")]},
    )
    with pytest.raises(WithmeError, match=r"starts at 50.0 s, after the end of the robot log"):
        load_session(folder, load_preset("hri2016"))
