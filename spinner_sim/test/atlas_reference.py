"""The 500 random atlas points of ``test_atlas`` and their direct-method reference (stored).

The direct sums (solve_ivp per run) take about a minute of CPU for 500 runs, so their rows
are stored in ``data/atlas_direct_500.csv``; the test recomputes a sample of them directly
every time (the stored rows must still be what the direct method gives) and all 500 with
torque maps. Regenerate after a change of the model or of the points:

    python spinner_sim/test/atlas_reference.py
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

import numpy as np
from spinner_sim.params import SimParams

from spinner_sim import atlas

REFERENCE = Path(__file__).with_name("data") / "atlas_direct_500.csv"
BASE = SimParams()


def points() -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """100 locking-band runs (25 d/lambda x 4 Delta Omega) and 400 mean-phase runs (100 d/lambda x 4 phi(0)).

    (phi(0) = pi/3 exactly, the symmetric anti-phase start, is left out: see atlas.mean_phase_sweep.)
    """
    rng = np.random.default_rng(2024)
    band = {"d_over_lambda": rng.uniform(5.0, 10.0, 25), "delta_omega_rad_s": rng.uniform(-0.03, 0.03, 4)}
    phase = {"d_over_lambda": rng.uniform(4.0, 12.0, 100), "phi0_rad": rng.uniform(0.0, math.pi / 3.0, 4)}
    return band, phase


def rows(method: str, band: dict[str, Any], phase: dict[str, Any], workers: int = 2) -> list[dict[str, Any]]:
    """The atlas rows of ``band`` then ``phase``, computed with ``method`` (direct or map)."""
    common = {"method_torques": method, "workers": workers, "progress": False}
    return atlas.locking_band(BASE, **band, **common) + atlas.mean_phase_sweep(BASE, **phase, **common)


def read_reference() -> list[dict[str, Any]]:
    """The stored direct rows, typed like the atlas's (floats, bools, mode strings; absent: missing)."""
    out = []
    with open(REFERENCE, newline="") as fh:
        for raw in csv.DictReader(fh):
            row: dict[str, Any] = {}
            for key, value in raw.items():
                if value == "":
                    continue
                row[key] = value == "True" if value in ("True", "False") else value if key == "mode" else float(value)
            out.append(row)
    return out


def write_reference() -> None:
    """Compute the 500 direct rows and store them (repr floats: exact round trip)."""
    direct = rows("direct", *points())
    keys = list(dict.fromkeys(k for r in direct for k in r))
    REFERENCE.parent.mkdir(exist_ok=True)
    with open(REFERENCE, "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys)
        writer.writeheader()
        writer.writerows({k: repr(v) if isinstance(v, float) else v for k, v in r.items()} for r in direct)


if __name__ == "__main__":
    write_reference()
    print(REFERENCE)
