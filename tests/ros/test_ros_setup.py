"""The ROS environment's setup and the ROS commands where ROS is absent (no rospy needed)."""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from conftest import ROOT
from withme.cli import main
from withme.cli.ros import DEFAULTS, settings_from


def _setup(tmp_path: Path, path: str, *pre: str,
           script: Path = ROOT / "tools" / "ros_setup.sh") -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "PATH": path, "ROS_DEBS": "withme-no-such-package"}
    return subprocess.run([*pre, "/bin/sh", str(script), "--or-skip",
                           str(tmp_path / "venv")], env=env, capture_output=True, text=True,
                          cwd=tmp_path, timeout=60)


def test_ros_setup_skips_with_the_reason_where_apt_cannot_install(tmp_path: Path) -> None:
    if shutil.which("dpkg-query") is None:
        pytest.skip("not a Debian system: no dpkg-query")
    tools = tmp_path / "bin"
    tools.mkdir()
    for tool in ("dpkg-query", "id"):
        (tools / tool).symlink_to(shutil.which(tool) or tool)
    done = _setup(tmp_path, str(tools))  # no apt-get on PATH
    assert done.returncode == 3, done.stderr
    assert "ROS packages missing: withme-no-such-package; apt-get not found" in done.stderr
    assert "skipped: the ROS tests (apt-get not found" in done.stderr
    setpriv = shutil.which("setpriv")
    if os.geteuid() == 0 and setpriv is not None:  # as a user who is not root
        # that user must be able to read the script and enter its folder, wherever the
        # checkout and pytest's tmp_path (mode 0700) are: a copy in a readable folder
        shared = Path(tempfile.mkdtemp(prefix="withme-ros-setup-"))
        try:
            shared.chmod(0o755)
            script = shutil.copy(ROOT / "tools" / "ros_setup.sh", shared / "ros_setup.sh")
            done = _setup(shared, os.environ["PATH"], setpriv, "--reuid=65534",
                          "--regid=65534", "--clear-groups", script=Path(script))
            assert done.returncode == 3, done.stderr
            assert "not root: run 'sudo make ros' once" in done.stderr
            assert not (shared / "venv").exists()
        finally:
            shutil.rmtree(shared, ignore_errors=True)
    assert not (tmp_path / "venv").exists()


def test_settings_come_from_options_then_parameters_then_defaults() -> None:
    args = argparse.Namespace(**{k: None for k in DEFAULTS}, tf_target=["Robot=robot_head"])
    args.fov = 30.0
    params = {"fov": 50.0, "scene": "hri2016", "image_topic": "/cam/image"}
    got = settings_from(args, lambda name, default: params.get(name, default))
    assert got["fov"] == 30.0  # the option wins
    assert got["scene"] == "hri2016" and got["image_topic"] == "/cam/image"  # parameters
    assert got["phase_topic"] == "withme/phase" and got["tf_tolerance"] == 0.5  # defaults
    assert got["tf_targets"] == {"Robot": "robot_head"}
    assert got["mesh_mirror"] is True  # the default: the mesh and its mirror image
    args.mesh_mirror = None
    got = settings_from(args, lambda name, default: {"mesh_mirror": False}.get(name, default))
    assert got["mesh_mirror"] is False  # the parameter ~mesh_mirror
    from withme.cli import build_parser

    parsed = build_parser().parse_args(["ros", "--no-mesh-mirror"])
    assert settings_from(parsed, lambda name, default: True if name == "mesh_mirror"
                         else default)["mesh_mirror"] is False  # the option wins
    parsed = build_parser().parse_args(["ros"])
    assert parsed.mesh_mirror is None  # absent: the parameter decides


@pytest.mark.skipif(importlib.util.find_spec("rospy") is not None, reason="rospy is here")
def test_ros_commands_without_rospy(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["ros", "--scene", "hri2016"]) == 2
    err = capsys.readouterr().err
    assert "needs rospy (ROS 1), which comes from Debian's python3-rospy" in err
    assert "make ros" in err and "Traceback" not in err
    assert main(["ros-play", "clip.mp4", "extra"]) == 2
    assert "Unexpected arguments extra (ROS remappings are NAME:=VALUE)" in \
        capsys.readouterr().err
    assert main(["ros", "--scene", "hri2016", "oops"]) == 2
    assert "Unexpected arguments oops" in capsys.readouterr().err
