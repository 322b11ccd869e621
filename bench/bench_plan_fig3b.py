"""Benchmark of `spinner-lab plan fig3b.yaml` on the simulated rig (issue 13 target: <= 3 min for the
7 frequencies x 6 revolutions), with the same-run baseline: `spinner-lab sweep` of the same points
(the model alone, one process), and the largest mean-phase difference between the two (target 0.01 rad).

    source ros2_ws/install/setup.bash && python bench/bench_plan_fig3b.py

Needs the workspace sourced (the plan starts the graph's nodes). Prints the load next to the figures.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from spinner_lab.plans import plan_file
from spinner_lab.plans.model_reference import sweep_mean_phase


def main() -> int:
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    cfg = plan_file.load(plan_file.plans_dir() / "fig3b.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "fig3b"
        print(f"load before: {os.getloadavg()}")
        t0 = time.monotonic()
        done = subprocess.run(["spinner-lab", "plan", "fig3b.yaml", "--out", str(out)], capture_output=True, text=True)
        plan_s = time.monotonic() - t0
        if done.returncode != 0:
            print(done.stderr[-3000:], file=sys.stderr)
            return 1
        with open(out / "results.csv", newline="") as fh:
            rows = list(csv.DictReader(fh))
        t0 = time.monotonic()
        model = [sweep_mean_phase(cfg, step, Path(tmp) / "sweep") for step in cfg.steps]
        sweep_s = time.monotonic() - t0
        print(f"load after: {os.getloadavg()}")
    print(f"{'f_hz':>6} {'gamma_g':>8} {'plan_phase':>11} {'sweep_phase':>11} {'plan_mode':>13} {'sweep_mode':>13}")
    worst = 0.0
    for row, m in zip(rows, model, strict=True):
        diff = abs(float(row["mean_phase_rad"]) - float(m["mean_phase_rad"]))
        worst = max(worst, diff)
        print(f"{float(row['frequency_hz']):6.1f} {float(row['gamma_g']):8.3f} {float(row['mean_phase_rad']):11.4f} "
              f"{float(m['mean_phase_rad']):11.4f} {row['mode']:>13} {m['mode']:>13}")
    print(f"plan: {len(rows)} steps x {cfg.steps[0]['hold_revolutions']:g} revolutions in {plan_s:.1f} s wall "
          f"(target <= 180 s); baseline sweep of the same points: {sweep_s:.1f} s; "
          f"largest |plan - sweep| mean phase: {worst:.4f} rad (target < 0.01)")
    return 0 if plan_s <= 180.0 and worst < 0.01 else 1


if __name__ == "__main__":
    sys.exit(main())
