"""The study analysis stage: session folders -> the paper's measures, as CSV tables, a
record of the run and an HTML report (what ``withme analyze`` and a batch's analysis run).

:func:`analyze_folders` reads each folder (:func:`withme.io.session.load_people`), measures
each person (:func:`withme.evaluation.study.analyze_session`), summarises across sessions
and writes ``summary.csv``, ``study.csv``, ``phases.csv``, ``confusion.csv``, the tick tables
in ``sessions/``, ``session.json`` and (unless ``report=False``) ``report.html`` with its
figures; :func:`check_outputs` refuses, before any work, a file it could not write.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from withme.errors import ConfigurationError

if TYPE_CHECKING:
    from withme.data.config import StudyConfig
    from withme.evaluation.study import StudySummary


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
    from withme.io.files import left_out_counts, make_folder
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
    from withme.report.html import figure_stem, result_name

    started = now()
    names = [f.resolve().name for f in folders]
    dupes = sorted({n for n in names if names.count(n) > 1})
    if dupes:
        raise ConfigurationError(f"Several session folders have the same name: {', '.join(dupes)}.")
    from withme.io.manifest import RESERVED_NAMES

    reserved = [str(f) for f, n in zip(folders, names, strict=True)
                if n.casefold() in RESERVED_NAMES]
    if reserved:
        raise ConfigurationError(
            f"{', '.join(reserved)}: a session folder may not be named like an "
            "aggregate row of summary.csv (mean, sd): rename it."
        )
    check_outputs(out, names, report)  # every file it will write, before any work
    make_folder(out)
    make_folder(out / "sessions")
    results = []
    used: set[str] = set()
    bar = progress_bar(folders, label="sessions", unit="session", show=progress)
    left_out: list[dict[str, Any]] = []  # rows the readers left out, for session.json
    for folder in folders:
        bar.set_postfix_str(folder.name)
        with left_out_counts() as counts:
            session = load_people(folder, config, strict=strict)
        left_out.extend(counts)
        several = len(session.persons) > 1
        for data in session.people():
            result = analyze_session(data, config)
            stem = figure_stem(result_name(result, several), used)
            write_ticks(out / "sessions" / f"{stem}_ticks.csv", result)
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
        "started": started, "ended": now(), **({"left_out": left_out} if left_out else {})}))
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
