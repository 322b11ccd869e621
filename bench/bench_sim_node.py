"""spinner_sim node in model mode: how much faster than real time, for two spinners.

Run (in the sourced workspace): python bench/bench_sim_node.py [--wall-s 10]
Starts the real node process (model mode, real_time_factor 1000 so that it runs
as fast as it can, publishing `clock`), measures simulated seconds per wall second
from the clock messages a subscriber receives, and prints it beside the baseline
measured in the same run: the ROS-free SimRig stepped alone at the node's clock
step (the upper bound the node's ROS overhead is compared with). Target: >= 100x.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "spinner_sim"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "ros2_ws" / "src" / "spinner_lab"))

from spinner_lab.run_nodes import find_executable
from spinner_sim.params import SimParams
from spinner_sim.rig import SimRig

CLOCK_STEP_S = 0.05


def core_rate(wall_s: float) -> float:
    """Simulated s per wall s of SimRig alone, stepped at the node's clock step."""
    rig = SimRig(SimParams())
    rig.advance_to(CLOCK_STEP_S)
    start = time.perf_counter()
    while time.perf_counter() - start < wall_s:
        rig.advance_to(rig.t_s + CLOCK_STEP_S)
    return (rig.t_s - CLOCK_STEP_S) / (time.perf_counter() - start)


def node_rate(wall_s: float) -> float:
    """Simulated s per wall s of the node process, read from its /clock topic."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    os.environ.setdefault("ROS_DOMAIN_ID", str(1 + os.getpid() % 100))
    exe = find_executable("spinner_sim", "sim_node")
    proc = subprocess.Popen([str(exe), "--ros-args", "-p", "output_mode:=model", "-p", "real_time_factor:=1000.0",
                             "-p", "publish_clock:=true", "-p", f"clock_step_s:={CLOCK_STEP_S}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    rclpy.init()
    node = Node("bench_clock")
    stamps: list[tuple[float, float]] = []
    node.create_subscription(Clock, "/clock", lambda m: stamps.append(
        (time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)), 100)
    try:
        deadline = time.monotonic() + 60.0
        while not stamps and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        first = len(stamps)
        end = time.monotonic() + wall_s
        while time.monotonic() < end:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        proc.terminate()
        proc.wait(timeout=20)
        node.destroy_node()
        rclpy.shutdown()
    if len(stamps) - first < 2:
        raise SystemExit("bench_sim_node: the node published no clock")
    (w0, s0), (w1, s1) = stamps[first], stamps[-1]
    return (s1 - s0) / (w1 - w0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--wall-s", type=float, default=10.0, help="wall seconds to measure each figure")
    args = parser.parse_args()
    base = core_rate(args.wall_s / 2)
    rate = node_rate(args.wall_s)
    print(f"sim_node model mode, 2 spinners: {rate:.0f}x real time (target >= 100x)")
    print(f"baseline SimRig alone at {CLOCK_STEP_S} s steps: {base:.0f}x real time; node/core = {rate / base:.2f}")


if __name__ == "__main__":
    main()
