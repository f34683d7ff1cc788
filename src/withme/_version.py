"""withme's version (the one of ``pyproject.toml``), in a module of the base layer, so that
a module of any layer that writes it (``session.json``, the report) imports nothing above."""

__version__ = "0.1.0"
