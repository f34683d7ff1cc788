"""Study configurations: the preset and every validation message (the files read by
withme.io.configfile)."""

from __future__ import annotations

from pathlib import Path

import pytest

from withme.data.config import StudyConfig, load_preset
from withme.errors import WithmeError
from withme.io.configfile import read_config

GOOD = """
name = "lab"
tick = 0.2
[gaze_shift]
threshold = 0.4
rule = "any"
[sliding]
window = 20.0
step = 2.0
[tiers]
focus = "Gaze"
phases = "Task"
[labels]
other = ["elsewhere"]
unknown = ["none"]
[targets]
Robot = ["nao"]
Screen = []
[phases]
Talk = ["Robot"]
Play = ["Robot", "Screen"]
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "study.toml"
    p.write_text(text, encoding="utf-8")
    return p


def test_hri2016_preset_is_the_paper_mapping() -> None:
    cfg = load_preset("hri2016")
    assert cfg.targets == ("Robot", "Tablet", "Secondary tablet", "Facilitator", "Observer")
    assert cfg.resolve("selection") == ("Secondary tablet",)
    assert cfg.resolve("paper") == ("Secondary tablet",)
    assert cfg.resolve("other") == ()
    assert cfg.resolve("lost_track") is None
    assert cfg.phases["Writing word"] == ("Tablet", "Robot")
    assert cfg.phases["Waiting for feedback"] == ("Tablet", "Secondary tablet")
    assert cfg.phases["Introduction"] == ()
    assert (cfg.tick, cfg.gaze_shift_threshold, cfg.window, cfg.step) == (0.1, 0.5, 30.0, 1.0)
    assert (cfg.focus_tier, cfg.phase_tier) == ("Attention focus", "Robot state")


def test_read_a_full_configuration(tmp_path: Path) -> None:
    cfg = read_config(write(tmp_path, GOOD))
    assert cfg.name == "lab" and cfg.tick == 0.2 and cfg.gaze_shift_rule == "any"
    assert cfg.resolve("NAO") == ("Robot",)  # labels are matched without case
    assert cfg.resolve("elsewhere") == () and cfg.resolve("none") is None
    assert cfg.phases == {"Talk": ("Robot",), "Play": ("Robot", "Screen")}
    assert (cfg.focus_tier, cfg.window, cfg.step) == ("Gaze", 20.0, 2.0)
    with pytest.raises(KeyError):
        cfg.resolve("sofa")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ('name = "x"\nbogus = 1\n[targets]\nA = []', r"unknown keys \['bogus'\]"),
        ('name = "x"', r"\[targets\] must name at least one target"),
        ("[targets]\nA = []\n[phases]\np = ['B']", r"phase 'p' expects unknown target 'B'"),
        ("[targets]\nA = ['x']\nB = ['x']", r"label 'x' means both target 'A' and target 'B'"),
        ("tick = -1\n[targets]\nA = []", r"'tick' must be a number of seconds from 0.001 to 60"),
        ("[gaze_shift]\nrule = 'all'\n[targets]\nA = []", r"'gaze_shift.rule' must be"),
        ("[gaze_shift]\nthreshold = -2\n[targets]\nA = []", r"threshold' must be a number of sec"),
        ("[files]\nrobot_log_stamp = 'mid'\n[targets]\nA = []", r"robot_log_stamp' must be"),
        ("[targets]\nA = [1, 2]", r"targets.'A' must be a list of strings"),
        ("targets = 3", r"\[targets\] must be a table"),
        # found by the fuzz suite (seed 15924884): OSError and RecursionError in analyze
        (f"[files]\nrobot_log = '{'a' * 300}.csv'\n[targets]\nA = []",
         r"'files.robot_log' = 'a{60}'\.\.\. \(304 characters\): has a name of 304 bytes"),
        (f"[files]\nelan = '{'d/' * 40}x.eaf'\n[targets]\nA = []",
         r"'files.elan' = .*: has 41 folder levels; at most 16"),
    ],
)
def test_invalid_configuration_messages(tmp_path: Path, text: str, message: str) -> None:
    path = write(tmp_path, text)
    with pytest.raises(WithmeError, match=message) as info:
        read_config(path)
    assert str(path) in str(info.value)


def test_every_problem_is_reported_at_once(tmp_path: Path) -> None:
    path = write(tmp_path, "tick = 0\n[sliding]\nwindow = -1\n[targets]\nA = []")
    with pytest.raises(WithmeError, match="2 problems") as info:
        read_config(path)
    assert "'tick'" in str(info.value) and "'sliding.window'" in str(info.value)


def test_unknown_preset() -> None:
    with pytest.raises(WithmeError, match="Unknown preset 'hri2017'; built-in presets: hri2016"):
        load_preset("hri2017")


def test_constructor_validates_too() -> None:
    with pytest.raises(WithmeError, match="labels given for unknown target 'Z'"):
        StudyConfig(name="x", targets=("A",), aliases={"Z": ("z",)})
