"""The session verbs: ``record``, ``replay``, ``info``, ``recover``.

``record`` and ``replay`` import rclpy only when they run, so ``info`` and
``recover`` work without a ROS environment.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from spinner_common.session_hooks import session_written
from spinner_common.verbs import CliError, Verb

from spinner_lab.session import format_info, recover, session_info
from spinner_lab.session_options import SESSION_PATH_HELP, add_player_arguments, add_recorder_arguments


class RecordVerb(Verb):
    help = "Record topics (default: all, discovered while running) into a rosbag2-compatible session."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        add_recorder_arguments(parser)

    def main(self, args: argparse.Namespace) -> int:
        from spinner_lab.recorder import run_recorder

        try:
            code = run_recorder(args, ["spinner-lab"])
        except (ValueError, FileExistsError) as exc:
            raise CliError(str(exc)) from exc
        print(args.out)
        return code


class ReplayVerb(Verb):
    help = "Publish a recorded session (directory or .mcap) with its recorded timing."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        add_player_arguments(parser)

    def main(self, args: argparse.Namespace) -> int:
        from spinner_lab.player import run_player

        try:
            return run_player(args, ["spinner-lab"])
        except (ValueError, FileNotFoundError) as exc:
            raise CliError(str(exc)) from exc


class InfoVerb(Verb):
    help = "Show a session's files, topics, types, counts, duration and run description."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("session", type=Path, help=SESSION_PATH_HELP)

    def main(self, args: argparse.Namespace) -> int:
        try:
            info = session_info(args.session)
        except (ValueError, FileNotFoundError) as exc:
            raise CliError(str(exc)) from exc
        print(format_info(info))
        return 0


class RecoverVerb(Verb):
    help = "Rewrite an interrupted session into a valid one and regenerate its metadata.yaml."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("session", type=Path, help=SESSION_PATH_HELP)
        parser.add_argument("--no-backup", action="store_true",
                            help="delete damaged originals instead of keeping them as *.damaged")

    def main(self, args: argparse.Namespace) -> int:
        try:
            result = recover(args.session, keep_backup=not args.no_backup)
        except (ValueError, FileNotFoundError, NotADirectoryError) as exc:
            raise CliError(str(exc)) from exc
        except OSError as exc:  # e.g. the disk is still full: the originals are left as they were
            raise CliError(f"{args.session}: recover failed ({exc.strerror or exc}); a damaged file is replaced "
                           f"only once its rewrite is complete, so nothing was lost: free some space (or copy "
                           f"the session elsewhere) and run recover again") from exc
        session_written(args.session)  # its catalogue row: complete now
        for warning in result.warnings:
            print(f"warning: {warning}", file=sys.stderr)
        rewritten = ", ".join(result.rewritten) or "none (every file was intact)"
        print(f"rewrote: {rewritten}; {result.metadata.message_count} messages in "
              f"{len(result.metadata.topics)} topics")
        print(args.session)
        return 0
