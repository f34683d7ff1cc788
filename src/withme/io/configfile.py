"""Reading a study configuration from disk: a TOML file, or a built-in preset's name.

The configuration itself, its sections, checks and presets, is the data model
:mod:`withme.data.config`; this module only finds and parses the file.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

from withme.data.config import PRESETS, StudyConfig, config_from_dict, load_preset
from withme.errors import ConfigurationError
from withme.io.files import load_toml

if TYPE_CHECKING:
    from withme.geometry.camera import CameraIntrinsics
    from withme.geometry.scene import Scene


def read_config(path: str | Path) -> StudyConfig:
    """Read a study configuration from a TOML file."""
    p = Path(path)
    if not p.exists():
        raise ConfigurationError(
            f"Configuration file not found: {p} (built-in presets: {', '.join(PRESETS)})"
        )
    return config_from_dict(load_toml(p, "configuration file"), source=str(p))


def check_config(config: StudyConfig | str | Path) -> StudyConfig:
    """A configuration from an object, a preset name or a TOML path."""
    if isinstance(config, StudyConfig):
        return config
    if isinstance(config, str) and config in PRESETS:
        return load_preset(config)
    return read_config(config)


class Study(NamedTuple):
    """What a run is set up with: its scene, its configuration (``None``: the scene's
    default, made by the pipeline) and its camera (``None``: from the image size)."""

    scene: Scene
    config: StudyConfig | None
    camera: CameraIntrinsics | None


def load_study(scene: str | Path, preset: str | None = None,
               config: str | Path | None = None,
               camera: str | Path | None = None) -> Study:
    """The scene (a TOML file or a built-in name), the configuration of a ``preset`` name or
    a ``config`` file (not both) and the ``camera`` file (an OpenCV calibration or a ROS
    camera_info) of a run: the one lookup of ``withme track``, ``attend``, ``scene``,
    ``ros`` and ``batch``."""
    from withme.io.camerafile import read_camera_info
    from withme.io.scenefile import load_scene

    if preset and config:
        raise ConfigurationError("Give either a preset or a config, not both.")
    loaded = load_scene(str(scene) if isinstance(scene, Path) else scene)
    study = check_config(preset) if preset else check_config(Path(config)) if config else None
    return Study(loaded, study, read_camera_info(camera) if camera else None)
