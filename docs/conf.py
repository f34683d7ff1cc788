"""Sphinx configuration of withme's documentation site: Markdown pages (MyST), the API
reference from the docstrings (autodoc, autosummary, napoleon), the command reference from
the argparse parsers (``_ext/withme_cli.py``) and figures drawn by withme's own code at build
time (``_ext/withme_figures.py``). Build: ``make docs`` (warnings are errors)."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import withme  # noqa: E402

project = "withme"
author = "withme developers"
copyright = "withme developers, BSD 3-Clause licence"
release = version = withme.__version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "withme_cli",
    "withme_figures",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "_ext", "Thumbs.db", ".DS_Store"]
root_doc = "index"

myst_enable_extensions = ["colon_fence", "deflist", "dollarmath"]
myst_heading_anchors = 3
# option names stay as typed (--out, not an en dash)
smartquotes = False

autosummary_generate = True
# the API pages are generated afresh at every build: a page of a module that moved or went
# away must not outlive it (it would be an orphan, a warning)
shutil.rmtree(HERE / "_api", ignore_errors=True)
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_format = "short"
napoleon_google_docstring = True
napoleon_numpy_docstring = True

html_theme = "alabaster"
html_theme_options = {"description": "focus of attention and with-me-ness", "fixed_sidebar": True}
html_title = f"withme {release}"
html_static_path: list[str] = []
# a class re-exported by its package (withme.pose.HeadPose) is one object, not two
suppress_warnings = ["ref.python"]


#: The index's toctree ends with its last named page; every other docs/*.md page follows it,
#: in name order (so a new page appears without editing the index; an empty glob would be
#: a warning while no such page exists).
LAST_NAMED_PAGE = "development"


def _list_every_page(app: Any, docname: str, source: list[str]) -> None:
    if docname != "index":
        return
    text = source[0]
    start = text.index("```{toctree}")
    end = text.index("```", start + 3)
    named = {line.strip() for line in text[start:end].splitlines()}
    others = [p.stem for p in sorted(HERE.glob("*.md")) if p.stem not in named | {"index"}]
    anchor = f"\n{LAST_NAMED_PAGE}\n"
    cut = text.index(anchor, start) + len(anchor)
    source[0] = text[:cut] + "".join(f"{name}\n" for name in others) + text[cut:]


def setup(app: Any) -> None:
    app.connect("source-read", _list_every_page)
