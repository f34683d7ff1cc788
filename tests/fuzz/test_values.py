"""Fuzzing that checks values, not only "a result or a clean error".

Random sessions (coding, robot log, phases of random lengths and labels) are written in
every format withme reads, and the answers must agree:

* ELAN with its phase tier, ELAN + ``phases.csv``, a BORIS export + ``phases.csv``: the same
  agreement, kappa and with-me-ness, to the last digit;
* encoding-only changes (CRLF line ends, a byte-order mark, BORIS columns in another order)
  leave every number identical;
* ``agree`` of the ELAN coding against the BORIS export of the same coding: 100 %;
* ``export-elan`` of a session, read back as its coding: 100 % agreement with the robot,
  and the robot's with-me-ness of the source session;
* every number in its range (percentages in [0, 100], kappa in [-1, 1]).

Also: ``evaluate-focus`` on random tables (encoding invariance; a frame coded twice is an
error, never counted twice), random camera matrices (accepted exactly when K is one withme
can use), random manifests (accepted names are safe, unique, not ``mean``/``sd``).
Counts scale with ``WITHME_FUZZ_SCALE`` (``make fuzz``: 20 times).
"""

from __future__ import annotations

import dataclasses
import math
import random
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from fuzz.engine import TALLY, Tally, assert_no_findings, count, rng_for, run_one
from withme.data.config import StudyConfig, load_preset
from withme.errors import WithmeError
from withme.evaluation.study import analyze_session
from withme.io.elan import write_elan
from withme.io.phases import write_phases_csv
from withme.io.session import load_session

pytestmark = pytest.mark.filterwarnings("ignore::withme.errors.WithmeWarning")

LABELS = ("robot", "tablet", "selection", "facilitator", "observer", "other", "lost_track")
PHASES = ("Presentation", "Writing word", "Waiting for feedback", "Story telling", "Break")
FOCUS, PHASE_TIER = "Attention focus", "Robot state"
Intervals = list[tuple[float, float, str]]


def _config() -> StudyConfig:
    # the robot log of these sessions is stamped at the start of its tick
    return dataclasses.replace(load_preset("hri2016"), robot_log_stamp="start",
                               before_first_line="unknown")


def _rounds(name: str, n: int, body: Callable[[int, random.Random], str]) -> None:
    """``n`` (scaled) runs of ``body(k, rng)``, tallied under ``name``; no finding allowed."""
    tally = TALLY.setdefault(name, Tally())
    rng = rng_for(name)
    for k in range(count(n)):
        run_one(tally, f"{name} #{k}", lambda k=k: body(k, rng))
    assert_no_findings(tally)


def _segments(rng: random.Random, end_ms: int, shortest: int, longest: int,
              labels: tuple[str, ...]) -> Intervals:
    """Consecutive intervals covering [0, end] (whole ms), random lengths and labels."""
    out: Intervals = []
    at = 0
    while at < end_ms:
        step = min(rng.randrange(shortest, longest), end_ms - at)
        out.append((at / 1000, (at + step) / 1000, rng.choice(labels)))
        at += step
    return out


def _label_at(intervals: Intervals, t: float) -> str:
    for a, b, label in intervals:
        if a <= t < b:
            return label
    return intervals[-1][2]


def random_session(rng: random.Random) -> tuple[Intervals, Intervals, str]:
    """A coding, phases and a robot log (``TICK:LABEL``) of one random session."""
    ticks = rng.randrange(300, 2400)  # 30 s to 4 min
    end_ms = ticks * 100
    coding = _segments(rng, end_ms, 300, 15_000, LABELS)
    phases = _segments(rng, end_ms, 10_000, 60_000, PHASES)
    lines = []
    for i in range(ticks):
        if rng.random() < 0.03:
            continue  # a missing line: other
        truth = _label_at(coding, i / 10)
        lines.append(f"{i}:{truth if rng.random() < 0.8 else rng.choice(LABELS)}\n")
    return coding, phases, "".join(lines)


def _boris(coding: Intervals, order: list[int], crlf: bool = False, bom: bool = False) -> bytes:
    head = ["Time", "Subject", "Behavior", "Status"]
    rows = [head]
    for a, b, label in coding:
        rows.append([f"{a:.3f}", "Child", label, "START"])
        rows.append([f"{b:.3f}", "Child", label, "STOP"])
    text = ("\r\n" if crlf else "\n").join(",".join(r[k] for k in order) for r in rows) + "\n"
    return (b"\xef\xbb\xbf" if bom else b"") + text.encode("utf-8")


def _encoded(text: str, crlf: bool, bom: bool) -> bytes:
    data = text.replace("\n", "\r\n") if crlf else text
    return (b"\xef\xbb\xbf" if bom else b"") + data.encode("utf-8")


def _numbers(folder: Path, config: StudyConfig) -> tuple[float, ...]:
    r = analyze_session(load_session(folder, config), config, resamples=0)
    return (r.agreement, r.kappa, r.withmeness_truth, r.withmeness_robot,
            r.withmeness_robot_no_other, r.tracking)


def _same(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    return all((math.isnan(x) and math.isnan(y)) or x == y for x, y in zip(a, b, strict=True))


def _write_variants(root: Path, rng: random.Random, coding: Intervals, phases: Intervals,
                    log: str) -> dict[str, Path]:
    """The session in each format; names -> folders."""
    folders = {}
    for name in ("elan", "elan+csv", "boris", "boris-encoded"):
        folder = root / name
        folder.mkdir(parents=True)
        folders[name] = folder
    crlf, bom = rng.random() < 0.5, rng.random() < 0.5
    if not (crlf or bom):
        crlf = True
    order = [0, 1, 2, 3]
    rng.shuffle(order)
    write_elan(folders["elan"] / "s.eaf", {FOCUS: coding, PHASE_TIER: phases})
    write_elan(folders["elan+csv"] / "s.eaf", {FOCUS: coding})
    (folders["boris"] / "s.boris.csv").write_bytes(_boris(coding, [0, 1, 2, 3]))
    (folders["boris-encoded"] / "s.boris.csv").write_bytes(_boris(coding, order, crlf, bom))
    for name, folder in folders.items():
        encoded = name == "boris-encoded"
        (folder / "capturedFoA.csv").write_bytes(_encoded(log, crlf and encoded,
                                                          bom and encoded))
        if name != "elan":
            write_phases_csv(folder / "phases.csv", phases)
            if encoded:
                text = (folder / "phases.csv").read_text(encoding="utf-8")
                (folder / "phases.csv").write_bytes(_encoded(text, crlf, bom))
    return folders


def _check_ranges(numbers: tuple[float, ...]) -> None:
    agreement, kappa, *percent = numbers
    for v in (agreement, *percent):
        assert math.isnan(v) or 0.0 <= v <= 1.0, numbers
    assert math.isnan(kappa) or -1.0 - 1e-12 <= kappa <= 1.0 + 1e-12, numbers


def _formats_agree(root: Path, rng: random.Random) -> str:
    coding, phases, log = random_session(rng)
    folders = _write_variants(root, rng, coding, phases, log)
    config = _config()
    try:
        base = _numbers(folders["elan"], config)
    except WithmeError:
        # the ELAN session refused (e.g. too little coded): every other format must be too
        for folder in folders.values():
            with pytest.raises(WithmeError):
                _numbers(folder, config)
        return "error"
    _check_ranges(base)
    for name, folder in folders.items():
        got = _numbers(folder, config)
        assert _same(got, base), f"{name}: {got} != elan {base}"
    return "ok"


def test_formats_and_encodings_give_the_same_numbers(tmp_path: Path) -> None:
    _rounds("values formats", 3, lambda k, rng: _formats_agree(tmp_path / f"s{k}", rng))


def _agree_and_export(root: Path, rng: random.Random) -> str:
    from withme.pipeline.agree import agree
    from withme.pipeline.export_elan import export_elan

    coding, phases, log = random_session(rng)
    folders = _write_variants(root, rng, coding, phases, log)
    config = _config()
    rows, _ = agree(folders["elan"] / "s.eaf", folders["boris-encoded"] / "s.boris.csv",
                    config, root / "agree")
    overall = rows[0]
    assert overall.ticks > 0 and overall.agreement == 1.0, overall
    # export-elan, read back as the session's coding: the robot agrees with itself
    video = root / "v.mp4"
    video.write_bytes(b"linked, not read")
    back = root / "back"
    back.mkdir()
    shutil.copy(folders["elan"] / "capturedFoA.csv", back / "capturedFoA.csv")
    export_elan(folders["elan"], config, video, back / "robot.eaf")
    source = analyze_session(load_session(folders["elan"], config), config, resamples=0)
    again = analyze_session(load_session(back, config), config, resamples=0)
    if again.coding is not None and not math.isnan(again.agreement):
        assert again.agreement == 1.0, again.agreement
    assert _same((again.withmeness_robot,), (source.withmeness_robot,)), (
        again.withmeness_robot, source.withmeness_robot)
    return "ok"


def test_agree_and_export_elan_round_trip(tmp_path: Path) -> None:
    _rounds("values agree/export", 2, lambda k, rng: _agree_and_export(tmp_path / f"s{k}", rng))


def _evaluate_focus(root: Path, rng: random.Random) -> str:
    from withme.pipeline.evaluate_focus import evaluate

    root.mkdir(parents=True)
    config = _config()
    n = rng.randrange(5, 400)
    names = ("Robot", "Tablet", "")
    labels = {"Robot": "robot", "Tablet": "tablet", "": "other"}
    est = [rng.choice(names) for _ in range(n)]
    ref = [e if rng.random() < 0.7 else rng.choice(names) for e in est]
    times = [round(i / 15, 4) for i in range(n)]
    focus = "t,person,targets,probabilities\n" + "".join(
        f"{t:.4f},p1,{e}," + "\n" for t, e in zip(times, est, strict=True))
    coding = "frame,t,person,vfoa\n" + "".join(
        f"{i},{t:.4f},p1,{labels[r]}\n" for i, (t, r) in enumerate(zip(times, ref, strict=True)))
    (root / "focus.csv").write_text(focus, encoding="utf-8")
    (root / "coding.csv").write_text(coding, encoding="utf-8")
    base = evaluate(root / "focus.csv", root / "coding.csv", config, 0.001)
    agree = sum(a == b for a, b in zip(est, ref, strict=True)) / n
    assert base[0].compared == n and base[0].agreement == pytest.approx(agree), base
    (root / "focus.csv").write_bytes(_encoded(focus, True, True))
    (root / "coding.csv").write_bytes(_encoded(coding, True, True))
    again = evaluate(root / "focus.csv", root / "coding.csv", config, 0.001)
    assert again[0].compared == base[0].compared and again[0].agreement == base[0].agreement
    twice = coding + coding.split("\n", 2)[1] + "\n"  # frame 0 coded again
    (root / "coding.csv").write_text(twice, encoding="utf-8")
    with pytest.raises(WithmeError, match="coded again"):
        evaluate(root / "focus.csv", root / "coding.csv", config, 0.001)
    return "ok"


def test_evaluate_focus_values(tmp_path: Path) -> None:
    _rounds("values evaluate-focus", 5, lambda k, rng: _evaluate_focus(tmp_path / f"e{k}", rng))


def _usable(k: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(k)) and k[1, 0] == 0 and k[2, 0] == 0 and k[2, 1] == 0
                and k[2, 2] == 1 and abs(k[0, 1]) <= 1e-9 * abs(k[0, 0])
                and 1.0 <= k[0, 0] <= 1e6 and 1.0 <= k[1, 1] <= 1e6
                and np.isfinite(k[0, 2]) and np.isfinite(k[1, 2]))


def _camera(root: Path, rng: random.Random, k: int) -> str:
    pytest.importorskip("cv2")
    from withme.io.camerafile import read_camera_info

    root.mkdir(parents=True, exist_ok=True)
    good = rng.uniform(100, 2000)
    f = good if rng.random() < 0.8 else rng.choice([1e-300, 0.5, 2e6, -300.0])
    K = np.array([[f, 0, rng.uniform(0, 1280)], [0, f * rng.choice([1, 1, 1.01]),
                  rng.uniform(0, 720)], [0, 0, 1.0]])
    change = rng.choice(["none", "none", "none", "none", "transpose", "skew", "k22", "lower"])
    if change == "transpose":
        K = K.T
    elif change == "skew":
        K[0, 1] = rng.uniform(0.5, 5)
    elif change == "k22":
        K[2, 2] = rng.choice([0.0, 2.0, -1.0])
    elif change == "lower":
        K[1, 0] = rng.uniform(1, 10)
    model = rng.choice(["plumb_bob", "plumb_bob", "rational_polynomial", "equidistant", None])
    extra = f"distortion_model: {model}\n" if model else ""
    ncoef = 8 if model == "rational_polynomial" else 5
    path = root / f"cam{k}.yaml"
    data = ", ".join(repr(float(v)) for v in K.reshape(-1))
    coefs = ", ".join("0.0" for _ in range(ncoef))
    path.write_text(f"image_width: 1280\nimage_height: 720\ncamera_matrix:\n  rows: 3\n  cols: 3"
                    f"\n  data: [{data}]\n{extra}distortion_coefficients:\n  rows: 1\n"
                    f"  cols: {ncoef}\n  data: [{coefs}]\n", encoding="utf-8")
    should = _usable(K) and model != "equidistant"
    try:
        cam = read_camera_info(path)
    except WithmeError:
        assert not should, f"refused a usable camera matrix {K.tolist()} ({model})"
        return "error"
    assert should, f"accepted {K.tolist()} ({model})"
    assert (cam.fx, cam.fy, cam.cx, cam.cy) == (K[0, 0], K[1, 1], K[0, 2], K[1, 2])
    return "ok"


def test_camera_files_accepted_exactly_when_usable(tmp_path: Path) -> None:
    _rounds("values camera files", 40, lambda k, rng: _camera(tmp_path, rng, k))


NAMES = ["s 1", "s_1", "S_1", "mean", "MEAN", "sd", "a" * 161, "é" * 81, "ok", "p.1",
         "x/y", "..", "", "study", "s\t1", "Sd2"]


def _manifest(root: Path, rng: random.Random, k: int) -> str:
    from withme.io.manifest import MAX_NAME_BYTES, RESERVED_NAMES, read_manifest
    from withme.report.html import figure_stem

    root.mkdir(parents=True, exist_ok=True)
    (root / "v.mp4").write_bytes(b"x")
    names = [rng.choice(NAMES) for _ in range(rng.randrange(1, 5))]
    path = root / f"m{k}.csv"
    path.write_text("session,video,scene\n" + "".join(f'"{n}",v.mp4,hri2016\n' for n in names),
                    encoding="utf-8")
    try:
        man = read_manifest(path)
    except WithmeError:
        return "error"
    got = [s.name for s in man.sessions]
    assert len({n.casefold() for n in got}) == len(got), got
    for n in got:
        assert n.casefold() not in RESERVED_NAMES and len(n.encode()) <= MAX_NAME_BYTES, n
    used: set[str] = set()
    stems = [figure_stem(n, used) for n in got]
    assert len({s.casefold() for s in stems}) == len(stems), stems
    return "ok"


def test_manifest_names_are_safe_and_unique(tmp_path: Path) -> None:
    _rounds("values manifests", 30, lambda k, rng: _manifest(tmp_path, rng, k))
