"""The ``spinner-lab`` command: one command, verbs contributed by packages.

A package adds a verb by subclassing :class:`Verb` and naming the class in its
``setup.py`` under the entry-point group ``spinner_lab.verbs``::

    entry_points={"spinner_lab.verbs": ["simulate = spinner_sim.cli:SimulateVerb"]}

so that no package imports another one's internals to extend the command line
(the way ros2cli gathers its verbs).
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import entry_points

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


def _broken_verb(name: str, exc: BaseException) -> type[Verb]:
    """A stand-in for a verb whose module failed to import: says why when used."""

    class BrokenVerb(Verb):
        help = f"(unavailable: {exc.__class__.__name__})"

        def main(self, args: argparse.Namespace) -> int:
            raise CliError(f"the '{name}' verb could not be loaded: {exc}")

    return BrokenVerb


def discover_verbs() -> dict[str, type[Verb]]:
    """Load every verb registered in the entry-point group, by name.

    A verb whose package fails to import does not take the others down: it is
    listed as unavailable and explains itself when called.
    """
    verbs: dict[str, type[Verb]] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in verbs:
            continue
        try:
            verbs[ep.name] = ep.load()
        except Exception as exc:  # reported to the user when the verb is used
            verbs[ep.name] = _broken_verb(ep.name, exc)
    return dict(sorted(verbs.items()))


def build_parser(verbs: dict[str, type[Verb]]) -> tuple[argparse.ArgumentParser, dict[str, Verb]]:
    """The top-level parser with one sub-parser per verb."""
    parser = argparse.ArgumentParser(
        prog="spinner-lab", description="Capillary-spinner lab: simulate, track, control, record, analyse."
    )
    sub = parser.add_subparsers(dest="verb", metavar="VERB")
    instances: dict[str, Verb] = {}
    for name, cls in verbs.items():
        verb = cls()
        verb.add_arguments(sub.add_parser(name, help=verb.help, description=verb.help))
        instances[name] = verb
    return parser, instances


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``spinner-lab`` console script."""
    parser, verbs = build_parser(discover_verbs())
    args = parser.parse_args(argv)
    if not args.verb:
        parser.print_help()
        return 2
    try:
        return int(verbs[args.verb].main(args) or 0)
    except CliError as exc:
        print(f"spinner-lab {args.verb}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"spinner-lab {args.verb}: interrupted", file=sys.stderr)
        return 130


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


if __name__ == "__main__":
    sys.exit(main())
