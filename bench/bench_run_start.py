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


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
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
    return 0


if __name__ == "__main__":
    sys.exit(main())
