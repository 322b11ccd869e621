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

from spinner_lab.plans.plan_file import PlanConfig


def sweep_rows(cfg: PlanConfig, step: dict[str, Any], work_dir: Path, d_over_lambda: tuple[float, float, int],
               revolutions: float = 6.0, n_initial: int = 3) -> list[dict[str, str]]:
    """The ``spinner-lab sweep --kind mean-phase`` rows at ``step``'s drive and free speeds, over d / lambda
    from ``d_over_lambda[0]`` to ``[1]`` in ``[2]`` values, from ``n_initial`` initial phases in [0, pi/3]."""
    run = cfg.run.to_dict()
    ratio = step["gamma_g"] / cfg.sim_value("gamma_ref_g")
    free = [w * ratio ** cfg.sim_value("free_speed_exponent") for w in step["free_speeds_rad_s"]]
    sets = [f"drive.frequency_hz={step['frequency_hz']!r}", f"drive.gamma_g={step['gamma_g']!r}",
            *(f"spinners.{k}.free_speed_rad_s={v!r}" for k, v in enumerate(free))]
    work_dir.mkdir(parents=True, exist_ok=True)
    run_yaml, out = work_dir / "run.yaml", work_dir / f"sweep_{step['label']}.csv"
    run_yaml.write_text(yaml.safe_dump(run))
    lo, hi, n = d_over_lambda
    cmd = ["spinner-lab", "sweep", "--kind", "mean-phase", "--config", str(run_yaml),
           *(arg for s in sets for arg in ("--set", s)), "--d-over-lambda-min", repr(lo),
           "--d-over-lambda-max", repr(hi), "--n-d", str(n), "--n-initial", str(n_initial),
           "--revolutions", repr(revolutions), "--workers", "1", "--out", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=1800)
    with open(out, newline="") as fh:
        return list(csv.DictReader(fh))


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
    d = step["d_over_lambda"]
    rows = sweep_rows(cfg, step, work_dir, (d, d, 1), revolutions, n_initial)
    return next(r for r in rows if abs(float(r["phi0_rad"]) - phi0) < 1e-9)
