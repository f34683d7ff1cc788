"""The ``withme-cli`` directive: the command reference, generated at build time from the
argparse parsers of :func:`withme.cli.build_parser`, so that it cannot drift from the code.

One section per sub-command (``withme CMD``): its description (reStructuredText, as the
docstrings), the usage line as ``withme CMD --help`` prints it, and every argument group
with each option's help and default as the command line shows them."""

from __future__ import annotations

import argparse
from typing import Any

from docutils import nodes
from docutils.statemachine import StringList
from sphinx.application import Sphinx
from sphinx.util.docutils import SphinxDirective
from sphinx.util.nodes import nested_parse_with_titles


def _subcommands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _invocation(action: argparse.Action) -> str:
    """``--out FILE.csv``, ``-q, --quiet``, ``INPUT`` as the help shows them."""
    formatter = argparse.HelpFormatter("withme")
    return formatter._format_action_invocation(action)


class CliDirective(SphinxDirective):
    """``.. withme-cli::`` (in MyST: a ``{withme-cli}`` fence): the whole reference."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from withme.cli import build_parser
        from withme.cli.common import HelpFormatter

        parser = build_parser()
        out: list[nodes.Node] = []
        for name, sub in sorted(_subcommands(parser).items()):
            section = nodes.section(ids=[nodes.make_id(f"withme-{name}")], names=[f"withme {name}"])
            section += nodes.title(text=f"withme {name}")
            self.state.document.note_implicit_target(section, section)
            if sub.description:
                body = nodes.container()
                text = StringList(sub.description.splitlines(), source=f"withme {name} --help")
                nested_parse_with_titles(self.state, text, body)
                section += body.children
            usage = sub.format_usage().removeprefix("usage: ").strip()
            section += nodes.literal_block(usage, usage, language="text")
            formatter = HelpFormatter(f"withme {name}")
            for group in sub._action_groups:
                actions = [a for a in group._group_actions if a.help is not argparse.SUPPRESS]
                if not actions:
                    continue
                section += nodes.rubric(text=str(group.title))
                items = nodes.definition_list()
                for action in actions:
                    term = nodes.term()
                    term += nodes.literal(text=_invocation(action))
                    definition = nodes.definition()
                    definition += nodes.paragraph(text=formatter._expand_help(action)
                                                  if action.help else "")
                    items += nodes.definition_list_item("", term, definition)
                section += items
            out.append(section)
        return out


def setup(app: Sphinx) -> dict[str, Any]:
    app.add_directive("withme-cli", CliDirective)
    return {"version": "1", "parallel_read_safe": True}
