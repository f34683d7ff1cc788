"""``withme scene fit``: each person's target offsets fitted to poses, with and without a
coding, on generated people whose focus is known (withme.synthetic.gaze)."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from withme.attention.models import AttentionSettings
from withme.cli import main
from withme.errors import WithmeError
from withme.fitting.fit import (
    fit_supervised,
    fit_unsupervised,
    focus_codes,
    person_samples,
)
from withme.geometry.transforms import R_OPTICAL_FROM_BODY, aflw_angles
from withme.io.scenefile import read_scene
from withme.synthetic.gaze import (
    GeneratedRecording,
    PopulationRanges,
    coded_first_third,
    generate_recording,
    recording_config,
    recording_scene,
    recording_table,
    truth_codes,
)

LOW_SHARE = PopulationRanges(share_pan=(0.35, 0.5), unfocused=0.15, with_object=0.0)


def write_inputs(folder: Path, rec: GeneratedRecording, coded: int | None = None
                 ) -> dict[str, Path]:
    """The recording as a pose table, a scene file, a configuration and (``coded``: of the
    first ``coded`` frames of person_1) a frame,t,person,vfoa coding."""
    poses = folder / "pose.csv"
    with poses.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(("source", "frame", "t", "face", "yaw", "pitch", "roll", "x", "y", "z",
                    "quality"))
        for k, t in enumerate(rec.times.tolist()):
            for i, p in enumerate(rec.people, start=1):
                yaw, pitch, roll = aflw_angles(p.rotations[k])
                x, y, z = p.positions[k].tolist()
                w.writerow(("gen", k, f"{t:.4f}", i, f"{yaw:.4f}", f"{pitch:.4f}",
                            f"{roll:.4f}", f"{x:.5f}", f"{y:.5f}", f"{z:.5f}", "1.000"))
    lines = ['name = "generated"', "[camera]", "position = [0.0, 0.0, 0.0]"]
    for name, (pos, radius) in rec.targets.items():
        body = R_OPTICAL_FROM_BODY.T @ pos
        lines += [f"[targets.{name}]", f"position = [{body[0]:.6f}, {body[1]:.6f}, "
                  f"{body[2]:.6f}]", f"radius = {radius}"]
    scene = folder / "scene.toml"
    scene.write_text("\n".join(lines) + "\n", encoding="utf-8")
    config = folder / "study.toml"
    config.write_text('name = "generated"\n[labels]\nother = ["unfocused"]\n[targets]\n'
                      'Robot = ["robot"]\nTablet = ["tablet"]\n'
                      '"Other person" = ["other person", "person_*"]\n', encoding="utf-8")
    out = {"poses": poses, "scene": scene, "config": config}
    if coded is not None:
        coding = folder / "coding.csv"
        person = rec.people[0]
        label = {None: "unfocused", "Robot": "robot", "Tablet": "tablet"}
        with coding.open("w", newline="", encoding="utf-8") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(("frame", "t", "person", "vfoa"))
            for k in range(coded):
                focus = person.focus[k]
                w.writerow((k, f"{rec.times[k]:.4f}", 1,
                            label.get(focus, "other person")))
        out["coding"] = coding
    return out


def samples_of(rec: GeneratedRecording):  # type: ignore[no-untyped-def]
    return person_samples(recording_table(rec), recording_scene(rec), recording_config())


def test_the_unsupervised_fit_finds_the_offsets_a_coding_gives() -> None:
    rec = generate_recording(31, duration=60.0, ranges=LOW_SHARE)
    samples = samples_of(rec)
    for person in rec.people:
        s = samples[person.name]
        truth = truth_codes(rec, person).astype(np.float64)
        coded = fit_supervised(s, truth, None, "", min_frames=1)
        free = fit_unsupervised(s)
        assert free.iterations > 1
        for name, (pan, tilt) in coded.gaze.offsets.items():
            if coded.frames[name] < 100:
                continue
            assert free.gaze.offsets[name][0] == pytest.approx(pan, abs=6.0), name
            assert free.gaze.offsets[name][1] == pytest.approx(tilt, abs=6.0), name


def test_a_fit_on_the_first_third_lifts_the_other_two_thirds() -> None:
    """On generated people of the whole population (the benchmark's), fit on the first
    third with the generated focus as the coding: the rest agrees better on average (single
    people may lose a little, as the coded person of vfoa_idiap does)."""
    gains = []
    for seed in (41, 42, 43, 44):
        rec = generate_recording(seed, duration=60.0)
        samples = samples_of(rec)
        for person in rec.people:
            s = samples[person.name]
            truth, train, third = coded_first_third(rec, person)
            fit = fit_supervised(s, train, None, "", min_frames=1)
            before = focus_codes(s, None, AttentionSettings())
            after = focus_codes(s, fit.gaze, AttentionSettings())
            rest = slice(third, None)
            gains.append(np.mean(after[rest] == truth[rest]) - np.mean(before[rest] == truth[rest]))
    assert np.mean(gains) > 0.03, gains


def test_a_fit_that_does_not_converge_is_an_error() -> None:
    rec = generate_recording(31, duration=20.0, ranges=LOW_SHARE)
    s = samples_of(rec)["person_1"]
    with pytest.raises(WithmeError, match="did not converge in 1 iteration"):
        fit_unsupervised(s, where="p.csv: ", max_iterations=1)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    rec = generate_recording(51, duration=45.0, ranges=LOW_SHARE)
    return write_inputs(tmp_path_factory.mktemp("fit"), rec, coded=330)


def run(*argv: str | Path) -> int:
    return main([str(a) for a in argv])


def test_scene_fit_writes_a_scene_that_attend_uses_as_it_is(
        inputs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fitted = tmp_path / "fitted.toml"
    assert run("scene", "fit", inputs["poses"], "--scene", inputs["scene"], "--config",
               inputs["config"], "--coding", inputs["coding"], "--fit-until", "5",
               "--out", fitted) == 0
    report = capsys.readouterr().out
    assert "person_1, tolerance" in report and "held out: " in report
    before, after = (float(x) for x in
                     report.split("held out: ")[1].split("agreement ")[1].split(" (")[0]
                     .split(" -> "))
    assert after > before  # on frames the fit did not see
    scene = read_scene(fitted)
    gaze = scene.fitted_gaze["person_1"]
    assert gaze.tolerance is not None and "person_2" in gaze.offsets
    text = fitted.read_text(encoding="utf-8")
    assert "sha256 = " in text and 'method = "coding"' in text and "fit_until = 5.0" in text
    # attend with the fitted scene differs from attend with the scene as written
    outs = []
    for scene_path in (inputs["scene"], fitted):
        out = tmp_path / scene_path.stem
        assert run("attend", inputs["poses"], "--scene", scene_path, "--config",
                   inputs["config"], "--out", out, "--quiet") == 0
        outs.append((out / "focus.csv").read_text(encoding="utf-8"))
    assert outs[0] != outs[1]
    # a refit of the fitted file replaces its fit instead of stacking a second one
    refit = tmp_path / "refit.toml"
    assert run("scene", "fit", inputs["poses"], "--scene", fitted, "--config",
               inputs["config"], "--out", refit) == 0
    text = refit.read_text(encoding="utf-8")
    assert text.count("[fit]") == 1 and 'method = "unsupervised"' in text
    assert "tolerance = " not in text  # the unsupervised fit has none


def test_scene_fit_without_coding_on_the_command_line(inputs: dict[str, Path],
                                                      tmp_path: Path) -> None:
    fitted = tmp_path / "free.toml"
    done = subprocess.run([sys.executable, "-m", "withme", "scene", "fit", str(inputs["poses"]),
                           "--scene", str(inputs["scene"]), "--config", str(inputs["config"]),
                           "--out", str(fitted)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    assert "EM iterations" in done.stdout
    assert set(read_scene(fitted).fitted_gaze) == {"person_1", "person_2"}


def coding_with(tmp_path: Path, rows: list[tuple[object, ...]]) -> Path:
    path = tmp_path / "bad_coding.csv"
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(("frame", "t", "person", "vfoa"))
        w.writerows(rows)
    return path


@pytest.mark.parametrize("rows, message", [
    ([(k, f"{1000 + k * 0.05:.4f}", 1, "robot") for k in range(50)],
     "no coded frame meets a head pose"),
    ([(k, f"{k / 22:.4f}", 1, "dragon") for k in range(50)], "unknown label 'dragon'"),
    ([(k, f"{k / 22:.4f}", 1, "tablet") for k in range(50)],
     "the scene has no target that stands for it"),
    ([(k, f"{k / 22:.4f}", 1, "robot") for k in range(5)]
     + [(k, f"{k / 22:.4f}", 1, "other person") for k in range(5, 60)],
     "too few coded frames for Robot (5)"),
    ([(k, f"{k / 22:.4f}", 7, "robot") for k in range(50)], "person '7' has no head poses"),
])
def test_bad_codings_are_refused_and_nothing_is_written(
        inputs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str],
        rows: list[tuple[object, ...]], message: str) -> None:
    fitted = tmp_path / "fitted.toml"
    code = run("scene", "fit", inputs["poses"], "--scene", inputs["scene"], "--config",
               inputs["config"], "--coding", coding_with(tmp_path, rows), "--out", fitted)
    err = capsys.readouterr().err
    assert code == 2 and message in err and "bad_coding.csv" in err, err
    assert not fitted.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["bad_coding.csv"]  # nothing else left


def test_the_fitted_file_never_overwrites_an_input_or_an_earlier_fit(
        inputs: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = inputs["scene"].read_bytes()
    assert run("scene", "fit", inputs["poses"], "--scene", inputs["scene"], "--config",
               inputs["config"], "--out", inputs["scene"], "--force") == 2
    assert "scene.toml" in capsys.readouterr().err
    assert inputs["scene"].read_bytes() == before
    fitted = tmp_path / "fitted.toml"
    fitted.write_text("# mine\n", encoding="utf-8")
    assert run("scene", "fit", inputs["poses"], "--scene", inputs["scene"], "--config",
               inputs["config"], "--out", fitted) == 2
    assert "give --force" in capsys.readouterr().err
    assert fitted.read_text(encoding="utf-8") == "# mine\n"


def test_a_scene_file_with_a_bad_fitted_table_names_it(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text('[camera]\n[targets.Robot]\nposition = [1, 0, 0]\nradius = 0.1\n'
                    '[attention.people.person_1]\ntolerance = 15\n'
                    '[attention.people.person_1.targets.Robot]\noffset = [90, 0]\n',
                    encoding="utf-8")
    with pytest.raises(WithmeError, match=r"attention.people.person_1.*within 45"):
        read_scene(path)


def runs_of(labels: list[str], times: np.ndarray) -> list[tuple[float, float, str]]:
    """Consecutive equal labels as (start, end, label) intervals (end: the next frame)."""
    out: list[tuple[float, float, str]] = []
    start = 0
    for k in range(1, len(labels) + 1):
        if k == len(labels) or labels[k] != labels[start]:
            end = float(times[k]) if k < len(times) else float(times[-1]) + 0.05
            out.append((float(times[start]), end, labels[start]))
            start = k
    return out


def test_the_four_coding_formats_give_the_same_fit(inputs: dict[str, Path],
                                                   tmp_path: Path) -> None:
    """ELAN, BORIS, a frame coding and a focus table of the same coded frames."""
    from withme.io.elan import write_elan

    rows = list(csv.reader(inputs["coding"].open(encoding="utf-8")))[1:]
    times = np.array([float(r[1]) for r in rows])
    labels = [r[3] for r in rows]
    runs = runs_of(labels, times)
    eaf = write_elan(tmp_path / "coding.eaf", {"Attention focus": runs})
    boris = tmp_path / "boris.csv"
    with boris.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(("Time", "Subject", "Behavior", "Status"))
        for a, b, lab in runs:
            w.writerow((f"{a:.4f}", "person_1", lab, "START"))
            w.writerow((f"{b:.4f}", "person_1", lab, "STOP"))
    focus = tmp_path / "focus_coding.csv"
    name = {"robot": "Robot", "tablet": "Tablet", "other person": "person_2", "unfocused": ""}
    with focus.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(("t", "person", "targets"))
        for r in rows:
            w.writerow((r[1], "person_1", name[r[3]]))
    texts = []
    for coding, extra in ((inputs["coding"], []), (eaf, ["--person", "person_1"]),
                          (boris, []), (focus, [])):
        out = tmp_path / f"fit_{coding.name}.toml"
        assert run("scene", "fit", inputs["poses"], "--scene", inputs["scene"], "--config",
                   inputs["config"], "--coding", coding, *extra, "--out", out) == 0
        fitted = read_scene(out).fitted_gaze["person_1"]
        texts.append((fitted.tolerance, {k: np.round(v, 1).tolist()
                                         for k, v in fitted.offsets.items()}))
    assert texts[2] == texts[0] and texts[3] == texts[0], texts
    # ELAN keeps whole milliseconds: a frame at an interval's edge may change sides
    assert texts[1][0] == texts[0][0]
    for name, (pan, tilt) in texts[0][1].items():
        assert texts[1][1][name] == pytest.approx([pan, tilt], abs=0.5)
