"""``withme --help`` and every ``withme CMD --help`` answer at once: in a fresh interpreter
they import none of the heavy libraries (SciPy, OpenCV, PyAV, the TFLite runtime, pandas,
matplotlib, dlib), which the commands load only when they run."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from withme.cli import COMMANDS

HEAVY = ("scipy", "cv2", "av", "ai_edge_litert", "tflite_runtime", "tensorflow", "pandas",
         "matplotlib", "dlib", "sklearn", "skimage", "tqdm")

PROBE = """
import contextlib, io, json, sys
from withme.cli import main
out = io.StringIO()
try:
    with contextlib.redirect_stdout(out):
        status = main(sys.argv[1:])
except SystemExit as exc:
    status = exc.code
heavy = sorted(m for m in sys.modules if m.split(".")[0] in HEAVY)
print(json.dumps({"status": status, "help": out.getvalue(), "heavy": heavy}))
"""


def _help(*argv: str) -> dict[str, object]:
    code = f"HEAVY = {HEAVY!r}\n{PROBE}"
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                          timeout=120, check=True)
    result: dict[str, object] = json.loads(proc.stdout.splitlines()[-1])
    return result


@pytest.mark.parametrize("command", [None, *COMMANDS])
def test_help_imports_no_heavy_library(command: str | None) -> None:
    argv = ["--help"] if command is None else [command, "--help"]
    result = _help(*argv)
    assert result["status"] == 0
    usage = "usage: withme" if command is None else f"usage: withme {command}"
    assert str(result["help"]).startswith(usage)
    assert result["heavy"] == [], f"withme {' '.join(argv)} imported {result['heavy']}"
