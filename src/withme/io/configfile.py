"""Reading a study configuration from disk: a TOML file, or a built-in preset's name.

The configuration itself, its sections, checks and presets, is the data model
:mod:`withme.data.config`; this module only finds and parses the file.
"""

from __future__ import annotations

from pathlib import Path

from withme.data.config import PRESETS, StudyConfig, config_from_dict, load_preset
from withme.errors import ConfigurationError
from withme.io.files import load_toml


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
