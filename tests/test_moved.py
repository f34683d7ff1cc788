"""withme 0.1's import paths keep working after the layout of 0.2 (:mod:`withme._moved`).

``fixtures/imports_0_1.txt`` lists every ``from withme... import name`` and
``import withme...`` of 0.1's README, documentation, examples, benchmarks and tests.
"""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import TESTS
from withme._moved import MOVED, MOVED_NAMES

PROBE = r"""
import importlib, json, sys, warnings
pairs = json.loads(sys.argv[1])
out = {"failed": [], "warned": {}, "same": {}}
for module, name in pairs:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            exec(f"from {module} import {name}" if name else f"import {module}", {})
        except Exception as exc:
            out["failed"].append(f"{module} {name}: {type(exc).__name__}: {exc}")
            continue
    out["warned"][module + " " + name] = [str(w.message) for w in caught
                                          if issubclass(w.category, DeprecationWarning)]
for old, new in json.loads(sys.argv[2]).items():
    a, b = importlib.import_module(old), importlib.import_module(new)
    out["same"][old] = (a is b, a.__spec__.name, a.__name__)
print(json.dumps(out))
"""


def old_imports() -> list[tuple[str, str]]:
    lines = (TESTS / "fixtures" / "imports_0_1.txt").read_text().splitlines()
    return [(p[0], p[1] if len(p) > 1 else "")
            for p in (line.split(" ") for line in lines if line and not line.startswith("#"))]


def probe(pairs: list[tuple[str, str]]) -> dict:
    """Import each pair in a fresh interpreter (each old path warns on its first import)."""
    done = subprocess.run([sys.executable, "-c", PROBE, json.dumps(pairs), json.dumps(MOVED)],
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout)


def test_every_import_of_0_1_still_imports_and_a_moved_one_says_where_to() -> None:
    pairs = old_imports()
    assert len(pairs) > 250
    got = probe(pairs)
    assert got["failed"] == []
    warned_modules = {key.split(" ")[0] for key, said in got["warned"].items() if said}
    assert {m for m, _ in pairs if m in MOVED} <= warned_modules  # each moved one said so
    for said in got["warned"].values():
        assert all(" moved to withme." in w for w in said), said


def test_an_old_path_is_the_module_at_its_new_path() -> None:
    got = probe([])
    for old, new in MOVED.items():
        if old in MOVED_NAMES:
            continue  # split between two modules: tests/test_moved_names.py
        same, spec_name, name = got["same"][old]
        assert same, old
        assert spec_name == new and name == new, (old, spec_name, name)


def test_a_package_that_took_an_old_module_name_hands_its_names_on() -> None:
    got = probe([("withme.attention", "AttentionField"), ("withme.geometry", "Transform"),
                 ("withme.withmeness", "compute_withmeness")])
    assert got["failed"] == []
    assert got["warned"]["withme.attention AttentionField"] == [
        "withme.attention.AttentionField moved to withme.attention.cone.AttentionField in "
        "withme 0.2; import it from there"]


def test_a_name_that_never_was_is_still_an_attribute_error() -> None:
    got = probe([("withme.attention", "NoSuchThing")])
    [failed] = got["failed"]
    assert failed.startswith("withme.attention NoSuchThing: ImportError: cannot import name "
                             "'NoSuchThing' from 'withme.attention'")
