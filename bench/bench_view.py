"""CPU the live view adds to a simulated run, and whether the recorder dropped anything.

Runs the default run (shortened) twice in the same conditions: without the view
(baseline), then with ``--view`` and a WebSocket client subscribed to what the shipped
layout shows (camera JPEG + detections, spinners/state, sync/state, shaker/state). Prints
the CPU seconds of every process of each run (children are sampled until they exit),
the view's share of the baseline, and the recorder's dropped-message count.
Target: the view adds <= 10 % CPU and no drops. The machine may be shared: the load is
printed beside the figures.

    python bench/bench_view.py [--duration-s 60]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import psutil
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from foxglove_client import FoxgloveClient

WATCHED = ("/camera/view/compressed", "/camera/view/detections", "/spinners/state", "/sync/state", "/shaker/state")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _sample_cpu(proc: psutil.Process, out: dict[int, tuple[str, float]], done: threading.Event) -> None:
    """Last CPU seconds (user + system) of the run and every descendant, by pid."""
    procs = {proc.pid: proc}
    while not done.is_set():
        try:
            for child in proc.children(recursive=True):
                procs.setdefault(child.pid, child)
        except psutil.NoSuchProcess:
            pass
        for pid, p in list(procs.items()):
            try:
                t = p.cpu_times()
                name = next((a.rsplit("/", 1)[-1] for a in p.cmdline()[:2] if "lib/" in a or "spinner-lab" in a),
                            p.name())
                out[pid] = (name, t.user + t.system)
            except (psutil.NoSuchProcess, psutil.AccessDenied, psutil.ZombieProcess):
                procs.pop(pid)
        time.sleep(0.2)


async def _watch(url: str, until: threading.Event) -> int:
    """Subscribe the layout's channels and read until the run ends; the number of messages received."""
    deadline = time.monotonic() + 120
    while True:
        try:
            client = await FoxgloveClient(url).__aenter__()
            break
        except OSError:
            if time.monotonic() > deadline:
                raise
            await asyncio.sleep(0.5)
    try:
        await client.pump(lambda r: all(client.channel(t) for t in WATCHED), 60)
        for topic in WATCHED:
            await client.subscribe(client.channel(topic)["id"])
        while not until.is_set():
            try:
                await client.pump(timeout_s=1.0)
            except Exception:  # the server went away at the end of the run
                break
        return len(client.received.messages)
    finally:
        try:
            await client.__aexit__()
        except Exception:
            pass


def run_once(duration_s: float, view: bool, tmp: Path) -> dict:
    cfg = yaml.safe_load(subprocess.check_output(
        [sys.executable, "-c", "from spinner_lab.run_config import default_run_path; "
                               "print(default_run_path().read_text())"], text=True))
    port = _free_port()
    cfg.update(duration_s=duration_s, view={"enabled": view, "host": "127.0.0.1", "port": port})
    desc = tmp / f"run_{'view' if view else 'base'}.yaml"
    desc.write_text(yaml.safe_dump(cfg))
    session = tmp / f"session_{'view' if view else 'base'}"
    proc = psutil.Popen(["spinner-lab", "run", str(desc), "--out", str(session), "--no-analysis"],
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    cpu: dict[int, tuple[str, float]] = {}
    done = threading.Event()
    sampler = threading.Thread(target=_sample_cpu, args=(proc, cpu, done), daemon=True)
    sampler.start()
    received = 0
    if view:
        ended = threading.Event()
        waiter = threading.Thread(target=lambda: (proc.wait(), ended.set()), daemon=True)
        waiter.start()
        received = asyncio.run(_watch(f"ws://127.0.0.1:{port}", ended))
    proc.wait()
    done.set()
    sampler.join()
    meta = yaml.safe_load((session / "bag" / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    by_name: dict[str, float] = {}
    for name, seconds in cpu.values():
        by_name[name] = by_name.get(name, 0.0) + seconds
    return {"cpu": by_name, "total": sum(by_name.values()), "received": received,
            "dropped": meta["custom_data"].get("spinner_lab.dropped_messages", "?")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--duration-s", type=float, default=60.0, help="simulated seconds of each run")
    args = parser.parse_args()
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    print(f"load before: {os.getloadavg()}")
    with tempfile.TemporaryDirectory() as d:
        base = run_once(args.duration_s, False, Path(d))
        view = run_once(args.duration_s, True, Path(d))
    for label, r in (("baseline (no view)", base), ("with view + client", view)):
        parts = ", ".join(f"{k} {v:.1f}" for k, v in sorted(r["cpu"].items(), key=lambda kv: -kv[1]))
        print(f"{label}: {r['total']:.1f} CPU s ({parts}); recorder dropped {r['dropped']}")
    bridge = view["cpu"].get("view_bridge", 0.0)
    print(f"view bridge: {bridge:.1f} CPU s = {100 * bridge / base['total']:.1f} % of the baseline run's "
          f"{base['total']:.1f} CPU s (target <= 10 %); whole run +{100 * (view['total'] / base['total'] - 1):.1f} %; "
          f"client received {view['received']} messages")
    print(f"load after: {os.getloadavg()}")


if __name__ == "__main__":
    main()
