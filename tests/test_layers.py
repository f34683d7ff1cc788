"""The layers of withme (pyproject's ``[tool.importlinter]``, docs/architecture.md): checked
on the package, and shown to catch a wrong import in a copy of it."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

LINT = Path(sys.executable).with_name("lint-imports")
pytestmark = pytest.mark.skipif(not LINT.exists(), reason="import-linter is not installed")


def lint(src: Path) -> subprocess.CompletedProcess[str]:
    """``lint-imports`` with the project's contracts on the package under ``src``."""
    env = dict(os.environ, PYTHONPATH=str(src))  # (it reads pyproject.toml in its folder)
    return subprocess.run([str(LINT), "--no-cache"], cwd=ROOT, env=env, capture_output=True,
                          text=True, check=False)


def test_the_package_keeps_its_layers() -> None:
    done = lint(ROOT / "src")
    assert done.returncode == 0, done.stdout + done.stderr
    assert "3 kept, 0 broken" in done.stdout


@pytest.mark.parametrize(("module", "line", "told"), [
    # the data model reaching up to the command line
    ("data/timeline.py", "import withme.cli.common", "withme.data is not allowed to import "
     "withme.cli"),
    # a stage reaching up one stage (attention uses with-me-ness, which sits above it)
    ("attention/cone.py", "import withme.withmeness.hard",
     "withme.attention is not allowed to import withme.withmeness"),
    # the core drawing with OpenCV
    ("withmeness/hard.py", "import cv2", "withme.withmeness is not allowed to import cv2"),
    # a circle inside one package (video reads with files' helpers; files back to video)
    ("io/files.py", "import withme.io.video", "No cycles are allowed in withme.io"),
])
def test_a_wrong_import_breaks_the_contract(tmp_path: Path, module: str, line: str,
                                            told: str) -> None:
    copy = tmp_path / "src" / "withme"
    shutil.copytree(ROOT / "src" / "withme", copy,
                    ignore=shutil.ignore_patterns("__pycache__", "static", "msg"))
    path = copy / module
    text = path.read_text()
    head, sep, rest = text.partition("\nfrom __future__ import annotations\n")
    assert sep, f"{module} has no __future__ line to put the import after"
    path.write_text(head + sep + line + "\n" + rest)
    done = lint(tmp_path / "src")
    assert done.returncode != 0
    assert told in done.stdout, done.stdout
    assert Path(module).stem in done.stdout  # the module changed in the copy is named
