"""Command-line options of the recorder and the player (ROS-free, so that building the
``spinner-lab`` parser does not import rclpy)."""

from __future__ import annotations

import argparse
from pathlib import Path

from spinner_lab.session.mcap_io import DEFAULT_ZSTD_LEVEL

SESSION_PATH_HELP = "session directory (as `spinner-lab run` prints it), its bag directory, or a .mcap file"


def add_recorder_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``spinner-lab record`` and of the ``recorder`` console script."""
    parser.add_argument("--out", required=True, type=Path, help="session directory to create")
    parser.add_argument("--topics", nargs="+", default=[], metavar="TOPIC",
                        help="topics to record (default: every topic, discovered while running)")
    parser.add_argument("--exclude", nargs="+", default=[], metavar="REGEX",
                        help="do not record topics matching any REGEX (re.search)")
    parser.add_argument("--duration-s", type=float, default=0.0, help="stop after this long (0 = until Ctrl-C)")
    parser.add_argument("--max-file-size-mb", type=float, default=0.0, help="split files at this size (0 = never)")
    parser.add_argument("--max-file-duration-s", type=float, default=0.0, help="split files at this age")
    parser.add_argument("--depth", type=int, default=1000, help="subscription queue depth (messages)")
    parser.add_argument("--max-queue-s", type=float, default=0.5,
                        help="longest wait of a message for the disk: older ones are dropped (counted per topic) "
                             "instead of buffered; a SIGKILL loses at most about this plus --flush-interval-s "
                             "(and the writing of one chunk) of what was received")
    parser.add_argument("--max-queue-mb", type=float, default=1024.0,
                        help="memory cap of the writer queue (drops beyond it as well)")
    parser.add_argument("--flush-interval-s", type=float, default=0.5, help="longest time between flushes")
    parser.add_argument("--discovery-period-s", type=float, default=0.1, help="graph poll period, s")
    parser.add_argument("--compression", choices=("zstd", "none"), default="zstd", help="MCAP chunk compression")
    parser.add_argument("--zstd-level", type=int, default=DEFAULT_ZSTD_LEVEL, choices=range(-7, 23), metavar="LEVEL",
                        help="zstd level, -7..22 (default %(default)s: fast; higher levels give slightly smaller "
                             "files for much more CPU, and drop data when the compressor cannot keep up)")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="log time from /clock (sets the use_sim_time parameter)")
    parser.add_argument("--run-description", type=Path, default=None,
                        help="YAML file stored in the session as the run description")


def add_player_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``spinner-lab replay`` and of the ``player`` console script."""
    parser.add_argument("session", type=Path, help=SESSION_PATH_HELP)
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    parser.add_argument("--loop", action="store_true", help="play again from the start at the end")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="SECONDS",
                        help="skip this much of the recording")
    parser.add_argument("--topics", nargs="+", default=[], metavar="TOPIC", help="only these topics")
    parser.add_argument("--exclude", nargs="+", default=[], metavar="TOPIC", help="not these topics")
    parser.add_argument("--remap", nargs="+", default=[], metavar="FROM:=TO", help="publish FROM on TO")
    parser.add_argument("--clock", type=float, default=0.0, metavar="HZ",
                        help="publish the playback time on /clock at this rate (0 = off)")
    parser.add_argument("--delay-s", type=float, default=0.5,
                        help="wait this long after creating publishers (discovery) before playing")
    parser.add_argument("--wait-for-subscribers", type=float, default=0.0, metavar="SECONDS",
                        help="before playing, wait up to this long until every topic has a subscriber (then 1 s "
                        "more, for the subscribers' side to match)")
    parser.add_argument("--start-paused", action="store_true", help="wait for ~/resume before playing")
