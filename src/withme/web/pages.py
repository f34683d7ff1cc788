"""The pages as single HTML texts: a page of ``static/`` with its stylesheet and scripts
inlined (and, for the review, its data), so that a page needs no second request (none
that would have to carry the token) and a written page opens without a server."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def static_dir() -> Path:
    """The folder of the pages' HTML, JavaScript and CSS (package data)."""
    return Path(str(resources.files("withme.web") / "static"))


def _static(name: str) -> str:
    return (static_dir() / name).read_text(encoding="utf-8")


def inline_page(name: str, data_json: str | None = None) -> str:
    """``static/NAME`` with ``static/style.css`` and every ``static/*.js`` it loads
    inlined; ``data_json``: a JSON text put before the scripts as
    ``<script id="page-data" type="application/json">``."""
    page = _static(name)
    page = page.replace('<link rel="stylesheet" href="static/style.css">',
                        f"<style>\n{_static('style.css')}</style>")
    if data_json is not None:
        blob = data_json.replace("</", "<\\/")
        page = page.replace('<script src="static/common.js"></script>',
                            f'<script id="page-data" type="application/json">{blob}</script>\n'
                            '<script src="static/common.js"></script>')
    for script in ("common.js", "live.js", "review.js"):
        page = page.replace(f'<script src="static/{script}"></script>',
                            f"<script>\n{_static(script)}</script>")
    return page
