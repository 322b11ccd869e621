"""The model's answer for a plan step on the simulated rig, from ``spinner-lab sweep`` (same model, same point).

The simulated rig scales each spinner's free speed as (gamma / gamma_ref)^exponent (the
``sim`` section's ``gamma_ref_g`` and ``free_speed_exponent``); the sweep is given those free
speeds, the step's drive and the pair's spacing as d / lambda, and its initial phases include
the step's (``--n-initial`` values spread over [0, pi/3]).
"""

from __future__ import annotations

import csv
import math
import subprocess
from pathlib import Path
from typing import Any

import yaml
from spinner_sim.analysis import wavelength_mm
from spinner_sim.run_section import model_config

from spinner_lab.plans.plan_file import PlanConfig
from spinner_sim import params as model_params


def sweep_mean_phase(cfg: PlanConfig, step: dict[str, Any], work_dir: Path, revolutions: float = 6.0,
                     n_initial: int = 3) -> dict[str, str]:
    """The ``spinner-lab sweep --kind mean-phase`` row of ``step``'s point and initial phase.

    ``step['initial_phase_rad']`` must be one of the sweep's initial phases
    (``linspace(0, pi/3, n_initial)``); ValueError otherwise.
    """
    phi0 = step["initial_phase_rad"]
    grid = [k * (math.pi / 3.0) / (n_initial - 1) for k in range(n_initial)] if n_initial > 1 else [0.0]
    if not any(abs(phi0 - g) < 1e-9 for g in grid):
        raise ValueError(f"initial phase {phi0} is not on the sweep's grid {grid}")
    run = cfg.run.to_dict()
    spinners = run["spinners"]
    ratio = step["gamma_g"] / cfg.sim_value("gamma_ref_g")
    free = [s["free_speed_rad_s"] * ratio ** cfg.sim_value("free_speed_exponent") for s in spinners]
    sets = [f"drive.frequency_hz={step['frequency_hz']!r}", f"drive.gamma_g={step['gamma_g']!r}",
            *(f"spinners.{k}.free_speed_rad_s={v!r}" for k, v in enumerate(free))]
    base = model_params.from_dict(model_params.apply_overrides(model_config(run), sets))
    (x1, y1), (x2, y2) = step["positions_mm"]
    d_over_lambda = math.hypot(x2 - x1, y2 - y1) / wavelength_mm(base)
    work_dir.mkdir(parents=True, exist_ok=True)
    run_yaml, out = work_dir / "run.yaml", work_dir / f"sweep_{step['label']}.csv"
    run_yaml.write_text(yaml.safe_dump(run))
    cmd = ["spinner-lab", "sweep", "--kind", "mean-phase", "--config", str(run_yaml),
           *(arg for s in sets for arg in ("--set", s)), "--d-over-lambda-min", repr(d_over_lambda),
           "--d-over-lambda-max", repr(d_over_lambda), "--n-d", "1", "--n-initial", str(n_initial),
           "--revolutions", repr(revolutions), "--workers", "1", "--out", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=600)
    with open(out, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return next(r for r in rows if abs(float(r["phi0_rad"]) - phi0) < 1e-9)
