"""Reading a study configuration from disk: a TOML path, a preset's name, or the object."""

from __future__ import annotations

from pathlib import Path

import pytest

from withme.data.config import StudyConfig, load_preset
from withme.errors import WithmeError
from withme.io.configfile import check_config, read_config


def test_read_a_file_a_preset_or_the_object(tmp_path: Path) -> None:
    path = tmp_path / "study.toml"
    path.write_text('name = "lab"\ntick = 0.2\n[targets]\nRobot = ["nao"]\n', encoding="utf-8")
    cfg = read_config(path)
    assert (cfg.name, cfg.tick, cfg.targets) == ("lab", 0.2, ("Robot",))
    assert check_config(str(path)).resolve("NAO") == ("Robot",)
    assert check_config(path).name == "lab"
    assert check_config("hri2016") == load_preset("hri2016")
    given = StudyConfig(name="x", targets=("A",))
    assert check_config(given) is given


def test_file_errors(tmp_path: Path) -> None:
    with pytest.raises(WithmeError, match=r"Configuration file not found: .*missing.toml "
                                          r"\(built-in presets: hri2016\)"):
        read_config(tmp_path / "missing.toml")
    with pytest.raises(WithmeError, match="Configuration file not found"):
        check_config("hri2017")  # neither a preset nor a file
    bad = tmp_path / "study.toml"
    bad.write_text("[targets\nA = 1", encoding="utf-8")
    with pytest.raises(WithmeError, match=r"Invalid TOML in .*study.toml"):
        read_config(bad)


def test_load_study_is_the_one_lookup_of_scene_configuration_and_camera(tmp_path: Path) -> None:
    from withme.errors import ConfigurationError
    from withme.io.configfile import load_study

    camera = tmp_path / "camera.yaml"
    camera.write_text("image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n"
                      "  cols: 3\n  data: [500, 0, 320, 0, 500, 240, 0, 0, 1]\n")
    scene, config, cam = load_study("hri2016", "hri2016", None, camera)
    assert "Tablet" in scene.targets and config is not None and config.name == "hri2016"
    assert cam is not None and (cam.fx, cam.width) == (500.0, 640)
    scene, config, cam = load_study("hri2016")
    assert config is None and cam is None
    with pytest.raises(ConfigurationError, match="either a preset or a config, not both"):
        load_study("hri2016", "hri2016", tmp_path / "c.toml")
