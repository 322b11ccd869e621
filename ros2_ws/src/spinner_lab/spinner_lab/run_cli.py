"""``spinner-lab run [run.yaml]``: one recorded lab run, every node its own process.

Reads and validates the run description (the shipped reference case without an
argument), creates the session directory, starts the recorder and the nodes with
their parameter files, shows progress in simulated (or wall) time, and stops
everything cleanly at the end, on Ctrl-C or SIGTERM, or as soon as any node dies
(naming it). Then the session analysis writes its plot into the session. The last
line printed is the session directory.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
from datetime import datetime
from pathlib import Path

import yaml
from spinner_common.checks import CheckOptions, CheckResult, format_table
from spinner_common.verbs import CliError, Verb

from spinner_lab import __version__
from spinner_lab.preflight import run_checks, session_devices
from spinner_lab.run_config import RunConfig, from_dict, load
from spinner_lab.run_nodes import process_specs, resolve_executables
from spinner_lab.supervisor import Supervisor

DRAIN_S = 1.0
"""Wall seconds between stopping one node and the next (sources first, recorder last), so the
last frames still get measured and recorded."""


def default_session_dir(cfg: RunConfig) -> Path:
    """``runs/<YYYYmmdd-HHMMSS>_<name>`` under the current directory."""
    return Path("runs") / f"{datetime.now().strftime('%Y%m%d-%H%M%S')}_{cfg.name}"


class ClockWatcher:
    """Reads the run's time: the `clock` topic in simulation, the wall clock on hardware."""

    def __init__(self, sim: bool) -> None:
        self.sim = sim
        self._t0_wall = time.monotonic()
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self._node = None
        if sim:
            import rclpy
            from rclpy.qos import QoSProfile, ReliabilityPolicy
            from rclpy.signals import SignalHandlerOptions
            from rosgraph_msgs.msg import Clock

            rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)  # the run handles signals
            self._node = rclpy.create_node("run_progress")
            qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
            self._node.create_subscription(Clock, "clock", self._on_clock, qos)

    def _on_clock(self, msg) -> None:
        ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        if self._first_ns is None:
            self._first_ns = ns
        self._last_ns = ns

    def elapsed_s(self) -> float | None:
        """Run time elapsed, s (None until the simulated clock has started)."""
        if not self.sim:
            return time.monotonic() - self._t0_wall
        import rclpy

        rclpy.spin_once(self._node, timeout_sec=0.1)
        if self._first_ns is None:
            return None
        return (self._last_ns - self._first_ns) / 1e9

    def close(self) -> None:
        """Release the ROS node, if any."""
        if self._node is not None:
            import rclpy

            self._node.destroy_node()
            rclpy.try_shutdown()


def _write_session_description(session: Path, cfg: RunConfig, preflight: list[CheckResult] | None = None) -> None:
    description = {"software_version": __version__, "python": sys.version.split()[0], "run": cfg.to_dict(),
                   **session_devices(cfg, preflight or [])}
    (session / "run.yaml").write_text(yaml.safe_dump(description, sort_keys=False))


def run_session(cfg: RunConfig, session: Path, start_timeout_s: float = 60.0,
                preflight: list[CheckResult] | None = None) -> int:
    """Run the whole session; 0 on a complete run, 1 if a node died or it was interrupted.

    ``preflight``: the rows of the checks run before (they name the devices the session records).
    """
    from tqdm import tqdm

    session.mkdir(parents=True, exist_ok=True)
    _write_session_description(session, cfg, preflight)
    specs = process_specs(cfg, session)
    supervisor = Supervisor(session / "logs")
    stop_reason: list[str] = []

    def on_signal(signum, _frame) -> None:
        stop_reason.append(f"stopped by {signal.Signals(signum).name}")

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    watcher = None
    status = 0
    total_s = cfg.settle_s + cfg.duration_s
    try:
        for spec in specs:
            supervisor.start(spec)
        watcher = ClockWatcher(sim=cfg.mode == "sim")
        started = time.monotonic()
        unit = "sim s" if cfg.mode == "sim" else "s"
        with tqdm(total=round(total_s, 1), unit=unit, desc=f"run {cfg.name}", file=sys.stderr, mininterval=0.5,
                  bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} {unit} [{elapsed}<{remaining}]") as bar:
            while not stop_reason:
                dead = supervisor.exited()
                if dead:
                    d = dead[0]
                    print(f"spinner-lab run: node '{d.name}' exited with code {d.returncode}; stopping the run.\n"
                          f"--- last lines of {session / 'logs' / (d.name + '.log')}:\n{d.log_tail}", file=sys.stderr)
                    status = 1
                    break
                elapsed = watcher.elapsed_s()
                if elapsed is None:
                    if time.monotonic() - started > start_timeout_s:
                        print(f"spinner-lab run: no simulated clock after {start_timeout_s:.0f} s; stopping.",
                              file=sys.stderr)
                        status = 1
                        break
                    continue
                bar.update(max(0.0, min(round(elapsed, 1), bar.total) - bar.n))
                if elapsed >= total_s:
                    break
                if cfg.mode != "sim":
                    time.sleep(0.2)
        if stop_reason:
            print(f"spinner-lab run: {stop_reason[0]}; stopping every node cleanly.", file=sys.stderr)
            status = 1
    finally:
        if watcher is not None:
            watcher.close()
        codes = supervisor.stop_all(drain_s=DRAIN_S)
        for s, handler in old.items():
            signal.signal(s, handler)
    bad = {n: c for n, c in codes.items() if c not in (0, -2, 130) and status == 0}
    if bad:
        print(f"spinner-lab run: nodes ended with errors at shutdown: {bad}", file=sys.stderr)
    return status


class RunVerb(Verb):
    help = "Run a recorded lab session (default: the simulated reference case); prints the session directory last."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("config", nargs="?", type=Path, help="run description YAML (default: shipped reference)")
        parser.add_argument("--out", type=Path, help="session directory (default: runs/<time>_<name>)")
        parser.add_argument("--duration-s", type=float, help="override the run's duration (simulated s in sim mode)")
        parser.add_argument("--no-analysis", action="store_true", help="skip the analysis after the run")
        parser.add_argument("--max-age-days", type=float, default=30.0,
                            help="hardware: oldest acceptable commissioning/calibration file (days)")

    def main(self, args: argparse.Namespace) -> int:
        try:
            cfg = load(args.config)
            if args.duration_s is not None:
                cfg = from_dict({**cfg.to_dict(), "duration_s": args.duration_s})
            session = args.out or default_session_dir(cfg)
            if session.exists() and any(session.iterdir()):
                raise CliError(f"session directory {session} exists and is not empty")
            resolve_executables(cfg)  # a missing executable fails before anything starts
        except (ValueError, FileNotFoundError) as exc:
            raise CliError(str(exc)) from None
        preflight = []
        if cfg.mode == "hardware":  # the rig's preflight first (spinner-lab check): nothing starts on a FAIL
            preflight = run_checks(cfg, CheckOptions(max_age_days=args.max_age_days))
            print(format_table(preflight), file=sys.stderr)
            failed = [r.item for r in preflight if not r.ok]
            if failed:
                print(f"spinner-lab run: preflight failed ({', '.join(failed)}); nothing started.", file=sys.stderr)
                return 1
        status = run_session(cfg, session, preflight=preflight)
        if status == 0 and not args.no_analysis:
            from spinner_lab.analysis.analyze import analyze_session

            try:
                analyze_session(session, out_dir=session / "analysis")
            except ValueError as exc:
                print(f"spinner-lab run: analysis failed: {exc}", file=sys.stderr)
                status = 1
        print(session)
        return status
