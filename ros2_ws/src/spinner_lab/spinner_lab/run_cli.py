"""``spinner-lab run [run.yaml]``: one recorded lab run, every node its own process.

Reads and validates the run description (the shipped reference case without an
argument), creates the session directory, starts the recorder and the nodes with
their parameter files, shows progress in simulated (or wall) time, and stops
everything cleanly at the end, on Ctrl-C or SIGTERM, or as soon as any node dies
(naming it). Then the session analysis writes its plot into the session. The last
line printed is the session directory.

The run owns its ROS graph (:mod:`spinner_lab.isolation`): it claims a domain before
anything starts (refusing, with the nodes named, one that another lab graph uses),
every node inherits it, and a foreign publisher on a recorded topic is flagged
while running (:mod:`spinner_lab.graph_watch`). A hardware run first runs the rig's
preflight (``spinner-lab check``; :mod:`spinner_lab.preflight`) and starts nothing on a
FAIL; the session's ``run.yaml`` names its devices and which were emulated. While it
runs, the interlocks (:mod:`spinner_lab.interlocks`: shaker FAULT, a spinner LOST too
long, a foreign publisher, the disk nearly full) stop the drive and the run and say why
(``interlock.yaml``). Exit status: 0 a complete run, 1 an incomplete one (a node died, a
signal, no clock, a failed preflight), 2 refused before starting, 3 complete but a node
outside the run published on a recorded topic, 4 stopped by an interlock.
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
from spinner_lab.interlocks import Interlocks
from spinner_lab.isolation import DomainClaim, RunGraph, choose_graph, ros_environment, write_graph_record
from spinner_lab.preflight import run_checks, session_devices
from spinner_lab.run_config import RunConfig, from_dict, load
from spinner_lab.run_nodes import process_specs, resolve_executables
from spinner_lab.supervisor import Supervisor

DRAIN_S = 1.0
"""Wall seconds between stopping one node and the next (sources first, recorder last), so the
last frames still get measured and recorded: on hardware, and in simulation when the recorder's
progress did not show everything recorded (the recorder itself also takes what was delivered to it
before it stops, ``spinner_lab.recorder.drain``)."""

RECORDED_TIMEOUT_S = 5.0
"""Wall seconds a simulated run, its clock held at the end, waits for its recorder to have written
everything before it stops the nodes anyway (with the fixed drains)."""

EXIT_INCOMPLETE = 1
EXIT_FOREIGN_PUBLISHERS = 3
EXIT_INTERLOCK = 4


def default_session_dir(cfg: RunConfig) -> Path:
    """``runs/<YYYYmmdd-HHMMSS>_<name>`` under the current directory."""
    return Path("runs") / f"{datetime.now().strftime('%Y%m%d-%H%M%S')}_{cfg.name}"


def create_unique_dir(path: Path) -> Path:
    """Create ``path``, or ``path_2``, ``path_3``, ... if taken (two runs started in the same second)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    for n in range(1, 1000):
        candidate = path if n == 1 else path.with_name(f"{path.name}_{n}")
        try:
            candidate.mkdir()
            return candidate
        except FileExistsError:
            continue
    raise CliError(f"cannot create a session directory next to {path}")


def sim_param(cfg: RunConfig, name: str):
    """The simulator's parameter ``name`` in this run: the description's, else the node's default."""
    from spinner_sim.node_params import PARAMS

    return cfg.sim_params.get(name, next(p.default for p in PARAMS if p.name == name))


def claim_run_graph(cfg: RunConfig, note: str) -> tuple[RunGraph, DomainClaim]:
    """Choose and claim the run's ROS domain, probing it over DDS (GraphBusy if it cannot be used)."""
    from spinner_lab.graph_watch import probe_domain

    return choose_graph(cfg.ros, cfg.mode, probe_domain, note)


def _write_session_description(session: Path, cfg: RunConfig, graph: RunGraph | None = None,
                               preflight: list[CheckResult] | None = None) -> None:
    description = {"software_version": __version__, "python": sys.version.split()[0], "run": cfg.to_dict(),
                   **session_devices(cfg, preflight or [])}
    if graph is not None:
        description["ros_graph"] = graph.to_dict()  # the domain used (also in graph.yaml)
    (session / "run.yaml").write_text(yaml.safe_dump(description, sort_keys=False))


def run_session(cfg: RunConfig, session: Path, start_timeout_s: float = 60.0, graph: RunGraph | None = None,
                preflight: list[CheckResult] | None = None) -> int:
    """Run the whole session on ``graph`` (claimed here if None); the exit status (module doc).

    ``preflight``: the rows of the checks run before (they name the devices the session records).
    """
    claim = None
    if graph is None:
        graph, claim = claim_run_graph(cfg, str(session))
    try:
        with ros_environment(graph):
            return _run_on_graph(cfg, session, graph, start_timeout_s, preflight or [])
    finally:
        if claim is not None:
            claim.release()


def _run_on_graph(cfg: RunConfig, session: Path, graph: RunGraph, start_timeout_s: float,
                  preflight: list[CheckResult]) -> int:
    from tqdm import tqdm

    from spinner_lab.graph_watch import MONITOR_NODE, RunMonitor
    from spinner_lab.run_interlocks import InterlockWatch, write_trip

    session.mkdir(parents=True, exist_ok=True)
    _write_session_description(session, cfg, graph, preflight)
    total_s = cfg.settle_s + cfg.duration_s
    specs = process_specs(cfg, session, hold_at_s=total_s if cfg.mode == "sim" else 0.0)
    run_nodes = [spec.name for spec in specs]
    node_names = [f"/{name}" for name in [*run_nodes, MONITOR_NODE]]
    write_graph_record(session, graph, node_names)
    print(f"spinner-lab run: {graph.describe()}", file=sys.stderr)
    if graph.others_seen:
        print(f"spinner-lab run: note: already on the domain (not lab nodes): {', '.join(graph.others_seen)}",
              file=sys.stderr)
    supervisor = Supervisor(session / "logs")
    stop_reason: list[str] = []

    def on_signal(signum, _frame) -> None:
        stop_reason.append(f"stopped by {signal.Signals(signum).name}")

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    watcher = None
    status = 0
    drain_s = DRAIN_S
    # progress counts from the clock's first message, one step after its zero: the held clock shows total_s - step
    end_tolerance_s = 1e-6 + (sim_param(cfg, "clock_step_s") if cfg.mode == "sim" else 0.0)
    try:
        # the supervisor's node first: its discovery overlaps the nodes' start-up, so that it sees the clock's start
        watcher = RunMonitor(graph, cfg.mode == "sim", run_nodes, cfg.record.records)
        for spec in specs:
            supervisor.start(spec)
        started = time.monotonic()
        locks = InterlockWatch(watcher.node, Interlocks(cfg.interlocks), started)
        unit = "sim s" if cfg.mode == "sim" else "s"
        with tqdm(total=round(total_s, 1), unit=unit, desc=f"run {cfg.name}", file=sys.stderr, mininterval=0.5,
                  bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} {unit} [{elapsed}<{remaining}]") as bar:
            while not stop_reason:
                dead = supervisor.exited()
                if dead:
                    d = dead[0]
                    print(f"spinner-lab run: node '{d.name}' exited with code {d.returncode}; stopping the run.\n"
                          f"--- last lines of {session / 'logs' / (d.name + '.log')}:\n{d.log_tail}", file=sys.stderr)
                    if d.name == "recorder":
                        print(f"spinner-lab run: `spinner-lab recover {session / 'bag'}` keeps what was written",
                              file=sys.stderr)
                    status = EXIT_INCOMPLETE
                    break
                elapsed = watcher.elapsed_s()
                for f in watcher.new_foreign():
                    bar.write(f"spinner-lab run: WARNING: a node that is not part of the run is on its graph: "
                              f"{f.describe()}", file=sys.stderr)
                    write_graph_record(session, graph, node_names, watcher.foreign(), sorted(watcher.foreign_nodes))
                    locks.interlocks.on_foreign_publisher(f.describe(), time.monotonic() - started)
                locks.check_disk(session)
                trip = locks.interlocks.tripped
                if trip is not None:
                    answer, at_zero = locks.stop_drive(watcher.elapsed_s)
                    write_trip(session, trip, answer, at_zero)
                    bar.write(f"spinner-lab run: INTERLOCK {trip.name}: {trip.reason}; shaker/stop: {answer}"
                              f"{' (drive at zero)' if at_zero else ''}; stopping the run.", file=sys.stderr)
                    status = EXIT_INTERLOCK
                    break
                if elapsed is None:
                    if time.monotonic() - started > start_timeout_s:
                        print(f"spinner-lab run: no {'simulated clock' if cfg.mode == 'sim' else 'shaker state'} "
                              f"after {start_timeout_s:.0f} s; stopping.",
                              file=sys.stderr)
                        status = EXIT_INCOMPLETE
                        break
                    continue
                bar.update(max(0.0, min(round(elapsed, 1), bar.total) - bar.n))
                if elapsed >= total_s - end_tolerance_s:
                    # simulation: the clock holds at the end; stop once all of it is recorded, not after fixed waits
                    if cfg.mode == "sim" and watcher.wait_recorded(RECORDED_TIMEOUT_S):
                        drain_s = 0.0
                    break
        if stop_reason:
            print(f"spinner-lab run: {stop_reason[0]}; stopping every node cleanly.", file=sys.stderr)
            status = EXIT_INCOMPLETE
    finally:
        if watcher is not None:
            watcher.stopping = True  # the shaker keeps its heartbeat until it is stopped
        codes = supervisor.stop_all(drain_s=drain_s)
        if watcher is not None:
            watcher.close()
            write_graph_record(session, graph, node_names, watcher.foreign(), sorted(watcher.foreign_nodes))
        for s, handler in old.items():
            signal.signal(s, handler)
    bad = {n: c for n, c in codes.items() if c not in (0, -2, 130) and status == 0}
    if bad:
        print(f"spinner-lab run: nodes ended with errors at shutdown: {bad}", file=sys.stderr)
    foreign = watcher.foreign() if watcher is not None else []
    if foreign:
        print(f"spinner-lab run: the graph was not the run's own: {'; '.join(f.describe() for f in foreign)} "
              f"(see {session / 'graph.yaml'})", file=sys.stderr)
        if status == 0:
            status = EXIT_FOREIGN_PUBLISHERS
    return status


class RunVerb(Verb):
    help = "Run a recorded lab session (default: the simulated reference case); prints the session directory last."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("config", nargs="?", type=Path, help="run description YAML (default: shipped reference)")
        parser.add_argument("--out", type=Path, help="session directory (default: runs/<time>_<name>)")
        parser.add_argument("--duration-s", type=float, help="override the run's duration (simulated s in sim mode)")
        parser.add_argument("--no-analysis", action="store_true", help="skip the analysis after the run")
        parser.add_argument("--view", action="store_true", help="also serve the live Foxglove view (prints its URL)")
        parser.add_argument("--max-age-days", type=float, default=30.0,
                            help="hardware: oldest acceptable commissioning/calibration file (days)")

    def main(self, args: argparse.Namespace) -> int:
        try:
            cfg = load(args.config)
            if args.duration_s is not None:
                cfg = from_dict({**cfg.to_dict(), "duration_s": args.duration_s})
            if args.view:
                cfg = from_dict({**cfg.to_dict(), "view": {**cfg.to_dict()["view"], "enabled": True}})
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
                return EXIT_INCOMPLETE
        try:
            graph, claim = claim_run_graph(cfg, str(session))  # GraphBusy names what is in the way
        except ValueError as exc:  # GraphBusy is a ValueError
            raise CliError(str(exc)) from None
        if cfg.view.enabled:
            print(f"spinner-lab run: live view at {cfg.view.url} (Foxglove: Open connection > Foxglove WebSocket)",
                  flush=True)
        try:
            session = session if args.out else create_unique_dir(session)
            status = run_session(cfg, session, graph=graph, preflight=preflight)
        finally:
            claim.release()
        if status in (0, EXIT_FOREIGN_PUBLISHERS) and not args.no_analysis:
            from spinner_lab.analysis.analyze import analyze_session
            from spinner_lab.report import write_report

            try:
                analyze_session(session, out_dir=session / "analysis")
                write_report(session / "analysis")
            except ValueError as exc:
                print(f"spinner-lab run: analysis failed: {exc}", file=sys.stderr)
                status = 1
        print(session)
        return status
