"""The site's figures, drawn by withme's own code when the site is built (so that they show
what this version draws): written into ``docs/_generated/`` before the pages are read.

* ``demo-session.svg``: the figure of ``withme analyze``'s report (robot vs coded focus with
  the agreement strip; expected targets and the sliding with-me-ness) for the demo session
  of ``withme demo`` (:func:`withme.synthetic.session.make_session`), analysed with the ``hri2016``
  preset;
* ``layers.svg``: the layers of the package, for the architecture page
  (``_ext/withme_layers.py``);
* ``two-person.png``: a frame of the generated two-person video of ``withme demo``
  (:func:`withme.synthetic.session.two_person_video`), the two people looking at each other.

``python docs/_ext/withme_figures.py DIR`` writes them into ``DIR`` (the README's picture,
``docs/images/demo-session.png``, is the PNG of the first, made so)."""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path
from typing import Any


def draw_figures(out: Path, png: bool = False) -> list[Path]:
    """Write the figures into ``out``; the files written."""
    from withme.data.config import load_preset
    from withme.evaluation.study import analyze_session
    from withme.io.session import load_session
    from withme.report.sessionfigure import write_session_figure
    from withme.synthetic.session import make_session

    out.mkdir(parents=True, exist_ok=True)
    cfg = load_preset("hri2016")
    with tempfile.TemporaryDirectory() as tmp:
        folder, _ = make_session(tmp)
        result = analyze_session(load_session(folder, cfg), cfg)
    _, files = write_session_figure(result, out / "demo-session", png=png)
    files.append(_two_person_frame(out / "two-person.png"))
    return files


def _two_person_frame(path: Path) -> Path:
    """A frame of the demo's two-person video at 4.5 s (both look at each other)."""
    from PIL import Image

    from withme.synthetic.session import render_frame, two_person_video

    video = two_person_video(fps=2.0)
    bgr = render_frame(video, 9)
    Image.fromarray(bgr[..., ::-1].copy()).save(path, optimize=True)
    return path


def _generate(app: Any) -> None:
    from withme_layers import draw

    draw_figures(Path(app.srcdir) / "_generated")
    draw(Path(app.srcdir) / "_generated" / "layers.svg")


def setup(app: Any) -> dict[str, Any]:
    app.connect("builder-inited", _generate)
    return {"version": "1", "parallel_read_safe": True}


if __name__ == "__main__":
    for file in draw_figures(Path(sys.argv[1]), png=True):
        print(file)
