"""How the ``adaptive`` attention model's defaults were chosen: on generated people only.

Usage: python benchmarks/adaptive_choice.py [--recordings N] [--first-seed S] [--duration S]
                                           [--no-fit | --fit-only]
                                           [--conversation | --redetected] [--models LABELS]

Generates ``N`` recordings (:func:`withme.synthetic.gaze.generate_recording`: a robot's head
camera, two or three seated people with eye-head shares drawn from 0.35 to 0.95 in pan and
0.5 to 1 in tilt, tilt biases, seats, noise, optionally an object on the table), runs the
``paper``, ``probabilistic`` and ``adaptive`` models (the latter with each sample teaching
by the posterior or the nearest target, and over ``prior_seconds`` and ``forget``, with
constant offsets as it was first chosen; then with offsets that follow the eye-head
reference, over ``narrow``), and
prints, per setting, the mean agreement with the generated focus over every person, its
10th percentile, and the mean over the people whose pan share is below 0.6 (the people the
fixed model does worst on); then the ``withme scene fit`` protocol (fit on the first third
with the generated focus as the coding, score the rest). No coded recording is read: the
defaults of :mod:`withme.attention.adaptive` were read off this table (seeds 3000-3015) and checked
on seeds 4000-4015 (``--first-seed 4000``); the default since (the last row) on the choice
seeds of all four populations below, checked on their check seeds. ``--conversation`` generates
:data:`withme.synthetic.gaze.CONVERSATION` sessions instead (the robot opens, then the
people talk with each other; choice seeds 5000-5015, check seeds 6000-6015): where the
learnt offsets went stale and ``adaptive`` lost to ``probabilistic``, and what
``follow_reference`` and ``narrow`` were chosen on. ``--redetected`` generates
:data:`withme.synthetic.gaze.REDETECTED` sessions (conversations whose tracker re-detects
faces at another distance, so that another person's tracked direction jumps; choice seeds
8000-8015, check seeds 9000-9015): what ``anchor`` was tried
on; ``--settling``, :data:`withme.synthetic.gaze.SETTLING` (those sessions, of people whose
resting head direction settles toward where they attend; choice seeds 10000-10015, check
seeds 11000-11015).
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from withme.attention.adaptive import AdaptSettings
from withme.attention.models import AttentionSettings
from withme.synthetic.gaze import agreement, generate_recording


def settings_grid() -> list[tuple[str, AttentionSettings]]:
    """The models compared: the two fixed ones, ``adaptive`` with constant offsets (as it
    was chosen first) with each sample teaching by the filter's posterior (EM proper), then
    by the nearest target over its prior's weight, forgetting and gate; then offsets that
    follow the reference or not, over ``narrow``; then offsets anchored where the person
    looked when a target moves, alone and with the two (the last row, the default). Every
    row names its settings, so that it keeps its meaning when a default changes."""
    # constant offsets, no narrowing, no anchoring: the model as it was chosen first
    before = {"follow_reference": False, "narrow": 1.0, "anchor": 0.0}
    grid: list[tuple[str, AttentionSettings]] = [
        ("paper", AttentionSettings("paper")),
        ("probabilistic", AttentionSettings("probabilistic")),
        ("adaptive, posterior, prior 8 s",
         AttentionSettings("adaptive", adapt=AdaptSettings(8.0, assign="posterior",
                                                           **before))),  # type: ignore[arg-type]
    ]
    for prior, forget in ((2.0, 120.0), (8.0, 120.0), (32.0, 120.0), (8.0, math.inf)):
        grid.append((f"adaptive, nearest, prior {prior:g} s, forget {forget:g} s",
                     AttentionSettings("adaptive", adapt=AdaptSettings(
                         prior, forget, **before))))  # type: ignore[arg-type]
    for gate in (1.5, 1.0):
        grid.append((f"adaptive, nearest, gate {gate:g} tolerances",
                     AttentionSettings("adaptive", adapt=AdaptSettings(
                         gate=gate, **before))))  # type: ignore[arg-type]
    for follow in (False, True):
        for narrow in (1.0, 0.8, 0.7, 0.6):
            if not follow and narrow == 1.0:
                continue  # "prior 8 s, forget 120 s" above
            grid.append((f"adaptive, follow reference {'yes' if follow else 'no'}, "
                         f"narrow {narrow:g}",
                         AttentionSettings("adaptive", adapt=AdaptSettings(
                             follow_reference=follow, narrow=narrow, anchor=0.0))))
    # a target's tracked direction that moves while the head does not (REDETECTED)
    for anchor in (0.5, 1.0):
        grid.append((f"adaptive, anchor {anchor:g}",
                     AttentionSettings("adaptive", adapt=AdaptSettings(
                         anchor=anchor, follow_reference=False, narrow=1.0))))
    options = {"follow_reference": True, "narrow": 0.6}
    grid.append(("adaptive, the two options, anchor 1 (the default)",
                 AttentionSettings("adaptive", adapt=AdaptSettings(
                     anchor=1.0, **options))))  # type: ignore[arg-type]
    return grid


def _mean(values: np.ndarray) -> str:
    """The mean to three places, or ``-`` for no value (no person with a low share)."""
    return f"{values.mean():.3f}" if values.size else "-"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--recordings", type=int, default=16)
    ap.add_argument("--first-seed", type=int, default=3000)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--fit-only", action="store_true", help="only the scene-fit protocol")
    ap.add_argument("--unfocused-clearance", type=float, default=None, metavar="DEG",
                    help="looks at no target at least this far off every target (default: "
                    "the population's 12 degrees)")
    ap.add_argument("--no-fit", action="store_true", help="only the models, not the fit")
    ap.add_argument("--conversation", action="store_true",
                    help="sessions where the robot opens, then the people talk with each "
                    "other (withme.synthetic.gaze.CONVERSATION)")
    ap.add_argument("--redetected", action="store_true",
                    help="conversations whose tracker re-detects faces at another distance "
                    "(withme.synthetic.gaze.REDETECTED)")
    ap.add_argument("--settling", action="store_true",
                    help="REDETECTED sessions whose people settle toward where they attend "
                    "(withme.synthetic.gaze.SETTLING)")
    ap.add_argument("--models", default=None, metavar="LABELS",
                    help="only the models whose label contains one of these |-separated "
                    "words (e.g. 'probabilistic|narrow')")
    args = ap.parse_args(argv)
    from dataclasses import replace

    from withme.synthetic.gaze import CONVERSATION, REDETECTED, SETTLING, PopulationRanges

    if args.conversation + args.redetected + args.settling > 1:
        ap.error("--conversation, --redetected and --settling are populations: give one")
    ranges = (CONVERSATION if args.conversation else REDETECTED if args.redetected
              else SETTLING if args.settling else PopulationRanges())
    if args.unfocused_clearance is not None:
        ranges = replace(ranges, unfocused_clearance=args.unfocused_clearance)
    recordings = [generate_recording(args.first_seed + i, duration=args.duration,
                                     n_people=2 + (i % 3 == 2), ranges=ranges)
                  for i in range(args.recordings)]
    shares = [p.share[0] for rec in recordings for p in rec.people]
    low = np.array(shares) < 0.6
    print(f"{args.recordings} generated recordings (seeds {args.first_seed}-"
          f"{args.first_seed + args.recordings - 1}), {len(shares)} people, "
          f"{int(low.sum())} with a pan share below 0.6, {args.duration:g} s each")
    print(f"{'model':<50} {'mean':>6} {'p10':>6} {'share<0.6':>9}")
    if not args.fit_only:
        from withme.fitting.fit import focus_codes, person_samples
        from withme.synthetic.gaze import recording_config, recording_scene, recording_table

        prepared = [person_samples(recording_table(rec), recording_scene(rec),
                                   recording_config()) for rec in recordings]
        words = None if args.models is None else args.models.split("|")
        for label, settings in settings_grid():
            if words is not None and not any(w in label for w in words):
                continue
            scores = np.array([a for rec, samples in zip(recordings, prepared, strict=True)
                               for a in agreement(rec, {
                                   name: focus_codes(s, None, settings)
                                   for name, s in samples.items()}).values()])
            print(f"{label:<50} {scores.mean():>6.3f} {np.percentile(scores, 10):>6.3f} "
                  f"{_mean(scores[low]):>9}", flush=True)
    if not args.no_fit:
        fit_protocol(recordings, low)
    return 0


def fit_protocol(recordings: list, low: np.ndarray) -> None:  # type: ignore[type-arg]
    """``withme scene fit`` as a researcher uses it: fit on the first third of each
    person's frames with the generated focus as the coding, score the other two thirds;
    and the unsupervised fit on the whole recording, scored on the same two thirds."""
    from withme.fitting.fit import fit_supervised, fit_unsupervised, focus_codes, person_samples
    from withme.synthetic.gaze import (
        coded_first_third,
        recording_config,
        recording_scene,
        recording_table,
    )

    default = AttentionSettings()
    rows: dict[str, list[float]] = {"default (adaptive), no fit": [],
                                    "fit on the first third (coding)": [],
                                    "unsupervised fit (no coding)": []}
    config = recording_config()
    for rec in recordings:
        samples = person_samples(recording_table(rec), recording_scene(rec), config)
        for person in rec.people:
            s = samples[person.name]
            truth, train, third = coded_first_third(rec, person)
            rest = slice(third, None)
            fits = {"default (adaptive), no fit": None}
            try:
                fits["fit on the first third (coding)"] = fit_supervised(
                    s, train, None, "", min_frames=1).gaze
            except Exception as exc:
                print(f"  {person.name} of a recording: no supervised fit: {exc}")
                fits["fit on the first third (coding)"] = None
            fits["unsupervised fit (no coding)"] = fit_unsupervised(s).gaze
            for label, gaze in fits.items():
                est = focus_codes(s, gaze, default)
                rows[label].append(float(np.mean(est[rest] == truth[rest])))
    print("\nthe last two thirds of each person's frames:")
    print(f"{'fit':<50} {'mean':>6} {'p10':>6} {'share<0.6':>9}")
    for label, values in rows.items():
        v = np.array(values)
        print(f"{label:<50} {v.mean():>6.3f} {np.percentile(v, 10):>6.3f} "
              f"{_mean(v[low]):>9}", flush=True)


if __name__ == "__main__":
    sys.exit(main())
