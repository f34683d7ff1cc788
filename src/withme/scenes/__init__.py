"""Built-in scenes (TOML package data): ``hri2016``."""
