"""The 0.1 import paths of names that left their module for another layer (withme._moved):
``withme.camera.read_camera_info`` and ``withme.config.read_config`` / ``check_config``."""

from __future__ import annotations

import subprocess
import sys

CODE = """
import warnings
warnings.simplefilter("error", DeprecationWarning)
import withme
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    from withme.camera import CameraIntrinsics, read_camera_info
    from withme.config import StudyConfig, check_config, read_config
    import withme.camera as old
messages = [str(w.message) for w in caught]
import withme.data.config
import withme.geometry.camera
import withme.io.camerafile
import withme.io.configfile
assert read_camera_info is withme.io.camerafile.read_camera_info
assert read_config is withme.io.configfile.read_config
assert check_config is withme.io.configfile.check_config
assert CameraIntrinsics is withme.geometry.camera.CameraIntrinsics
assert StudyConfig is withme.data.config.StudyConfig
assert check_config("hri2016").name == "hri2016"
assert not hasattr(withme.geometry.camera, "read_camera_info")
assert not hasattr(withme.data.config, "read_config")
old.DEFAULT_HFOV_DEG = 50.0  # a monkeypatch on the old path is seen by the new
assert withme.geometry.camera.DEFAULT_HFOV_DEG == 50.0
assert "read_camera_info" in dir(old)
for m in messages:
    print(m)
"""


def test_names_moved_to_io_import_from_the_old_paths_with_a_warning() -> None:
    done = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    assert "withme.camera moved to withme.geometry.camera in withme 0.2" in out
    assert ("withme.camera.read_camera_info moved to withme.io.camerafile.read_camera_info"
            in out)
    assert "withme.config.read_config moved to withme.io.configfile.read_config" in out
    assert "withme.config.check_config moved to withme.io.configfile.check_config" in out
    assert "StudyConfig moved" not in out and "CameraIntrinsics moved" not in out
