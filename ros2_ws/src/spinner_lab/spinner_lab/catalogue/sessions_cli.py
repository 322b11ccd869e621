"""``spinner-lab sessions [ROOT]``: list the sessions and plan steps catalogued under ROOT, newest first.

``--where EXPR`` (SQL on the catalogue's column names, e.g. ``"frequency_hz = 90 and mode =
'anti-phase'"``), ``--columns a,b,...`` (or ``all``), ``--csv`` / ``--json`` for scripts, ``--rebuild``
(re-index from the directories first), ``--html FILE`` (the index page, its path printed last). The
listing is on stdout, every notice on stderr; paths are relative to ROOT. Exit 2 for a bad ROOT,
column or ``--where`` (the message names the columns).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import sys
from pathlib import Path
from typing import Any

from spinner_common.verbs import CliError, Verb

from .schema import COLUMN_NAMES, COLUMNS, DEFAULT_COLUMNS
from .store import QueryError, catalogue_path, notice, query, rebuild

PAGE_COLUMNS = ("kind", "path", "report", "attempt", "result_json")
"""What the index page needs besides the columns shown."""


def _text(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else "nan"
    return str(value)


def format_table(rows: list[dict[str, Any]], columns: list[str]) -> str:
    """An aligned plain-text table."""
    cells = [columns, *[[_text(r[c]) for c in columns] for r in rows]]
    widths = [max(len(line[i]) for line in cells) for i in range(len(columns))]
    return "\n".join("  ".join(v.ljust(w) for v, w in zip(line, widths, strict=True)).rstrip() for line in cells)


def columns_description() -> str:
    return "\n".join(f"  {c.name:<20} {c.about}" for c in COLUMNS)


class SessionsVerb(Verb):
    help = "List the sessions and plan steps under ROOT from its catalogue (query, CSV/JSON, HTML index page)."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.formatter_class = argparse.RawDescriptionHelpFormatter
        parser.epilog = "columns:\n" + columns_description()
        parser.add_argument("root", nargs="?", type=Path, default=Path("."),
                            help="the directory holding the sessions and catalogue.sqlite (default: .)")
        parser.add_argument("--where", help="SQL condition on the columns, e.g. \"mode = 'anti-phase'\"")
        parser.add_argument("--columns",
                            help=f"comma-separated columns, or 'all' (default: {','.join(DEFAULT_COLUMNS)})")
        fmt = parser.add_mutually_exclusive_group()
        fmt.add_argument("--csv", action="store_true", help="CSV on stdout")
        fmt.add_argument("--json", action="store_true", help="a JSON list of objects on stdout")
        fmt.add_argument("--html", type=Path, metavar="FILE", help="write the index page FILE (prints its path)")
        parser.add_argument("--rebuild", action="store_true",
                            help="re-index ROOT from its session directories first")

    def main(self, args: argparse.Namespace) -> int:
        root: Path = args.root
        if not root.is_dir():
            raise CliError(f"ROOT {root}: no such directory")
        if args.columns is None:
            columns = list(DEFAULT_COLUMNS)
        elif args.columns.strip() == "all":
            columns = list(COLUMN_NAMES)
        else:
            columns = args.columns.split(",")
        if args.rebuild:
            found = rebuild(root)
            notice(f"rebuilt {catalogue_path(root)}: {len(found.sessions)} sessions, "
                   f"{sum(map(len, found.plans.values()))} plan steps")
        wanted = list(dict.fromkeys([*columns, *PAGE_COLUMNS])) if args.html else columns
        try:
            rows = query(root, wanted, args.where)
        except QueryError as exc:
            raise CliError(str(exc)) from None
        columns = [c.strip() for c in columns if c.strip()]
        try:
            self._print(args, root, rows, columns)
        except BrokenPipeError:  # e.g. `| head`: the reader has what it wanted
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0

    @staticmethod
    def _print(args: argparse.Namespace, root: Path, rows: list[dict[str, Any]], columns: list[str]) -> None:
        if args.html:
            from .index_page import write_index_page

            print(write_index_page(root, rows, columns, args.html))
        elif args.csv:
            writer = csv.writer(sys.stdout, lineterminator="\n")
            writer.writerow(columns)
            writer.writerows([["" if r[c] is None else r[c] for c in columns] for r in rows])
        elif args.json:
            print(json.dumps([{c: r[c] for c in columns} for r in rows], indent=1))
        else:
            print(format_table(rows, columns))
            notice(f"{len(rows)} entries in {catalogue_path(root)}")
