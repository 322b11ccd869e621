"""Benchmark of the point-source force kernel (issue 3 "Kernel" target), baseline in the same run.

    .venv/bin/python bench/bench_kernel.py

1. Building the kernel for a new drive: PointSourceForce (dispersion roots) plus
   its ForceTable over the pair range d +- 2 R_max (d = 28 mm), for several drive
   frequencies (target <= 0.1 s each); also the wide range 0.5..100 mm. Wall and
   CPU time are printed (the machine is shared: wall >> CPU means contention),
   with each table's measured error bound relative to max|F| on its range.
2. Per call on the 24 x 24 point-pair distances of two reference spinners:
   table interpolation versus the direct (exact) evaluation, and their ratio.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "spinner_sim")]

from spinner_sim.geometry import max_radius_mm, point_mass_g, rotate, skeleton_mm  # noqa: E402
from spinner_sim.wave_force import PointSourceForce  # noqa: E402

SPACING_MM = 28.0
INERTIA_G_MM2 = 0.64  # MODEL_NOTES reference spinner
DRIVES = [(40.0, 1.0), (70.0, 1.1), (90.0, 1.6), (110.0, 1.6), (150.0, 2.0)]  # (f_hz, gamma_g)
WIDE_RANGE_MM = (0.5, 100.0)


def timed(fn, repeat: int) -> tuple[float, float, object]:
    """Median wall and CPU (this process) time of ``repeat`` calls, and the last result."""
    walls, cpus, out = [], [], None
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        walls.append(time.perf_counter() - w0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus), out


def per_call(fn, number: int, repeat: int = 5) -> float:
    """Best-of-``repeat`` mean time of ``number`` calls, seconds."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def pair_distances_mm(theta1_rad: float, theta2_rad: float) -> np.ndarray:
    """The 576 distances between the points of two co-chiral spinners SPACING_MM apart."""
    body = skeleton_mm("main", 1)
    p1 = rotate(body, theta1_rad)
    p2 = rotate(body, theta2_rad) + np.array([SPACING_MM, 0.0])
    return np.hypot(*(p1[:, None, :] - p2[None, :, :]).transpose(2, 0, 1)).ravel()


def main() -> int:
    mass = point_mass_g(INERTIA_G_MM2)
    r_max_body = max_radius_mm()
    pair_range = (SPACING_MM - 2 * r_max_body, SPACING_MM + 2 * r_max_body)
    print(f"point mass {mass:.6g} g, R_max {r_max_body:.4g} mm, pair range {pair_range[0]:.4g}..{pair_range[1]:.4g} mm")

    print("\n1. kernel build for a new drive (PointSourceForce + table), median of 5")
    print(f"{'f_hz':>6} {'gamma_g':>7} {'range_mm':>12} {'nodes':>6} {'wall_ms':>8} {'cpu_ms':>7} {'err/max|F|':>11}")
    builds = []
    for f_hz, gamma_g in DRIVES:
        for lo, hi in (pair_range, WIDE_RANGE_MM):

            def build(f_hz=f_hz, gamma_g=gamma_g, lo=lo, hi=hi):
                return PointSourceForce(f_hz=f_hz, gamma_g=gamma_g, point_mass_g=mass).table(lo, hi)

            dt, cpu, table = timed(build, repeat=5)
            if (lo, hi) == pair_range:
                builds.append(dt)
            print(
                f"{f_hz:6.0f} {gamma_g:7.2f} {f'{lo:.3g}..{hi:.3g}':>12} {table.n_nodes:6d} "
                f"{dt * 1e3:8.2f} {cpu * 1e3:7.2f} {table.max_rel_error_of_max:11.2e}"
            )
    worst = max(builds)
    verdict = "OK" if worst <= 0.1 else "MISSED"
    print(f"pair-range build: worst median wall {worst * 1e3:.2f} ms (target <= 100 ms): {verdict}")

    print("\n2. per call on 24 x 24 pair distances (90 Hz, 1.6 g, d = 28 mm)")
    psf = PointSourceForce(f_hz=90.0, gamma_g=1.6, point_mass_g=mass)
    table = psf.table(*pair_range)
    r = pair_distances_mm(0.3, 1.1)
    t_table = per_call(lambda: table(r), number=2000)
    t_exact = per_call(lambda: psf.exact(r), number=20)
    err = np.max(np.abs(table(r) - psf.exact(r))) / table.max_abs_force
    print(f"exact (baseline): {t_exact * 1e6:10.1f} us/call")
    print(f"table:            {t_table * 1e6:10.1f} us/call   (error on these r: {err:.2e} of max|F|)")
    print(f"speed-up table vs exact: {t_exact / t_table:.0f}x")
    print(f"one pair-range build = {worst / t_exact:.1f} exact 576-distance calls")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
