"""Benchmark of the phase model (issue 23 targets), with the full model as the same-run baseline.

    .venv/bin/python bench/bench_phase_model.py [--full-n-d 100 --full-n-delta-omega 100] [--workers N]

1. The 100 d/lambda x 100 Delta Omega locking-band atlas (90 Hz, 1.6 g, d/lambda 5-10,
   Delta Omega -0.03..0.03 rad/s) from the phase model, first and second order: wall time
   (target <= 5 s; it includes building the 100 torque maps, after a warm-up that builds the
   force table and loads the compiled kernels).
2. The same atlas from the full model (map method, 20 revolutions from phi(0) = 0), on the
   grid given (default 100 x 100; the grid's own points of both atlases are compared when it is
   coarser, computed by the phase model on that same grid in this run): the fraction of points
   where the mode agrees (target >= 95 %), the locked/drift agreement alone, and per column the
   band edges (the extreme locked Delta Omega of each atlas; the mean |difference| and the
   largest), with the full model's wall time.
The machine may be shared: the load average is printed (timings scale with it).
"""

from __future__ import annotations

import argparse
import itertools
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "spinner_common"), str(ROOT / "spinner_sim")]

from spinner_sim.params import SimParams  # noqa: E402
from spinner_sim.sweep import default_workers  # noqa: E402

from spinner_sim import atlas, phase_model  # noqa: E402

BASE = SimParams()
D_OVER_LAMBDA = (5.0, 10.0)
DELTA_OMEGA = (-0.03, 0.03)
SPLITS = (5.0, 6.0, 7.0, 8.0, 9.0, 10.01)  # d/lambda ranges of the agreement's breakdown


def load() -> str:
    one, five, _ = os.getloadavg()
    return f"load average {one:.2f} / {five:.2f} (1 / 5 min) on {os.cpu_count()} cores"


def grid(n_d: int, n_dw: int) -> tuple[np.ndarray, np.ndarray]:
    return np.linspace(*D_OVER_LAMBDA, n_d), np.linspace(*DELTA_OMEGA, n_dw)


def edges(rows: list[dict], dls: np.ndarray) -> list[tuple[float, float] | None]:
    """Per d/lambda column: (lowest, highest) locked Delta Omega, or None if none is locked."""
    out = []
    for dl in dls:
        locked = [r["delta_omega_rad_s"] for r in rows if r["d_over_lambda"] == dl and r["locked"]]
        out.append((min(locked), max(locked)) if locked else None)
    return out


def compare(name: str, full: list[dict], phase: list[dict], dls: np.ndarray, step: float) -> float:
    mode = np.mean([a["mode"] == b["mode"] for a, b in zip(full, phase, strict=True)])
    locked = np.mean([a["locked"] == b["locked"] for a, b in zip(full, phase, strict=True)])
    diffs = [abs(x - y) for ef, ep in zip(edges(full, dls), edges(phase, dls), strict=True)
             if ef is not None and ep is not None for x, y in zip(ef, ep, strict=True)]
    worst = max(diffs) if diffs else float("nan")
    print(f"   {name}: mode agrees on {100 * mode:.1f} % of {len(full)} points (target >= 95 %), locked/drift on "
          f"{100 * locked:.1f} %; band edges differ by {np.mean(diffs):.2e} rad/s on average, {worst:.2e} at most "
          f"(grid step {step:.2e} rad/s)")
    parts = []
    for lo, hi in itertools.pairwise(SPLITS):
        sel = [(a, b) for a, b in zip(full, phase, strict=True) if lo <= a["d_over_lambda"] < hi]
        if sel:
            parts.append(f"d/lambda [{lo:g}, {hi:g}): {100 * np.mean([a['mode'] == b['mode'] for a, b in sel]):.1f} %")
    kinds: dict[tuple[str, str], int] = {}
    for a, b in zip(full, phase, strict=True):
        if a["mode"] != b["mode"]:
            kinds[(a["mode"], b["mode"])] = kinds.get((a["mode"], b["mode"]), 0) + 1
    top = ", ".join(f"{f} -> {p} {n}" for (f, p), n in sorted(kinds.items(), key=lambda kv: -kv[1])[:4])
    print(f"      by spacing: {'; '.join(parts)}; disagreements (full -> phase model): {top}")
    return float(mode)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--full-n-d", type=int, default=100, help="d/lambda values of the full-model atlas")
    ap.add_argument("--full-n-delta-omega", type=int, default=100, help="Delta Omega values of the full-model atlas")
    ap.add_argument("--workers", type=int, default=default_workers(), help="processes of the full-model atlas")
    args = ap.parse_args()
    print(f"phase model vs full model, 90 Hz, 1.6 g; {load()}")
    phase_model.locking_band_atlas(BASE, [7.0], [0.0])  # warm: force table, compiled map kernels
    dls, dws = grid(100, 100)
    for order in (1, 2):
        t0 = time.perf_counter()
        rows = phase_model.locking_band_atlas(BASE, dls, dws, order=order)
        wall = time.perf_counter() - t0
        print(f"1. phase model (order {order}), 100 x 100 locking band: {wall:.2f} s (target <= 5 s), "
              f"{sum(r['locked'] for r in rows)} locked")
    dls, dws = grid(args.full_n_d, args.full_n_delta_omega)
    atlas.locking_band(BASE, [7.0], [0.0], 1.0, workers=args.workers, progress=False)  # warm the workers
    t0 = time.perf_counter()
    full = atlas.locking_band(BASE, dls, dws, 20.0, workers=args.workers, progress=False)
    wall = time.perf_counter() - t0
    print(f"2. full model (map), {len(dls)} x {len(dws)}, 20 revolutions, {args.workers} processes: {wall:.1f} s, "
          f"{sum(r['locked'] for r in full)} locked; {load()}")
    step = float(dws[1] - dws[0]) if dws.size > 1 else float("nan")
    for order in (1, 2):
        compare(f"order {order}", full, phase_model.locking_band_atlas(BASE, dls, dws, order=order), dls, step)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
