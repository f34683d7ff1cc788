"""The kinds of withme's errors (withme.errors): a caller can tell a bad input file from a
setting, a missing backend and an output that cannot be written, by class, while catching
WithmeError still catches them all and the messages are the same."""

from __future__ import annotations

from pathlib import Path

import pytest

from withme.errors import (
    BackendUnavailable,
    ConfigurationError,
    InputFileError,
    OutputError,
    WithmeError,
    collect,
    error_kind,
    require_module,
)


def test_a_bad_recording_is_an_input_file_error(tmp_path: Path) -> None:
    from withme.io.video import open_source

    video = tmp_path / "broken.mp4"
    video.write_bytes(b"not a video at all")
    with pytest.raises(InputFileError, match=r"broken.mp4: not a readable video"):
        open_source(str(video))


def test_a_bad_coding_and_a_bad_pose_table_are_input_file_errors(tmp_path: Path) -> None:
    from withme.io.coding import read_coding
    from withme.io.posetable import read_pose_table

    coding = tmp_path / "coding.csv"
    coding.write_text("frame,t,person,vfoa\n1,abc,1,robot\n")
    with pytest.raises(InputFileError, match=r"coding.csv"):
        read_coding(coding)
    poses = tmp_path / "pose.csv"
    poses.write_text("nothing,here\n1,2\n")
    with pytest.raises(InputFileError, match=r"pose.csv"):
        read_pose_table(poses)


def test_a_wrong_setting_is_a_configuration_error(tmp_path: Path) -> None:
    from withme.attention.models import AttentionSettings
    from withme.data.config import load_preset
    from withme.io.scenefile import load_scene

    with pytest.raises(ConfigurationError, match="unknown attention model 'nope'"):
        AttentionSettings("nope")
    with pytest.raises(ConfigurationError, match="Unknown preset"):
        load_preset("no-such-preset")
    scene = tmp_path / "scene.toml"
    scene.write_text("[targets.A]\nposition = [0, 0]\n")
    with pytest.raises(ConfigurationError, match=r"scene.toml"):
        load_scene(str(scene))


def test_a_missing_package_is_backend_unavailable() -> None:
    with pytest.raises(BackendUnavailable, match="pip install 'withme\\[x\\]'"):
        require_module("no_such_module_withme_test", "x")


def test_writing_over_an_input_is_an_output_error(tmp_path: Path) -> None:
    from withme.io.files import refuse_overwriting_inputs

    source = tmp_path / "in.csv"
    source.write_text("t\n0\n")
    with pytest.raises(OutputError, match="withme never writes over its inputs"):
        refuse_overwriting_inputs([source], [(source, "pose table")])


def test_every_kind_is_a_withme_error_and_error_kind_names_it() -> None:
    for cls, name in ((InputFileError, "input"), (ConfigurationError, "configuration"),
                      (BackendUnavailable, "backend"), (OutputError, "output"),
                      (WithmeError, "error")):
        exc = cls("m")
        assert isinstance(exc, WithmeError) and isinstance(exc, ValueError)
        assert error_kind(exc) == name
    assert error_kind(KeyError("x")) == "crash"
    err = collect(["a", "b"], "ctx", kind=InputFileError)
    assert type(err) is InputFileError and str(err) == "ctx: 2 problems:\n  a\n  b"
