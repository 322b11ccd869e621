"""Benchmark of the shadow simulation's CPU cost (issue 24: the shadow must not disturb the run).

    .venv/bin/python bench/bench_shadow.py [--run-s 600] [--horizon-s 60]

A pair at the reference case (90 Hz, 1.6 g, d = 28 mm, 3 fps frames) is simulated once by the simulated rig
(the plant); its frames are then fed to a shadow (free speeds fitted, one prediction per revolution,
``horizon_s`` ahead). Printed: the shadow's CPU time per prediction and per frame (the free-speed fit's torque
evaluation and the comparisons), its CPU seconds per second of run, and the same-run baseline: the simulated
rig's own CPU seconds per second of run (the plant the shadow mirrors; a hardware run has no plant, only the
shadow). CPU times are process times (time.process_time), so a loaded machine inflates them less than wall
times; report the load average beside them.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "spinner_common"), str(ROOT / "spinner_sim")]

from spinner_sim.params import SimParams  # noqa: E402
from spinner_sim.rig import SimRig  # noqa: E402
from spinner_sim.shadow import Shadow, ShadowSettings  # noqa: E402

FPS = 3.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run-s", type=float, default=600.0, help="simulated seconds of run (default 600)")
    parser.add_argument("--horizon-s", type=float, default=60.0, help="the shadow's horizon, s (default 60)")
    args = parser.parse_args()
    params = SimParams()
    frames = round(args.run_s * FPS) + 1
    SimRig(params).advance_to(1.0)  # warm: compiled torques loaded, force table built

    plant = SimRig(params)
    start = time.process_time()
    theta, omega = np.empty((frames, 2)), np.empty((frames, 2))
    for k in range(frames):
        plant.advance_to(k / FPS)
        theta[k], omega[k] = plant.theta_rad, plant.omega_rad_s
    plant_cpu = time.process_time() - start

    shadow = Shadow(params, settings=ShadowSettings(horizon_s=args.horizon_s, frame_rate_hz=FPS))
    shadow.drive(params.drive.frequency_hz, params.drive.gamma_g)
    predictions = []
    start = time.process_time()
    for k in range(frames):
        step = shadow.measure(k / FPS, theta[k], omega[k])
        if step.prediction is not None:
            predictions.append(step.prediction.cpu_s)
    shadow_cpu = time.process_time() - start
    per_frame = (shadow_cpu - sum(predictions)) / frames
    load = os.getloadavg()
    print(f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} CPUs")
    print(f"run: {args.run_s:.0f} simulated s, {frames} frames at {FPS:g} fps, "
          f"{len(predictions)} predictions of {args.horizon_s:.0f} s (one per revolution, "
          f"{2 * math.pi / 0.19:.1f} s)")
    print(f"shadow: {1e3 * float(np.median(predictions)):.1f} ms CPU per prediction (median; max "
          f"{1e3 * max(predictions):.1f} ms), {1e6 * per_frame:.0f} us CPU per frame (fit and comparisons)")
    print(f"shadow: {shadow_cpu / args.run_s * 1e3:.2f} ms CPU per second of run "
          f"({100 * shadow_cpu / args.run_s:.2f} % of one core)")
    print(f"baseline, the simulated rig (plant) on the same run: {plant_cpu / args.run_s * 1e3:.2f} ms CPU per "
          f"second of run; shadow / plant = {shadow_cpu / plant_cpu:.2f}")


if __name__ == "__main__":
    main()
