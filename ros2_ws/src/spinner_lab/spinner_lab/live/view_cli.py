"""``spinner-lab view SESSION``: a recorded session in Foxglove, scrubbed like a live run.

Serves the session's topics (and the camera JPEG with the detections drawn over it)
on a Foxglove WebSocket with playback control: play, pause, seek and rate from the
viewer's playback bar. Prints the URL to open, then serves until Ctrl-C.
"""

from __future__ import annotations

import argparse
import signal
import threading
from pathlib import Path

from spinner_common.verbs import CliError, Verb

from spinner_lab.live.view_spec import HOST, PORT


class ViewVerb(Verb):
    help = "Serve a recorded session to Foxglove with playback control (play, pause, seek, rate)."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("session", type=Path, help="session directory, bag directory or .mcap file")
        parser.add_argument("--host", default=HOST.default, help=f"address to bind (default {HOST.default}: "
                            "loopback, the server has no authentication)")
        parser.add_argument("--port", type=int, default=PORT.default, help=f"TCP port (default {PORT.default}; 0: any)")
        parser.add_argument("--rate", type=float, default=1.0, help="initial playback rate (default 1)")
        parser.add_argument("--play", action="store_true", help="start playing at once (default: paused at the start)")

    def main(self, args: argparse.Namespace) -> int:
        from spinner_lab.live.session_player import SessionPlayer

        problem = PORT.check(args.port)
        if problem:
            raise CliError(problem)
        if not args.rate > 0:
            raise CliError(f"--rate must be > 0, got {args.rate}")
        if not args.session.exists():
            raise CliError(f"{args.session}: no such session")
        try:
            player = SessionPlayer(args.session, host=args.host, port=args.port, rate=args.rate)
        except (ValueError, OSError, RuntimeError) as exc:
            raise CliError(f"{args.session}: {exc}") from None
        stop = threading.Event()
        old = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            if args.play:
                player.start_playing()
            duration_s = (player.end_ns - player.start_ns) / 1e9
            print(f"spinner-lab view: {args.session} ({duration_s:.1f} s, {len(player.view.offered())} channels) "
                  f"at {player.url} (Foxglove: Open connection > Foxglove WebSocket); Ctrl-C to stop", flush=True)
            player.serve(stop)
        finally:
            player.close()
            for s, handler in old.items():
                signal.signal(s, handler)
        return 0
