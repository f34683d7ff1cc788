"""``withme attend POSES.csv --scene S --out DIR``: focus and W from poses computed elsewhere."""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

DESCRIPTION = """\
Focus of attention and with-me-ness, per person, from a table of head poses: withme's own
pose.csv (`withme pose`, `withme track`) or an OpenFace 2.x CSV (FeatureExtraction,
FaceLandmarkVidMulti; recognised by its pose_Rx column). The table's camera is the scene's
camera; its ids (the person column, else face, or OpenFace's face_id) are the person ids,
and the people are targets for each other. Writes DIR/focus.csv
(t,person,role,targets: one row per pose row, plus an unknown row for a known person
missing from a frame), DIR/probabilities.csv (t,person,role,target,p; the probabilistic
model) and DIR/withmeness.csv (t,person,role,phase,w,w_expected), plus DIR/phases.csv
when phases are given, in the formats of `withme track`.
"""


def add_parser(subparsers: Any) -> None:
    from withme.cli.attentionargs import (
        add_attention_arguments,
        add_field_arguments,
        add_study_arguments,
    )

    parser = subparsers.add_parser(
        "attend",
        help="focus and with-me-ness from a table of head poses (pose.csv, OpenFace)",
        description=DESCRIPTION,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("poses", type=Path, metavar="POSES.csv",
                        help="pose table: withme's pose.csv or an OpenFace 2.x CSV")
    add_study_arguments(parser)
    parser.add_argument("--out", required=True, type=Path, metavar="DIR", help="output folder")
    parser.add_argument("--quiet", action="store_true", help="no closing summary")
    add_field_arguments(parser)
    add_attention_arguments(parser)
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.attention.cone import check_fov
    from withme.cli.attentionargs import attention_from_args, study_from_args
    from withme.io.files import refuse_overwriting_inputs

    refuse_overwriting_inputs(
        [args.poses, args.scene, args.config, args.phases],
        [(args.out, "output folder"), *((args.out / n, f"session file {n}")
                                        for n in ("focus.csv", "withmeness.csv", "phases.csv"))],
    )
    check_fov(args.fov)
    scene, config = study_from_args(args)
    start = time.perf_counter()
    settings = attention_from_args(args)
    result, files, check = attend_file(args.poses, scene, config, args.out,
                                       phases=args.phases, scene_arg=args.scene,
                                       config_arg=args.preset or args.config, fov=args.fov,
                                       use_size=not args.points, occlusion=args.occlusion,
                                       attention=settings, check=True)
    seconds = time.perf_counter() - start
    people = ", ".join(dict.fromkeys(result.names)) or "nobody"
    from withme.cli.common import count

    if not args.quiet:
        print(f"{count(len(result), 'row')} ({people}) in {seconds:.2f} s -> "
              + ", ".join(str(f) for f in files), file=sys.stderr)
    from withme.cli.scene import report_check

    report_check(check, args.quiet)
    return 0


def attend_file(
    poses: Path,
    scene: Any,
    config: Any,
    out: Path,
    phases: Path | None = None,
    check: bool = False,
    **options: Any,
) -> tuple[Any, list[Path], Any]:
    """Read the pose table, compute, and write the session folder ``out`` (with its
    ``session.json``; ``scene_arg``/``config_arg`` in ``options``: the scene and
    configuration as given, a path or a built-in name, for the record); with ``check`` also
    the scene check (:mod:`withme.fitting.check`; returned last, else ``None``).

    ``out`` is locked from before the inputs are read until the last file is written
    (:class:`withme.io.lock.FolderLock`, as ``withme track`` locks its folder): a second run
    on it fails at once naming this one's pid. The lock of a run that died (killed) is taken
    over with a warning; its tables, each written whole or not at all, are replaced (they
    are recomputed from the pose table: nothing is lost, unlike a killed ``track``'s video
    frames). A folder this call made and left empty (an input refused) is removed."""
    import contextlib

    from withme.io.files import make_folder
    from withme.io.lock import FolderLock

    created = not Path(out).exists()
    folder = make_folder(out)
    try:
        with FolderLock(folder) as lock:
            if lock.stale_pid is not None:
                import warnings

                from withme.errors import WithmeWarning

                warnings.warn(f"{folder}: the run of pid {lock.stale_pid} ended without "
                              "closing this folder (killed?); this run takes it over and "
                              "replaces its tables", WithmeWarning, stacklevel=2)
            return _attend_into(poses, scene, config, folder, phases, check, **options)
    finally:
        if created:
            with contextlib.suppress(OSError):
                folder.rmdir()  # only when empty: nothing was written


def _attend_into(poses: Path, scene: Any, config: Any, folder: Path, phases: Path | None,
                 check: bool, **options: Any) -> tuple[Any, list[Path], Any]:
    """:func:`attend_file`'s work, into the folder ``folder`` it has locked."""
    from withme.data.cells import format_targets, phase_cell, role_cell
    from withme.io.files import atomic_path, left_out_counts
    from withme.io.phases import read_phases_csv, write_phases_csv
    from withme.io.posetable import read_pose_table
    from withme.io.record import command_line, now, write_running
    from withme.io.tracklogs import (
        PROBABILITIES_CSV,
        PersonFocusWriter,
        PersonWithmenessWriter,
        ProbabilitiesWriter,
    )
    from withme.pipeline.attend import attend

    started = now()
    scene_arg, config_arg = options.pop("scene_arg", None), options.pop("config_arg", None)
    with left_out_counts() as left_out:  # rows the readers left out, for session.json
        intervals = read_phases_csv(phases) if phases is not None else []
        table = read_pose_table(poses)
    result = attend(table, scene, config, intervals, **options)
    # until the record is whole, session.json says the run did not end (a kill between
    # the tables leaves a folder whose record says so, never the record of an older run)
    write_running(folder, {"command": command_line(), "started": started})
    files = [folder / "focus.csv", folder / "withmeness.csv"]
    times = [f"{t:.4f}" for t in result.t.tolist()]
    cells: dict[tuple[str, ...] | None, str] = {}
    for targets in result.targets:
        if targets not in cells:
            cells[targets] = format_targets(targets)
    ws = ["" if math.isnan(w) else f"{w:.6f}" for w in result.w.tolist()]
    keys, roles = result.keys, [role_cell(r) for r in result.roles]
    # each table whole or not at all: written beside, renamed into place
    with atomic_path(files[0], "focus log") as focus_tmp, \
            atomic_path(files[1], "with-me-ness log") as w_tmp, \
            PersonFocusWriter(focus_tmp) as focus, PersonWithmenessWriter(w_tmp) as w:
        focus.write_rows(zip(times, keys, roles, [cells[c] for c in result.targets],
                             strict=True))
        we = ([""] * len(result) if result.w_expected is None else
              ["" if math.isnan(x) else f"{x:.6f}" for x in result.w_expected.tolist()])
        w.write_rows(zip(times, keys, roles, [phase_cell(p) for p in result.phases], ws, we,
                         strict=True))
    if result.probabilities is not None:
        files.append(folder / PROBABILITIES_CSV)
        with atomic_path(files[-1], "probabilities table") as p_tmp, \
                ProbabilitiesWriter(p_tmp) as probs:
            probs.write_rows((cell, key, role, target, f"{p:.4f}") for cell, key, role, row in
                             zip(times, keys, roles, result.probabilities, strict=True)
                             if row for target, p in row.items())
    files.append(_write_attend_record(folder, result, poses, phases, options, started, {
        "scene": scene_arg, "config": config_arg}, left_out))
    if intervals:
        # as withme track writes it: the time without a phase as explicit rows, so that the
        # folder covers the pose table's span for withme analyze's coverage check
        from withme.pipeline.outputs.session import without_phase

        span = (float(result.t[0]), float(result.t[-1])) if len(result) else (0.0, 0.0)
        files.append(write_phases_csv(folder / "phases.csv", without_phase(intervals, *span)))
    scene_check = None
    if check and len(table):
        from withme.defaults import DEFAULT_FOV
        from withme.fitting.check import check_pose_table
        from withme.pipeline.online import attention_settings

        settings = attention_settings(options.get("attention"),
                                      options.get("fov", DEFAULT_FOV),
                                      options.get("use_size", True),
                                      options.get("occlusion", False))
        scene_check = check_pose_table(table, scene, config, settings, result=result)
        files += scene_check.write(folder)
    return result, files, scene_check


def _write_attend_record(folder: Path, result: Any, poses: Path, phases: Path | None,
                         options: dict[str, Any], started: str, named: dict[str, Any],
                         left_out: list[dict[str, Any]]) -> Path:
    """``session.json`` of an attend folder (:mod:`withme.io.record`); ``left_out``: what the
    readers left out (:class:`withme.io.files.RowTally`), recorded when not empty."""
    from withme.io.record import (
        command_line,
        inputs_of,
        now,
        persons_in_view,
        write_record,
    )

    t = result.t
    return write_record(folder, {
        "command": command_line(), "settings": options,
        "inputs": inputs_of(poses=poses, phases=phases, **named),
        "started": started, "ended": now(), "frames": len(set(t.tolist())),
        "t_first": float(t[0]) if len(t) else None, "t_last": float(t[-1]) if len(t) else None,
        "persons": persons_in_view(t, result.person, result.roles,
                                   [x is not None for x in result.targets]),
        **({"left_out": left_out} if left_out else {})})
