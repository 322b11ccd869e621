"""``spinner-lab analyze DIR|CSV [--out DIR] [--authors-data]``: phase analysis of a run.

DIR|CSV: a session (directory, bag directory, .mcap), a ``spinner-lab simulate``
trajectory CSV, a ``spinner-lab track`` CSV or an authors' CSV. Prints one line per
record (mode, mean phase, drift rate, window) and, last, the output directory.
``--authors-data`` analyses the authors' experimental data: the given DataCollection
directory or CSV, or without a path the copy shipped with spinner_lab; each data set
goes to its own sub-directory of the output directory.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from spinner_common.session_hooks import session_written
from spinner_common.verbs import CliError, Verb


def default_out_dir(path: Path | None) -> Path:
    """``<session>/analysis`` for a directory, ``<stem>_analysis`` beside a file."""
    if path is None:
        return Path("authors_data_analysis")
    return path / "analysis" if path.is_dir() else path.with_name(f"{path.stem}_analysis")


def _pair(text: str) -> tuple[int, int]:
    """``I,J`` -> (I, J): two different positive spinner ids."""
    try:
        i, j = (int(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--pair: expected two ids 'I,J', got {text!r}") from None
    if i == j or min(i, j) < 1:
        raise argparse.ArgumentTypeError(f"--pair: two different ids >= 1, got {text!r}")
    return i, j


class AnalyzeVerb(Verb):
    help = "Phase difference, one-revolution mean, mean phase and classification of a session or CSV, with plots."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("path", type=Path, nargs="?",
                            help="session directory, bag directory, .mcap, spinner-lab simulate CSV, "
                                 "spinner-lab track CSV or authors' CSV")
        parser.add_argument("--out", type=Path, help="output directory (default: <session>/analysis, "
                                                     "or <csv stem>_analysis beside a CSV)")
        parser.add_argument("--pair", type=_pair, metavar="I,J",
                            help="spinner ids to analyse, phi = theta_J - theta_I (default 1,2 of a simulate CSV, "
                                 "else the two seen most)")
        parser.add_argument("--authors-data", action="store_true",
                            help="analyse the authors' experimental data (PATH, or the copy shipped with spinner_lab)")

    def main(self, args: argparse.Namespace) -> int:
        from spinner_lab.analysis.analyze import analyze_authors_csv, analyze_authors_data, analyze_session
        from spinner_lab.analysis.authors_data import bundled_data_dir
        from spinner_lab.analysis.outputs import format_result

        path: Path | None = args.path
        if path is None and not args.authors_data:
            raise CliError("give a session directory or CSV to analyse (or --authors-data)")
        out = args.out or default_out_dir(path)
        try:
            if args.authors_data:
                source = path or bundled_data_dir()
                if source.is_file():
                    results = {source.stem: analyze_authors_csv(source, out)}
                else:
                    results = analyze_authors_data(source, out)
            else:
                results = {"": analyze_session(path, out, pair=args.pair)}
                session_written(path)  # a session's catalogue row follows its new analysis (no-op for a CSV)
        except (ValueError, FileNotFoundError) as exc:
            raise CliError(str(exc)) from None
        for name, result in results.items():
            for line in format_result(result):
                print(f"{name}: {line}" if name else line)
        print(out)
        return 0
