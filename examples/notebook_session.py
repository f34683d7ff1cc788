"""A session's tables in a notebook: track a video, read the folder with
``withme.read_session``, plot one person's focus and with-me-ness W over time.

Each ``# %%`` block is a notebook cell (Jupyter, VS Code and Spyder run them one by one).
The video is withme's generated two-person video (two photos on 3D heads that look at the
robot, at each other and away at known times), so that the example runs anywhere.

Run: python examples/notebook_session.py [OUT_DIR]   (writes OUT_DIR/child.png)
"""

# %% Track the video: the session folder, and its tables as pandas DataFrames
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed; in a notebook, leave this out
import matplotlib.pyplot as plt

import withme
from withme.io.scenefile import scene_from_toml
from withme.synthetic.session import (
    TWO_PERSON_PHASES,
    truth_focus,
    two_person_config,
    two_person_video,
)
from withme.pipeline.track import run_tracker

out = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp())
video = two_person_video()
scene = scene_from_toml(video.scene_toml, "the two-person scene")
summary = run_tracker(video.frames(), scene, two_person_config(), out / "track",
                      camera=video.camera, phases=list(TWO_PERSON_PHASES), progress=False)
tables = summary.tables  # the same as withme.read_session(out / "track")
tables = withme.read_session(out / "track")
print(tables.persons, "in", tables.record["frames"], "frames")
print(tables.focus.head())

# %% One person: focus (a label per frame) and W (the share of the trailing window with
# the expected target), one row per frame of focus.csv
child = tables.person("Child")
print(child[["t", "targets", "phase", "w"]].tail())
labels = sorted(set(child["targets"]))

fig, (ax_focus, ax_w) = plt.subplots(2, 1, sharex=True, figsize=(8, 4.5))
ax_focus.scatter(child["t"], [labels.index(x) for x in child["targets"]], s=6,
                 color="#0072B2")  # Okabe-Ito blue
ax_focus.set_yticks(range(len(labels)), labels)
ax_focus.set_ylabel("focus")
ax_w.plot(child["t"], child["w"], color="#D55E00", label="W")  # Okabe-Ito vermillion
ax_w.plot(child["t"], child["w_expected"], color="#009E73", label="expected W")
ax_w.set_ylim(0, 1.05)
ax_w.set_xlabel("time (s)")
ax_w.set_ylabel("with-me-ness")
ax_w.legend(loc="lower right")
for start, end, phase in TWO_PERSON_PHASES:
    ax_focus.axvspan(start, end, alpha=0.08, color="grey")
    ax_focus.text(start + 0.2, 0.35, phase, fontsize=8)
fig.tight_layout()
fig.savefig(out / "child.png", dpi=100)

# %% Checks (so that the test of this example can fail): the focus and the final W agree
# with what the true head poses of the generated video give
truth = truth_focus(video, scene, two_person_config(), TWO_PERSON_PHASES)
true_focus = [truth[(round(t, 4), "Child")][0] for t in child["t"] if (round(t, 4), "Child")
              in truth]
agree = sum(a == b for a, b in zip(child["targets"], true_focus, strict=False)) / len(true_focus)
w_true = [w for (t, name), (_, w) in sorted(truth.items()) if name == "Child"][-1]
w = child["w"].dropna()
print(f"Child: focus as the true poses give it on {100 * agree:.1f}% of frames; final W "
      f"{w.iloc[-1]:.3f} (truth {w_true:.3f}); wrote {out / 'child.png'}")
ok = agree >= 0.95 and abs(w.iloc[-1] - w_true) < 0.02 and (out / "child.png").stat().st_size
sys.exit(0 if ok else 1)
