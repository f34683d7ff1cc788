"""Every example of the README and of the documentation's pages (``docs/*.md``) runs as
written: each ```sh``` command (synopses, which show options in brackets, and `make`/`pip`
lines excepted) and each ```python``` block, copied out of its page and run in a folder
holding the files they name (a short video ``clip.mp4``/``video.mp4``, ``cam.yaml``,
``phases.csv``, ``photos/``, and ``path/to/subject_1`` and ``../shared`` pointing at the
shared HRI 2016 data)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import SHARED_DATA

ROOT = Path(__file__).resolve().parents[1]
#: The pages whose examples run: the README and every page of the documentation site.
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
BLOCK = re.compile(r"```(sh|python)\n(.*?)```", re.S)


def _blocks(lang: str) -> list[tuple[str, str]]:
    """``(page:line, code)`` of every ``lang`` block of every page."""
    out = []
    for page in PAGES:
        text = page.read_text(encoding="utf-8")
        name = page.relative_to(ROOT).as_posix()
        out += [
            (f"{name}:{text[: m.start()].count(chr(10)) + 1}", m.group(2))
            for m in BLOCK.finditer(text)
            if m.group(1) == lang
        ]
    return out


def _commands() -> list[tuple[str, str]]:
    """Each sh block's runnable lines as one script: its variable assignments and its
    `withme` commands (synopses and `make`/`pip` lines left out)."""
    out = []
    for line, block in _blocks("sh"):
        kept = []
        for cmd in block.replace("\\\n", " ").splitlines():
            cmd = cmd.split(" #", 1)[0].strip()
            if re.match(r"^[A-Za-z_][A-Za-z0-9_]*=\S*$", cmd):
                kept.append(cmd)  # a variable the next commands use
            elif cmd.startswith("withme ") and not ("[" in cmd or "..." in cmd or "|" in cmd):
                kept.append(cmd)
        script = "set -e\n" + "\n".join(kept)
        if any(c.startswith("withme ") for c in kept) and script not in {s for _, s in out}:
            out.append((line, script))  # an example shown on two pages runs once
    return out


@pytest.fixture(scope="module")
def workdir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    cv2 = pytest.importorskip("cv2")
    pytest.importorskip("skimage")
    if not (SHARED_DATA / "hri2016").is_dir():
        pytest.skip(f"{SHARED_DATA} not found: the examples read the shared HRI 2016 data")
    from withme.synthetic.session import demo_frames

    base = tmp_path_factory.mktemp("readme")
    (base / "shared").symlink_to(SHARED_DATA.parent)
    work = base / "work"
    (work / "path" / "to").mkdir(parents=True)
    (work / "path" / "to" / "subject_1").symlink_to(SHARED_DATA / "hri2016" / "subject_1")
    (work / "photos").mkdir()
    writer = None
    for index, _, image in demo_frames(30):
        if writer is None:
            h, w = image.shape[:2]
            fourcc = cv2.VideoWriter.fourcc(*"mp4v")
            writer = cv2.VideoWriter(str(work / "clip.mp4"), fourcc, 10.0, (w, h))
        writer.write(image)
        if index in (0, 15):
            cv2.imwrite(str(work / "photos" / f"frame{index}.jpg"), image)
    assert writer is not None
    writer.release()
    (work / "video.mp4").symlink_to(work / "clip.mp4")
    (work / "examples").symlink_to(ROOT / "examples")
    (work / "phases.csv").write_text("start,end,phase\n0,1.5,Presentation\n1.5,3,Writing word\n")
    (work / "cam.yaml").write_text(
        "image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n"
        "  data: [554, 0, 320, 0, 554, 240, 0, 0, 1]\n"
    )
    return work


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    return env


def test_the_readme_is_a_front_door() -> None:
    """At most 200 lines, the pip quick start in its first 60, the two make commands, and a
    link to every page of the documentation (each link to a page that exists)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    lines = readme.splitlines()
    assert len(lines) <= 200
    head = "\n".join(lines[:60])
    assert "pip install 'withme[demo]'" in head and "withme demo" in head
    assert "make demo" in readme and "make test" in readme
    linked = set(re.findall(r"\]\((docs/[^)#]+\.md)", readme))
    assert all((ROOT / link).is_file() for link in linked), linked
    pages = {f"docs/{p.name}" for p in (ROOT / "docs").glob("*.md")}
    own = {"docs/index.md", "docs/quickstart.md", "docs/study.md", "docs/tracking.md",
           "docs/headpose.md", "docs/attention.md", "docs/analysis.md", "docs/formats.md",
           "docs/batch.md", "docs/ros.md", "docs/performance.md", "docs/cli.md", "docs/api.md"}
    assert own <= pages and own <= linked


def test_the_readme_and_the_pages_have_examples() -> None:
    readme = [c for where, c in _commands() if where.startswith("README.md:")]
    assert len(readme) >= 2 and len(_commands()) >= 6 and len(_blocks("python")) >= 6
    assert any("withme demo" in c for c in readme)  # the quick start is in the README


@pytest.mark.parametrize(
    ("where", "cmd"), _commands(), ids=[where for where, _ in _commands()]
)
def test_sh_example_runs_as_written(workdir: Path, where: str, cmd: str) -> None:
    proc = subprocess.run(
        ["bash", "-c", cmd], cwd=workdir, env=_env(), capture_output=True, text=True,
        timeout=600,
    )
    assert proc.returncode == 0, f"{where}: {cmd}\n{proc.stdout}\n{proc.stderr}"
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize(
    ("where", "code"), _blocks("python"), ids=[where for where, _ in _blocks("python")]
)
def test_python_example_runs_as_written(workdir: Path, where: str, code: str) -> None:
    # as a user runs it: saved to a file (a batch's worker processes start by importing it)
    script = workdir / f"example_{where.replace('/', '_').replace('.md:', '_')}.py"
    script.write_text(code, encoding="utf-8")
    proc = subprocess.run(
        [sys.executable, str(script)], cwd=workdir, env=_env(), capture_output=True, text=True,
        timeout=600,
    )
    assert proc.returncode == 0, f"{where}:\n{code}\n{proc.stdout}\n{proc.stderr}"
