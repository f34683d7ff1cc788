"""``withme analyze``: the paper's measures for sessions, as CSV tables and an HTML report."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from withme.errors import WithmeError

if TYPE_CHECKING:
    from withme.data.config import StudyConfig
    from withme.evaluation.study import StudySummary


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "analyze",
        help="with-me-ness, agreement and kappa for recorded sessions, with a report",
        description=(
            "Analyse session folders (each with a robot focus log and an ELAN coding, or "
            "withme's focus.csv and phases.csv) and write DIR/summary.csv, per-session tick "
            "tables, figures and DIR/report.html."
        ),
    )
    p.add_argument("sessions", nargs="+", metavar="SESSION_DIR", help="session folders")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--preset", help="built-in study configuration (e.g. hri2016)")
    group.add_argument("--config", type=Path, help="study configuration TOML file")
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="output folder")
    p.add_argument("--strict", action="store_true", help="unknown labels are errors, not warnings")
    p.add_argument("--no-report", action="store_true", help="write the CSV tables only")
    from withme.cli.common import add_progress_options

    add_progress_options(p, "no progress bar, no table on stdout")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from withme.cli.common import progress_choice
    from withme.io.configfile import check_config
    from withme.io.files import refuse_overwriting_inputs

    config = check_config(args.preset if args.preset else args.config)
    said: list[Any] = []
    refuse_overwriting_inputs([*args.sessions, args.config], [(args.out, "output folder")])
    summary, written = analyze_folders(
        [Path(s) for s in args.sessions],
        config,
        args.out,
        strict=args.strict,
        report=not args.no_report,
        progress=progress_choice(args),
        results_out=said,
    )
    if not args.quiet:
        print(format_table(summary))
        print(f"\nwith-me-ness, coding vs robot, across sessions: {summary.truth_vs_robot}")
        for line in session_warnings(said):
            print(line)
        print("wrote " + ", ".join(str(p) for p in written))
    return 0


def analyze_folders(
    folders: list[Path],
    config: StudyConfig,
    out: Path,
    strict: bool = False,
    report: bool = True,
    progress: bool | None = None,
    results_out: list[Any] | None = None,
) -> tuple[StudySummary, list[Path]]:
    """Analyse session folders into ``out``; the summary and the main files written.
    ``progress``: a bar on stderr (None: only when it is a terminal); ``results_out``,
    when given, receives the per-session results."""
    from withme.evaluation.study import analyze_session, summarize
    from withme.io.files import make_folder
    from withme.io.record import command_line, input_entry, now, write_record
    from withme.io.session import load_people
    from withme.io.tables import (
        write_confusion,
        write_phases_table,
        write_study,
        write_summary,
        write_ticks,
    )
    from withme.progress import bar as progress_bar
    from withme.report.html import figure_stem

    started = now()
    names = [f.resolve().name for f in folders]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise WithmeError(f"Several session folders have the same name: {', '.join(dupes)}.")
    from withme.io.manifest import RESERVED_NAMES

    reserved = [str(f) for f, n in zip(folders, names, strict=True)
                if n.casefold() in RESERVED_NAMES]
    if reserved:
        raise WithmeError(f"{', '.join(reserved)}: a session folder may not be named like an "
                          "aggregate row of summary.csv (mean, sd): rename it.")
    check_outputs(out, names, report)  # every file it will write, before any work
    make_folder(out)
    make_folder(out / "sessions")
    results = []
    used: set[str] = set()
    bar = progress_bar(folders, label="sessions", unit="session", show=progress)
    for folder in folders:
        bar.set_postfix_str(folder.name)
        session = load_people(folder, config, strict=strict)
        several = len(session.persons) > 1
        for data in session.people():
            result = analyze_session(data, config)
            stem = f"{result.name}_{result.person}" if several else result.name
            write_ticks(out / "sessions" / f"{figure_stem(stem, used)}_ticks.csv", result)
            results.append(result)
        bar.update()
    bar.close()
    if results_out is not None:
        results_out.extend(results)
    summary = summarize(results)
    written = [write_summary(out / "summary.csv", summary),
               write_study(out / "study.csv", summary)]
    write_phases_table(out / "phases.csv", results)
    write_confusion(out / "confusion.csv", results)
    if report:
        from withme.report.html import write_report

        with progress_bar(total=len(results), label="figures", unit="session",
                          show=progress) as fig_bar:
            written.append(
                write_report(
                    results,
                    summary,
                    out,
                    title="withme analysis",
                    config_name=config.name,
                    config=config,
                    progress=lambda _result: fig_bar.update(),
                    inputs=sorted(f for folder in folders for f in Path(folder).iterdir()
                                  if f.is_file()),
                )
            )
    written.append(write_record(out, {
        "command": command_line(), "settings": {"config": config.source, "strict": strict,
                                                "report": report},
        "inputs": {f.resolve().name: input_entry(f) for f in folders},
        "started": started, "ended": now()}))
    return summary, written


def check_outputs(out: Path, names: list[str], report: bool) -> None:
    """A WithmeError, before any work, when a file the analysis writes cannot be written:
    a folder where a file goes (``summary.csv``, ``report.html``, a figure, a tick table),
    a file where a folder goes (``figures``, ``sessions``), a read-only folder."""
    from withme.io.files import check_output_file, check_output_folder

    check_output_folder(out)
    check_output_folder(out / "sessions", "folder of tick tables")
    check_output_file(out / "summary.csv", "summary table")
    check_output_file(out / "study.csv", "study table")
    check_output_file(out / "session.json", "record of the run")
    from withme.report.html import figure_stem

    ticks: set[str] = set()
    for name in names:
        check_output_file(out / "sessions" / f"{figure_stem(name, ticks)}_ticks.csv",
                          "tick table")
    if report:
        check_output_file(out / "report.html", "report")
        check_output_folder(out / "figures", "figures folder")
        used: set[str] = set()
        for name in names:
            stem = figure_stem(name, used)
            for suffix in ("png", "svg"):
                check_output_file(out / "figures" / f"{stem}.{suffix}", "figure")


def session_warnings(results: list[Any]) -> list[str]:
    """The warnings given while reading the sessions, once more, per session (they were
    shown as they came, among the progress; this is the closing list)."""
    lines = []
    for result in results:
        for note in result.notes:
            if note.startswith("warning: "):
                lines.append(f"warning ({result.name}): {note.removeprefix('warning: ')}")
    return list(dict.fromkeys(lines))


def format_table(summary: StudySummary) -> str:
    """The summary as a plain-text table."""
    rows = [*summary.rows.items(), ("mean", summary.mean), ("sd", summary.sd)]
    head = ["session", "agree %", "kappa", "W coding %", "W robot %", "W no other %", "sliding r"]
    cols = ["agreement_pct", "kappa", "withmeness_truth_pct", "withmeness_robot_pct",
            "withmeness_robot_no_other_pct", "sliding_r"]
    lines = [head]
    for name, row in rows:
        cells = [name]
        for col in cols:
            v = row[col]
            digits = 2 if col in ("kappa", "sliding_r") else 1
            cells.append("" if math.isnan(v) else f"{v:.{digits}f}")
        lines.append(cells)
    widths = [max(len(r[i]) for r in lines) for i in range(len(head))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in lines)
