"""Benchmarks of the spinner model (issue 3 targets), each printed beside a baseline from the same run.

    .venv/bin/python bench/bench_sim.py [--skip-sweep] [--max-n 1000]

1. Kernel build for a new drive (target <= 0.1 s).
2. Reference run (2 spinners, 6 revolutions, RK45 rtol 1e-3 / atol 1e-6) once the
   kernel is built (target <= 0.1 s) versus the straightforward direct evaluation
   (the kernel's exact special functions at every step, no table; target >= 50x),
   and versus the vectorised-numpy table path.
3. Fig. 5b sweep: 40 d/lambda x 8 initial phases x 6 revolutions on 2 worker
   processes (target <= 60 s), versus the same tasks' serial time estimate.
4. Scale: N spinners on a square lattice (28 mm): cost per right-hand side and
   simulated seconds per wall second, with and without the distance cut-off, peak
   traced memory (tracemalloc), and the cut-off's torque error bound (target for
   N = 100: >= 10 simulated s per wall s).
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "spinner_sim"), str(ROOT / "ros2_ws" / "src" / "spinner_lab")]

from spinner_sim.atlas import mean_phase_sweep  # noqa: E402
from spinner_sim.geometry import lattice_centres_mm, point_mass_g  # noqa: E402
from spinner_sim.params import Drive, SimParams, Spinner  # noqa: E402

from spinner_sim import dynamics as D  # noqa: E402

SPACING_MM = 28.0


def best_of(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def bench_kernel_build() -> None:
    p = SimParams()
    m = point_mass_g(p.inertia_g_mm2)
    lo, hi = D.pair_distance_range_mm(p)
    times = []
    for k, f in enumerate((71.3, 88.8, 104.1)):
        drive = Drive(f, 1.2 + 0.1 * k)  # new drives: nothing cached
        t = time.perf_counter()
        D.force_table(p.fluid, drive, p.alpha, m, lo, hi)
        times.append(time.perf_counter() - t)
    table = D.force_table(p.fluid, p.drive, p.alpha, m, lo, hi)
    t = time.perf_counter()
    for k in range(100):
        D.force_table(p.fluid, Drive(p.drive.frequency_hz, 1.0 + 0.005 * k), p.alpha, m, lo, hi)
    t_gamma = (time.perf_counter() - t) / 100
    print(f"new acceleration at a known frequency (table scaled by gamma^2): {t_gamma * 1e6:.0f} us")
    print(f"kernel build for a new drive over r in [{lo:.2f}, {hi:.2f}] mm: "
          f"{min(times) * 1e3:.1f} ms best, {max(times) * 1e3:.1f} ms worst (target <= 100 ms); "
          f"table error {table.max_rel_error_of_max:.2e} of max|F|")


def bench_reference_run() -> None:
    p = SimParams()
    fast = D.SpinnerModel(p)
    fast.simulate()  # warm: compiled kernel loaded, table built
    res = fast.simulate()
    t_fast = best_of(fast.simulate, 5)
    t_numpy = best_of(D.SpinnerModel(p, backend="numpy").simulate, 2)
    direct = D.SpinnerModel(p, force="exact")
    t = time.perf_counter()
    ref = direct.simulate()
    t_direct = time.perf_counter() - t
    dphi = float(np.max(np.abs(np.interp(ref.t_s, res.t_s, res.phi_rad) - ref.phi_rad)))
    print(f"reference run (2 spinners, 6 revolutions, {res.nfev} rhs evaluations): "
          f"{t_fast * 1e3:.1f} ms (target <= 100 ms)")
    print(f"  baseline direct exact evaluation (no table, {ref.nfev} evaluations): {t_direct:.2f} s "
          f"-> speed-up {t_direct / t_fast:.0f}x (target >= 50x); max |phi difference| {dphi:.1e} rad")
    print(f"  vectorised-numpy table path: {t_numpy * 1e3:.0f} ms ({t_numpy / t_fast:.1f}x the compiled path)")


def bench_sweep() -> None:
    base = SimParams()
    dl = np.linspace(5.0, 10.0, 40)
    mean_phase_sweep(base, dl[:1], n_initial=1, revolutions=0.1, workers=1, progress=False,
                     method_torques="direct")  # warm
    t = time.perf_counter()
    one = mean_phase_sweep(base, dl[::8], n_initial=2, revolutions=6.0, workers=1, progress=False,
                           method_torques="direct")
    t_serial_est = (time.perf_counter() - t) / len(one) * 320
    t = time.perf_counter()
    rows = mean_phase_sweep(base, dl, n_initial=8, revolutions=6.0, workers=2, progress=True,
                            method_torques="direct")
    t_sweep = time.perf_counter() - t
    deaths = sum(r["amplitude_death"] for r in rows)
    print(f"Fig. 5b sweep, 40 d/lambda x 8 phases x 6 revolutions = {len(rows)} runs on 2 processes: "
          f"{t_sweep:.1f} s (target <= 60 s); serial estimate from 10 runs {t_serial_est:.1f} s; "
          f"{deaths} runs end in amplitude death")


def lattice_params(n: int, cutoff_mm: float | None) -> SimParams:
    spinners = tuple(Spinner(tuple(c), theta0_rad=0.1 * k) for k, c in enumerate(lattice_centres_mm(n, SPACING_MM)))
    return SimParams(spinners=spinners, cutoff_mm=cutoff_mm)


def bench_scale(max_n: int) -> None:
    cutoff = 4.0 * SPACING_MM
    print(f"scale: square lattice at {SPACING_MM} mm; cut-off {cutoff:.0f} mm (4 spacings) or all pairs")
    print(f"{'N':>5} {'cut-off':>8} {'pairs':>7} {'rhs ms':>8} {'sim s/wall s':>13} {'peak MB':>8} "
          f"{'bound/tau_p':>12}")
    for n in (2, 10, 30, 100, 300, 1000):
        if n > max_n:
            break
        for cut in (None, cutoff):
            if cut is None and n > 300:
                continue
            params = lattice_params(n, cut)
            tracemalloc.start()
            model = D.SpinnerModel(params)
            theta = np.array([s.theta0_rad for s in params.spinners])
            model.torques(theta)
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
            y = model.initial_state()
            t_rhs = best_of(lambda m=model, y=y: m.rhs(0.0, y), 3)
            span = 20.0 if n <= 100 else 2.0
            walls = []
            for _ in range(2 if n <= 100 else 1):  # best of two where it is cheap: the machine is shared
                t = time.perf_counter()
                res = model.simulate(t_end_s=span)
                walls.append(time.perf_counter() - t)
            wall = min(walls)
            bound = D.cutoff_error_bound(model).relative.max() if cut is not None else 0.0
            cut_text = f"{cut:.0f} mm" if cut else "none"
            print(f"{n:>5} {cut_text:>8} {len(model.pairs):>7} {t_rhs * 1e3:>8.3f} "
                  f"{span / wall:>13.1f} {peak / 2**20:>8.1f} {bound:>12.2e}   ({res.nfev} rhs over {span:g} s)")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--skip-sweep", action="store_true", help="skip the Fig. 5b sweep (about 30 s)")
    ap.add_argument("--max-n", type=int, default=1000, help="largest lattice of the scale benchmark")
    args = ap.parse_args()
    print(f"load average before: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores (timings scale with it)")
    bench_kernel_build()
    bench_reference_run()
    if not args.skip_sweep:
        bench_sweep()
    bench_scale(args.max_n)
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print(f"process peak resident memory {peak_mb:.0f} MB; load average after: {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
