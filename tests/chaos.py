"""Helpers of the chaos tests: real `spinner-lab run` processes, their session, a node on their domain.

Runs started here take their private domain from ``SPINNER_LAB_DOMAINS`` (80-100
unless the caller set it, root conftest.py), so that the domains they probe and
claim are not the ones other test sessions on the machine use.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import psutil
import rclpy
import yaml
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

MSG_DIR = Path(__file__).resolve().parents[1] / "spinner_interfaces" / "msg"

SPINNERS = [{"design": "main", "chirality": 1, "position_mm": [-14.0, 0.0], "theta0_rad": 0.0},
            {"design": "main", "chirality": 1, "position_mm": [14.0, 0.0], "theta0_rad": 0.8}]


def run_description(path: Path, output: str = "model", duration_s: float = 600.0, **extra: Any) -> Path:
    """Write a small run description (two spinners, 5x real time; camera mode with small frames)."""
    desc: dict[str, Any] = {"name": "chaos", "duration_s": duration_s, "real_time_factor": 5.0,
                            "spinners": SPINNERS, "sim": {"output": output}}
    if output == "camera":
        desc["camera"] = {"width_px": 384, "height_px": 160, "px_per_mm": 8.0, "frame_rate_hz": 3.0}
    desc.update(extra)
    path.write_text(yaml.safe_dump(desc))
    return path


def start_run(config: Path, out: Path, *args: str, env: dict[str, str] | None = None) -> subprocess.Popen:
    """``spinner-lab run CONFIG --out OUT --no-analysis ARGS`` in its own session (as a terminal's job)."""
    full_env = {**os.environ, **(env or {})}  # SPINNER_LAB_DOMAINS: see the root conftest.py
    return subprocess.Popen(["spinner-lab", "run", str(config), "--out", str(out), "--no-analysis", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=full_env,
                            start_new_session=True)


def wait_until(predicate, timeout_s: float, period_s: float = 0.1) -> bool:
    """Poll ``predicate`` until true or the timeout; return whether it became true."""
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(period_s)
    return bool(predicate())


def wait_for_clock(run: subprocess.Popen, session: Path, timeout_s: float = 90.0) -> dict[str, Any]:
    """Wait until the run's simulated clock has started; return its graph record (graph.yaml)."""
    def started() -> bool:
        assert run.poll() is None, run.communicate()[1][-3000:]
        log = session / "logs" / "sim.log"
        return log.is_file() and "simulated clock started" in log.read_text(errors="replace")

    assert wait_until(started, timeout_s), "the simulated clock did not start"
    return yaml.safe_load((session / "graph.yaml").read_text())


def run_children(run: subprocess.Popen, expected: int, timeout_s: float = 30.0) -> list[psutil.Process]:
    """The run's node processes, once ``expected`` of them are up."""
    procs: list[psutil.Process] = []

    def enough() -> bool:
        nonlocal procs
        procs = psutil.Process(run.pid).children(recursive=True)
        return len(procs) >= expected

    assert wait_until(enough, timeout_s), f"only {len(procs)} of {expected} node processes started"
    return procs


def alive(procs: list[psutil.Process]) -> list[psutil.Process]:
    """The processes of ``procs`` still running (zombies count as ended)."""
    out = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                out.append(p)
        except psutil.NoSuchProcess:
            continue
    return out


def kill_leftovers(procs: list[psutil.Process]) -> None:
    """Clean up after a failed test: SIGKILL whatever of ``procs`` still runs."""
    for p in alive(procs):
        try:
            p.send_signal(signal.SIGKILL)
        except psutil.NoSuchProcess:
            pass


def finish(run: subprocess.Popen, timeout_s: float = 120.0) -> tuple[str, str]:
    """Wait for a run to end (kill its process group if it does not); its (stdout, stderr)."""
    try:
        return run.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(run.pid, signal.SIGKILL)
        _out, err = run.communicate()
        raise AssertionError(f"the run did not end within {timeout_s} s:\n{err[-3000:]}") from None


def typestore():
    """The Jazzy type store plus the lab's messages, for rosbags."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for name in ("SpinnerState", "SpinnerStateArray", "ShakerState", "AccelBlock"):
        types.update(get_types_from_msg((MSG_DIR / f"{name}.msg").read_text(), f"spinner_interfaces/msg/{name}"))
    store.register(types)
    return store


def read_topic(bag: Path, topic: str) -> list[tuple[int, Any]]:
    """[(log time ns, message)] of one topic of a session, read with rosbags (an independent reader)."""
    out = []
    with AnyReader([bag], default_typestore=typestore()) as reader:
        conns = [c for c in reader.connections if c.topic == topic]
        for conn, t, raw in reader.messages(connections=conns):
            out.append((t, reader.deserialize(raw, conn.msgtype)))
    return out


def clock_ns(msg: Any) -> int:
    """Nanoseconds of a rosgraph_msgs/Clock."""
    return msg.clock.sec * 1_000_000_000 + msg.clock.nanosec


class DomainNode:
    """A node of the test on another process's domain (its own rclpy context): listen, publish, spin."""

    def __init__(self, domain_id: int, name: str) -> None:
        self.context = Context()
        rclpy.init(args=[], context=self.context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(name, context=self.context, enable_rosout=False)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.msgs: dict[str, list[tuple[float, Any]]] = {}

    def listen(self, msg_type: type, topic: str, qos: Any = 1000) -> None:
        """Keep every message on ``topic`` with its receive time (monotonic s)."""
        box = self.msgs.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, lambda m: box.append((time.monotonic(), m)), qos)

    def spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.02)

    def spin_until(self, done, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end and not done():
            self.executor.spin_once(timeout_sec=0.02)
        return bool(done())

    def close(self) -> None:
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        self.context.try_shutdown()
