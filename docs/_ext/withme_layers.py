"""The picture of withme's layers for the architecture page, drawn from the same list that
the layering test checks (``[tool.importlinter]`` of ``pyproject.toml``) and from the
package's own imports, read from its source when the site is built: it cannot drift from the
code.

``python docs/_ext/withme_layers.py OUT.svg`` writes it alone.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "withme"


def layers() -> list[list[str]]:
    """The layers, top to bottom, each a list of its siblings (``withme.``-less names)."""
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    [contract] = [c for c in config["contracts"] if c["type"] == "layers"]
    out = []
    for line in contract["layers"]:
        names = line.replace(":", "|").split("|")
        out.append([n.strip().removeprefix("withme.") for n in names])
    return out


def _module_of(path: Path) -> str:
    rel = path.relative_to(SRC).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imports_between(groups: dict[str, str]) -> dict[tuple[str, str], int]:
    """How many module-to-module imports run from one group to another (``groups``: top
    package or module name -> its group), every import statement of the source counted once
    per pair of modules, lazy ones included and those only for the type checker left out (as
    the layering test does)."""
    pairs: set[tuple[str, str]] = set()
    for path in SRC.rglob("*.py"):
        here = _module_of(path)
        tree = ast.parse(path.read_text())
        typing_only = {id(n) for block in ast.walk(tree) if isinstance(block, ast.If)
                       and "TYPE_CHECKING" in ast.unparse(block.test)
                       for n in ast.walk(block)}
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.ImportFrom) and node.module:
                targets = [node.module]
            elif isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            else:
                continue
            for target in targets:
                if target.startswith("withme.") and target != "withme._moved":
                    pairs.add((here, target.removeprefix("withme.")))
    count: dict[tuple[str, str], int] = {}
    for here, there in pairs:
        a, b = groups.get(here.split(".")[0]), groups.get(there.split(".")[0])
        if a and b and a != b:
            count[(a, b)] = count.get((a, b), 0) + 1
    return count


def _modules(name: str, chars: int) -> str:
    folder = SRC / name
    if not folder.is_dir():
        return ""
    names = sorted(p.stem for p in folder.glob("*.py") if p.stem != "__init__")
    names += sorted(p.name + "/" for p in folder.iterdir()
                    if p.is_dir() and (p / "__init__.py").exists())
    text, line = [], ""
    for n in names:
        if len(line) + len(n) > chars:
            text.append(line.rstrip(", "))
            line = ""
        line += n + ", "
    text.append(line.rstrip(", "))
    return "\n".join(text)


def draw(out: Path) -> Path:
    """Draw the layers into ``out`` (SVG or PNG, by its suffix)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch

    stack = layers()
    groups = {name: name for row in stack for name in row}
    count = imports_between(groups)
    level = {name: i for i, row in enumerate(stack) for name in row}
    up = sum(n for (a, b), n in count.items() if level[a] > level[b])
    height = 1.0
    fig = plt.figure(figsize=(10.5, 0.78 * len(stack) + 1.2))
    ax = fig.add_axes((0.0, 0.0, 1.0, 1.0))
    ax.set_xlim(0, 10.5)
    ax.set_ylim(-0.9, len(stack) * height + 0.1)
    ax.axis("off")
    colours = ["#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7"]
    for i, row in enumerate(stack):
        y = (len(stack) - 1 - i) * height
        width = 8.4 / len(row)
        for j, name in enumerate(row):
            x = 0.3 + j * width
            box = FancyBboxPatch((x + 0.04, y + 0.08), width - 0.08, height - 0.16,
                                 boxstyle="round,pad=0.0,rounding_size=0.08",
                                 facecolor=colours[i % len(colours)], alpha=0.35,
                                 edgecolor="#333333", linewidth=0.8)
            ax.add_patch(box)
            label = name + ("/" if (SRC / name).is_dir() else ".py")
            ax.text(x + 0.14, y + height - 0.2, label, fontsize=10, fontweight="bold",
                    va="top", family="monospace")
            ax.text(x + 0.14, y + height - 0.46, _modules(name, int(width * 13)),
                    fontsize=6.5, va="top", family="monospace", color="#333333")
        below = sum(n for (a, b), n in count.items() if level[a] == i and level[b] > i)
        ax.text(8.8, y + height / 2, f"{below} imports\nfrom below" if i < len(stack) - 1
                else "imports\nnothing above", fontsize=7.5, va="center", color="#333333")
    ax.annotate("", xy=(10.25, 0.1), xytext=(10.25, len(stack) * height - 0.1),
                arrowprops={"arrowstyle": "-|>", "color": "#333333", "lw": 1.2})
    ax.text(10.12, len(stack) * height / 2, "imports go down", rotation=90, fontsize=8,
            ha="right", va="center", color="#333333")
    ax.text(5.0, -0.45, f"withme's layers, top to bottom: a module imports only from its own "
            f"layer or below ({up} imports up; checked by tests/test_layers.py)",
            ha="center", fontsize=8.5, color="#333333")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, metadata={"Date": None} if out.suffix == ".svg" else None)
    plt.close(fig)
    return out


if __name__ == "__main__":
    print(draw(Path(sys.argv[1] if len(sys.argv) > 1 else "layers.svg")))
