"""``spinner-lab plan PLAN.yaml [--out DIR] [--resume DIR]``: run an experiment plan, print its directory last.

The plan is validated whole before anything starts (every problem at once, exit 2). The
plan's graph is started once, like a run (``run_nodes.process_specs`` + ``Supervisor``, in
``DIR/attempt_<n>``, recorded) on a ROS domain of its own (claimed like a run's,
:mod:`spinner_lab.isolation`, recorded in the attempt's ``graph.yaml``), with the run's monitor
sending the shaker its heartbeat and watching the graph, and the shaker waiting for the plan's
set points; then a
bluesky RunEngine drives it step by step (``plan_steps``) through ophyd-async devices
(``devices``). ``DIR`` holds ``plan.yaml``, ``results.csv`` (one row per finished step),
``events.jsonl`` (every bluesky document) and the attempts' sessions (each with its recording,
which has the ``plan/events`` topic marking every step). ``--resume DIR`` starts a new attempt
and skips the steps ``results.csv`` already holds. Exit 0 when every step is done, 1 when the
plan stopped early (Ctrl-C, SIGTERM, a node died, a suspender's limit, a step failed).
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import signal
import subprocess
import sys
import threading
import time
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING

import yaml
from spinner_common.params import ConfigError
from spinner_common.session_hooks import session_written
from spinner_common.verbs import CliError, Verb

from spinner_lab.isolation import RunGraph, ros_environment, write_graph_record
from spinner_lab.plans import plan_file
from spinner_lab.plans.plan_file import PlanConfig
from spinner_lab.run_cli import DRAIN_S, _write_session_description, claim_run_graph
from spinner_lab.run_nodes import process_specs, resolve_executables
from spinner_lab.supervisor import Supervisor

if TYPE_CHECKING:
    from spinner_lab.graph_watch import RunMonitor

PLAN_NODE = "plan"
"""The plan's own node (:class:`RosLink`): part of the graph, like the run's nodes."""

START_TIMEOUT_S = 60.0
"""Wall seconds the graph has to show a shaker state and a pair state."""


def default_plan_dir(cfg: PlanConfig) -> Path:
    """``plans/<YYYYmmdd-HHMMSS>_<name>`` under the current directory."""
    return Path("plans") / f"{datetime.now().strftime('%Y%m%d-%H%M%S')}_{cfg.name}"


def next_attempt(plan_dir: Path) -> Path:
    """``plan_dir/attempt_<n>`` for the first n not used yet."""
    n = 1
    while (plan_dir / f"attempt_{n}").exists():
        n += 1
    return plan_dir / f"attempt_{n}"


class PlanRunner:
    """Starts the graph, runs the plan on a RunEngine, stops everything; stop reasons are collected."""

    def __init__(self, cfg: PlanConfig, plan_dir: Path) -> None:
        self.cfg = cfg
        self.plan_dir = plan_dir
        self.stop_reasons: list[str] = []
        self.RE = None

    def request_stop(self, reason: str) -> None:
        """Stop the plan as soon as possible (thread- and signal-safe)."""
        self.stop_reasons.append(reason)
        if self.RE is not None and self.RE.state == "running":
            self.RE.request_pause(defer=False)

    def _watch(self, supervisor: Supervisor, monitor: RunMonitor, stop: threading.Event) -> None:
        """The plan's supervising loop: keeps the monitor (heartbeat, graph watch) alive, stops on a dead node."""
        while not stop.is_set():
            monitor.elapsed_s(timeout_s=0.1)
            for f in monitor.new_foreign():
                print(f"spinner-lab plan: WARNING: a node that is not part of the plan is on its graph: "
                      f"{f.describe()}", file=sys.stderr)
            dead = supervisor.exited()
            if dead and not monitor.stopping:  # stopping: the plan's teardown stops them
                d = dead[0]
                self.request_stop(f"node '{d.name}' exited with code {d.returncode}:\n{d.log_tail}")
                return

    def run(self) -> int:
        """Run the plan on a ROS domain of its own; 0 when every step is done."""
        session = next_attempt(self.plan_dir)
        session.mkdir(parents=True)
        try:
            graph, claim = claim_run_graph(self.cfg.run, str(session))
        except ValueError as exc:  # GraphBusy: what is in the way is named
            print(f"spinner-lab plan: stopped: {exc}", file=sys.stderr)
            return 1
        try:
            with ros_environment(graph):
                return self._run_on_graph(session, graph)
        finally:
            claim.release()

    def _run_on_graph(self, session: Path, graph: RunGraph) -> int:
        from bluesky import RunEngine
        from bluesky.run_engine import call_in_bluesky_event_loop

        from spinner_lab.graph_watch import MONITOR_NODE, RunMonitor
        from spinner_lab.plans import devices as D
        from spinner_lab.plans.outputs import EventStream, Progress, ResultsTable, finished_labels, live_table
        from spinner_lab.plans.plan_steps import PlanDevices, plan
        from spinner_lab.plans.ros_link import RosLink
        from spinner_lab.plans.suspenders import install_suspenders

        cfg = self.cfg
        done = finished_labels(self.plan_dir / "results.csv")
        run = dataclasses.replace(cfg.run, shaker_params={**cfg.run.shaker_params, "autostart": False,
                                                          "autostart_on_heartbeat": False})  # the plan sets the drive
        _write_session_description(session, run, graph)
        specs = process_specs(run, session)
        run_nodes = [spec.name for spec in specs] + [PLAN_NODE]
        node_names = [f"/{name}" for name in [*run_nodes, MONITOR_NODE]]
        write_graph_record(session, graph, node_names)
        print(f"spinner-lab plan: {graph.describe()}", file=sys.stderr)
        supervisor = Supervisor(session / "logs")
        old = {s: signal.signal(s, lambda signum, _f: self.request_stop(f"stopped by {signal.Signals(signum).name}"))
               for s in (signal.SIGINT, signal.SIGTERM)}
        watch_stop = threading.Event()
        link = events = progress = pumping = monitor = None
        status = 1
        try:
            for spec in specs:
                supervisor.start(spec)
            monitor = RunMonitor(graph, run.mode == "sim", run_nodes, run.record.records)
            watching = threading.Thread(target=self._watch, args=(supervisor, monitor, watch_stop), daemon=True)
            watching.start()
            link = RosLink(PLAN_NODE, sim=cfg.sim)
            deadline = time.monotonic() + START_TIMEOUT_S
            while (link.shaker() is None or link.now_s() is None) and not self.stop_reasons:
                if time.monotonic() > deadline:
                    raise RuntimeError(f"the graph showed no shaker and pair state within {START_TIMEOUT_S:.0f} s")
                time.sleep(0.1)
            if self.stop_reasons:
                raise RuntimeError(self.stop_reasons[0])
            self.RE = RE = RunEngine({}, context_managers=[])
            dev = PlanDevices(link=link, shaker=D.Shaker(link), pair=D.Pair(link), readout=D.StepResultReadout(),
                              sim_reset=D.SimReset(link) if cfg.sim else None,
                              operator=None if cfg.sim else D.OperatorPrompt())
            devs = [d for d in (dev.shaker, dev.pair, dev.readout, dev.sim_reset, dev.operator) if d is not None]
            for d in devs:
                call_in_bluesky_event_loop(d.connect())
            pump_stop = asyncio.Event()
            pumping = asyncio.run_coroutine_threadsafe(D.pump([dev.shaker, dev.pair], pump_stop), RE.loop)
            events = EventStream(self.plan_dir / "events.jsonl")
            RE.subscribe(events)
            RE.subscribe(ResultsTable(self.plan_dir / "results.csv"))
            RE.subscribe(live_table())
            install_suspenders(RE, link, cfg.suspenders, self.request_stop)
            progress = Progress(len(cfg.steps), len(done), cfg.name)
            from bluesky.utils import RunEngineInterrupted

            try:
                RE(plan(cfg, dev, done, progress))
                status = 0 if finished_labels(self.plan_dir / "results.csv") >= {s["label"] for s in cfg.steps} else 1
            except RunEngineInterrupted:
                RE.abort(self.stop_reasons[0] if self.stop_reasons else "interrupted")
        except Exception as exc:  # a failed step, service or start-up: the plan stops, what is done stays
            self.stop_reasons.append(f"{type(exc).__name__}: {exc}")
        finally:
            if pumping is not None:
                self.RE.loop.call_soon_threadsafe(pump_stop.set)
                pumping.result(timeout=5.0)
            if progress is not None:
                progress.close()
            if link is not None:
                try:
                    link.stop_shaker(timeout_s=5.0)
                except (TimeoutError, RuntimeError):
                    pass
                link.close()
            watch_stop.set()  # the nodes are stopped on purpose now: not a reason to stop
            if monitor is not None:
                monitor.stopping = True  # the shaker keeps its heartbeat until it is stopped
                watching.join(timeout=5.0)
            supervisor.stop_all(drain_s=DRAIN_S)
            if monitor is not None:
                monitor.close()
                write_graph_record(session, graph, node_names, monitor.foreign(), sorted(monitor.foreign_nodes))
            if events is not None:
                events.close()
            for s, handler in old.items():
                signal.signal(s, handler)
        if self.stop_reasons:
            print(f"spinner-lab plan: stopped: {self.stop_reasons[0]}", file=sys.stderr)
            status = 1
        return status


class PlanVerb(Verb):
    help = "Run an experiment plan (steps of set drive, settle, hold, result) on the rig or the simulated rig."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("plan", nargs="?", type=Path,
                            help="plan YAML (a shipped plan by name, e.g. fig3b.yaml); optional with --resume")
        parser.add_argument("--out", type=Path, help="plan directory (default: plans/<time>_<name>)")
        parser.add_argument("--resume", type=Path, metavar="DIR",
                            help="continue the plan in DIR: skip its finished steps")

    def main(self, args: argparse.Namespace) -> int:
        if args.resume is not None and args.out is not None:
            raise CliError("give --out or --resume, not both")
        try:
            if args.resume is not None:
                stored = args.resume / "plan.yaml"
                if not stored.is_file():
                    raise CliError(f"--resume {args.resume}: not a plan directory (no plan.yaml)")
                cfg = plan_file.load(stored)
                if args.plan is not None and plan_file.load(args.plan).raw != cfg.raw:
                    raise CliError(f"{args.plan} differs from the plan in {args.resume}; resume runs the stored one")
                plan_dir = args.resume
            else:
                if args.plan is None:
                    raise CliError("give a plan file (or --resume DIR)")
                cfg = plan_file.load(args.plan)
                plan_dir = args.out or default_plan_dir(cfg)
                if plan_dir.exists() and any(plan_dir.iterdir()):
                    raise CliError(f"plan directory {plan_dir} exists and is not empty (resume it with --resume)")
            resolve_executables(cfg.run)
        except ConfigError as exc:
            raise CliError("the plan is invalid:\n" + str(exc)) from None
        except (ValueError, FileNotFoundError) as exc:
            raise CliError(str(exc)) from None
        plan_dir.mkdir(parents=True, exist_ok=True)
        if args.resume is None:
            (plan_dir / "plan.yaml").write_text(yaml.safe_dump(cfg.raw, sort_keys=False))
        status = PlanRunner(cfg, plan_dir).run()
        if status == 0:
            status = finish_plan(cfg, plan_dir)
        session_written(plan_dir)  # the lab notebook's rows: the attempts and the steps
        print(plan_dir)
        return status


def finish_plan(cfg: PlanConfig, plan_dir: Path) -> int:
    """After every step is done: the calibration (spin_down, free_speed steps) into ``calibration.yaml`` and the
    rig's description, and the summary pictures; 0, or 1 when that fails (the results stay)."""
    import csv

    from spinner_lab.plans.calibration import write_plan_calibration
    from spinner_lab.plans.pictures import write_pictures

    rig = cfg.run.description.get("rig")
    rig_file = Path(rig["file"]) if isinstance(rig, dict) and rig.get("file") else None
    try:
        calibration = write_plan_calibration(plan_dir / "results.csv", cfg.sim_value("gamma_ref_g"),
                                             plan_dir / "calibration.yaml", rig_file)
        with open(plan_dir / "results.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        pictures = write_pictures(plan_dir, rows, sorted(plan_dir.glob("attempt_*/bag")), model_curve(cfg, plan_dir))
    except (ValueError, OSError, subprocess.CalledProcessError) as exc:
        print(f"spinner-lab plan: the plan's summary failed: {exc}", file=sys.stderr)
        return 1
    if calibration is not None:
        where = f" and {rig_file}" if rig_file else ""
        print(f"spinner-lab plan: calibration {calibration['sim']} written to {plan_dir / 'calibration.yaml'}{where}",
              file=sys.stderr)
    for path in pictures:
        print(f"spinner-lab plan: picture {path}", file=sys.stderr)
    return 0


def model_curve(cfg: PlanConfig, plan_dir: Path) -> list[tuple[float, float]]:
    """(d / lambda, mean phase) of the model over the plan's range of d / lambda at its first phase step's drive,
    when the plan asks for it (``pictures.model_curve``) and its phase steps span two spacings or more."""
    from spinner_lab.plans.model_reference import sweep_rows

    phase = [s for s in cfg.steps if s["measure"] == "phase"]
    spread = sorted({round(s["d_over_lambda"], 6) for s in phase})
    if not (cfg.pictures.get("model_curve") and len(spread) >= 2):
        return []
    rows = sweep_rows(cfg, phase[0], plan_dir / "model", (spread[0], spread[-1], cfg.pictures["model_points"]))
    return [(float(r["d_over_lambda"]), float(r["mean_phase_rad"])) for r in rows]
