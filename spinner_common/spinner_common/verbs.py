"""The ``spinner-lab`` verb base: what every package subclasses to add a sub-command.

A package adds a verb by subclassing :class:`Verb` and naming the class in its
``setup.py`` under the entry-point group :data:`ENTRY_POINT_GROUP`::

    entry_points={"spinner_lab.verbs": ["simulate = spinner_sim.cli:SimulateVerb"]}

so that no package imports another one's internals to extend the command line
(the way ros2cli gathers its verbs). The command that gathers them is
``spinner_lab.cli`` on the top floor.
"""

from __future__ import annotations

import argparse
import sys

ENTRY_POINT_GROUP = "spinner_lab.verbs"


class Verb:
    """One sub-command. Subclasses set ``help`` and implement the two methods."""

    help: str = ""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Add this verb's options to its sub-parser."""

    def main(self, args: argparse.Namespace) -> int:
        """Run the verb; return the process exit code."""
        raise NotImplementedError


class CliError(Exception):
    """A user-facing error: printed as one clear line, exit code 2, no traceback."""


def run_verb(verb_cls: type[Verb], argv: list[str]) -> int:
    """Parse ``argv`` for one verb and run it, as ``spinner-lab`` would (for tests and scripts)."""
    verb = verb_cls()
    parser = argparse.ArgumentParser(prog=f"spinner-lab {verb_cls.__name__}")
    verb.add_arguments(parser)
    try:
        return int(verb.main(parser.parse_args(argv)) or 0)
    except CliError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
