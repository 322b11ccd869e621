"""The ``spinner-lab`` command: gathers the verbs every package registers.

Verbs subclass :class:`spinner_common.verbs.Verb` and are found through the
``spinner_lab.verbs`` entry-point group, the way ros2cli gathers its verbs.
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import entry_points

from spinner_common.verbs import ENTRY_POINT_GROUP, CliError, Verb


def _broken_verb(name: str, exc: BaseException) -> type[Verb]:
    """A stand-in for a verb whose module failed to import: says why when used."""

    class BrokenVerb(Verb):
        help = f"(unavailable: {exc.__class__.__name__})"

        def main(self, args: argparse.Namespace) -> int:
            raise CliError(f"the '{name}' verb could not be loaded: {exc}")

    return BrokenVerb


def discover_verbs(only: str | None = None) -> dict[str, type[Verb]]:
    """Load every verb registered in the entry-point group (or just the one named ``only``), by name.

    A verb whose package fails to import does not take the others down: it is
    listed as unavailable and explains itself when called.
    """
    verbs: dict[str, type[Verb]] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name in verbs or (only is not None and ep.name != only):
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
    """Entry point of the ``spinner-lab`` console script.

    ``spinner-lab VERB ...`` imports only that verb's package (a quick answer, e.g. a refused
    run description within a second); anything else (help, an unknown verb) loads them all.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    chosen = discover_verbs(only=argv[0]) if argv and not argv[0].startswith("-") else {}
    parser, verbs = build_parser(chosen or discover_verbs())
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


if __name__ == "__main__":
    sys.exit(main())
