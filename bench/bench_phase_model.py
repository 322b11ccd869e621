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
3. Lattices (hexagonal, 90 Hz, 1.6 g, 20 revolutions from seeded random angles): the lattice phase
   model (order 2, pairwise) against the full model (map) for N = 7 at d/lambda 6, 7, 7.86, 9, 10 and
   three seeds, from the same angles (nearest-neighbour bond modes agreeing, |R difference|, both wall
   times), and the phase model's time per lattice at N = 37 and 100 (all pairs).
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

from spinner_sim.analysis import wavelength_mm  # noqa: E402
from spinner_sim.dynamics import SpinnerModel  # noqa: E402
from spinner_sim.lattice import sites_mm  # noqa: E402
from spinner_sim.lattice_phase import initial_state, integrate, lattice_atlas, lattice_phase_model, outcome  # noqa: E402
from spinner_sim.params import Integrator, SimParams, Spinner  # noqa: E402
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
    bench_lattices()
    return 0


def bench_lattices() -> None:
    lam, omega, revolutions = wavelength_mm(BASE), BASE.spinners[0].free_speed_rad_s, 20.0
    t_end = revolutions * 2 * np.pi / omega
    agree = total = 0
    r_diff, t_phase, t_full = [], 0.0, 0.0
    for dl in (6.0, 7.0, 7.86, 9.0, 10.0):
        centres = sites_mm("hexagonal", 7, dl * lam)
        for seed in range(3):
            free, theta0 = initial_state(7, seed, omega, 0.0)
            t0 = time.perf_counter()
            r_phase, modes_phase = phase_model_lattice(centres, free, theta0, t_end)
            t_phase += time.perf_counter() - t0
            spinners = tuple(Spinner(position_mm=tuple(c), theta0_rad=float(t)) for c, t in zip(centres, theta0,
                                                                                                 strict=True))
            t0 = time.perf_counter()
            run = SpinnerModel(BASE.replace(spinners=spinners, integrator=Integrator(t_end_s=t_end, sample_hz=3.0)),
                               torques="map").simulate()
            t_full += time.perf_counter() - t0
            r_full, modes_full = outcome(run.t_s, run.theta_rad, centres, omega)
            r_diff.append(abs(r_full - r_phase))
            agree += sum(a == b for a, b in zip(modes_full, modes_phase, strict=True))
            total += len(modes_full)
    print(f"3. hexagonal N = 7, 5 spacings x 3 seeds: bond modes agree on {agree} of {total} bonds "
          f"({100 * agree / total:.1f} %), |R(phase) - R(full)| {np.mean(r_diff):.3f} on average, "
          f"{max(r_diff):.3f} at most; phase model {t_phase:.1f} s, full model (map) {t_full:.1f} s; {load()}")
    for n in (37, 100):
        t0 = time.perf_counter()
        lattice_atlas(BASE, "hexagonal", [n], [7.86], revolutions=revolutions, workers=1, progress=False)
        print(f"   phase model, hexagonal N = {n} ({n * (n - 1) // 2} pairs), 20 revolutions: "
              f"{time.perf_counter() - t0:.1f} s per lattice, one process")


def phase_model_lattice(centres: np.ndarray, free: np.ndarray, theta0: np.ndarray,
                        t_end: float) -> tuple[float, list[str]]:
    """(R, bond modes) of the lattice phase model from ``theta0``, as an atlas row computes them."""
    t, theta = integrate(lattice_phase_model(BASE, centres, free), theta0, t_end)
    return outcome(t, theta, centres, float(BASE.spinners[0].free_speed_rad_s))


if __name__ == "__main__":
    raise SystemExit(main())
