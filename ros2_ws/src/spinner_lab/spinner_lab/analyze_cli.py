"""``spinner-lab analyze DIR|CSV [--out DIR] [--authors-data]``: phase analysis of a run.

DIR|CSV: a session (directory, bag directory, .mcap), a ``spinner-lab simulate``
trajectory CSV, a ``spinner-lab track`` CSV or an authors' CSV. Prints one line per
record (mode, mean phase, drift rate, window) and, last, the output directory.
``--authors-data`` analyses the authors' experimental data: the given DataCollection
directory or CSV, or without a path the copy shipped with spinner_lab; each data set
goes to its own sub-directory of the output directory. ``--shadow`` runs the shadow simulation
instead (:mod:`spinner_lab.analysis.shadow`): per trial, the prediction from its first 60 s (and each
later revolution) against what happened, a line per trial, ``predicted N of M`` per data set, and
``shadow.yaml`` in the output directory.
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
        parser.add_argument("--shadow", action="store_true",
                            help="the shadow simulation: predict each trial from its first 60 s and each later "
                                 "revolution, against what happened (writes shadow.yaml)")

    def main(self, args: argparse.Namespace) -> int:
        from spinner_lab.analysis.analyze import analyze_authors_csv, analyze_authors_data, analyze_session
        from spinner_lab.analysis.authors_data import bundled_data_dir
        from spinner_lab.analysis.outputs import format_result

        path: Path | None = args.path
        if path is None and not args.authors_data:
            raise CliError("give a session directory or CSV to analyse (or --authors-data)")
        out = args.out or default_out_dir(path)
        if args.shadow:
            return _shadow(path, out, args)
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


def _shadow(path: Path | None, out: Path, args: argparse.Namespace) -> int:
    """``analyze --shadow``: print each trial's predicted and observed final mode and ``predicted N of M``."""
    from spinner_lab.analysis.authors_data import bundled_data_dir, is_authors_data_dir
    from spinner_lab.analysis.shadow import shadow_authors_data, shadow_session, write_shadow

    try:
        if args.authors_data or (path is not None and is_authors_data_dir(path) and not (path / "bag").is_dir()):
            source = path or bundled_data_dir()
            if not source.is_dir():
                raise ValueError(f"{source}: --shadow reads the authors' DataCollection directory, not one file")
            reports = shadow_authors_data(source)
        else:
            reports = {"": shadow_session(path, args.pair)}
    except (ValueError, FileNotFoundError) as exc:
        raise CliError(str(exc)) from None
    for name, report in reports.items():
        for line in report.lines():
            print(f"{name}: {line}" if name else line)
    print(write_shadow(out, reports))
    return 0
