"""How long a one-second simulated run takes from the command's start: ``spinner-lab run --duration-s 1``.

Run (in the sourced workspace, on a quiet machine): python bench/bench_run_start.py [--repeats 3]
Times the whole command as a user starts it (a new process, its Python start-up included), with
``--no-analysis`` and with the analysis (the default), and prints each median and largest time beside
the figure issue 19 measured before this work (16.4 s for the run with its analysis, quiet
machine) and the same-run floor: a fresh interpreter importing the simulator node (the heaviest of
the run's node processes, which all start at once on the machine's cores). Targets: <= 5 s without
the analysis, <= 8 s with it. Where the remaining seconds go: docs/simulation.md.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BEFORE_S = 16.4
"""`spinner-lab run --duration-s 1` (with its analysis) before issue 19 (its text: quiet machine, twice)."""


def timed(argv: list[str]) -> float:
    """Wall seconds of one command, which must succeed."""
    start = time.monotonic()
    done = subprocess.run(argv, capture_output=True, text=True)
    took = time.monotonic() - start
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return took


def timeline(out: Path) -> list[tuple[float, str]]:
    """One run without the analysis, its moments in wall seconds from the command's start: the command's
    own lines, each node's first and last log line (ROS log stamps are wall time), the clock's start."""
    start_wall = time.time()
    proc = subprocess.Popen(["spinner-lab", "run", "--duration-s", "1", "--no-analysis", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    events = []
    for line in proc.stdout:
        if "ROS domain" in line:
            events.append((time.time() - start_wall, "the run's domain chosen (its Python start, the probe)"))
    proc.wait()
    events.append((time.time() - start_wall, "the command ends"))
    for log in sorted((out / "logs").glob("*.log")):
        stamps = [(float(m.group(1)), m.group(2)) for m in
                  (re.match(r"\[\w+\] \[(\d+\.\d+)\] \[[^]]+\]: (.*)", x) for x in log.read_text().splitlines())
                  if m]
        if stamps:
            events.append((stamps[0][0] - start_wall, f"{log.stem}: first log line ({stamps[0][1][:40]})"))
            events.append((stamps[-1][0] - start_wall, f"{log.stem}: last log line"))
            events += [(t - start_wall, f"{log.stem}: {text[:40]}") for t, text in stamps if "clock started" in text]
    return sorted(events)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timeline", action="store_true", help="also print where one run's seconds go")
    args = parser.parse_args()
    floor = statistics.median(timed([sys.executable, "-c", "import spinner_sim.sim_node"]) for _ in range(3))
    with tempfile.TemporaryDirectory() as tmp:
        rows = {}
        for label, extra in (("run --duration-s 1 --no-analysis", ["--no-analysis"]), ("run --duration-s 1", [])):
            times = [timed(["spinner-lab", "run", "--duration-s", "1", *extra, "--out", str(Path(tmp) / f"{label}{i}")])
                     for i in range(args.repeats)]
            rows[label] = times
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")
    print(f"{'command':<36} {'median s':>9} {'max s':>7}  target")
    targets = {"run --duration-s 1 --no-analysis": 5.0, "run --duration-s 1": 8.0}
    for label, times in rows.items():
        print(f"{label:<36} {statistics.median(times):9.2f} {max(times):7.2f}  <= {targets[label]:.0f} s")
    print(f"before (issue 19, run --duration-s 1 with its analysis, quiet machine): {BEFORE_S:.1f} s")
    print(f"same-run floor (a fresh interpreter importing the simulator node): {floor:.2f} s")
    if args.timeline:
        with tempfile.TemporaryDirectory() as tmp:
            print("where one run's seconds go (wall s from the command's start):")
            for t, what in timeline(Path(tmp) / "run"):
                print(f"  {t:6.2f}  {what}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
