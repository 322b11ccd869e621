"""Benchmark of the atlases (issue 16 targets), each printed beside a baseline from the same run.

    .venv/bin/python bench/bench_sweep.py [--skip-dask] [--direct-sample 40]

1. Torque maps: build time, harmonics and measured error per spacing.
2. Ensembles: cost per 20-revolution run on one geometry, four ways: solve_ivp over
   the direct sums (the reference), solve_ivp over the map, the compiled RK45 one run
   per call, and the compiled RK45 over an ensemble of 100 runs in one call.
3. Locking-band atlas, 100 d/lambda x 100 Delta Omega = 10,000 runs of 20 revolutions,
   maps, all cores (target <= 60 s), and the direct method on a random sample of the
   same points, extrapolated to all 10,000.
4. Mean-phase atlas, 100 d/lambda x 32 phi(0) = 3,200 runs of 6 revolutions, maps, all
   cores (target <= 30 s), and the direct method's extrapolated time.
5. Dask: one locking-band atlas on a LocalCluster of worker processes, 1 worker and then
   2 workers (one thread each): speed-up of 2 over 1.
The machine may be shared: the load average is printed before and after (timings scale with it).
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT / "spinner_common"), str(ROOT / "spinner_sim")]

from spinner_sim.analysis import pair_params, wavelength_mm  # noqa: E402
from spinner_sim.dynamics import SpinnerModel  # noqa: E402
from spinner_sim.params import SimParams  # noqa: E402
from spinner_sim.sweep import default_workers  # noqa: E402

from spinner_sim import atlas  # noqa: E402

BASE = SimParams()
BAND = {"d_over_lambda": np.linspace(5.0, 10.0, 100), "delta_omega_rad_s": np.linspace(-0.03, 0.03, 100)}
PHASE = {"d_over_lambda": np.linspace(4.0, 12.0, 100), "n_initial": 32}


def load() -> str:
    return f"load average {os.getloadavg()[0]:.2f} / {os.getloadavg()[1]:.2f} (1 / 5 min) on {os.cpu_count()} cores"


def cpu_s() -> float:
    """CPU seconds of this process and of its finished children (the sweep's worker processes)."""
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def timed_cpu(fn):
    """(wall s, CPU s, result): on an idle machine wall ~ CPU / cores."""
    c0 = cpu_s()
    wall, out = timed(fn)
    return wall, cpu_s() - c0, out


def bench_maps() -> None:
    lam = wavelength_mm(BASE)
    print("1. torque maps (90 Hz, 1.6 g; default target 1e-9 of max|tau|)")
    SpinnerModel(pair_params(BASE, 20.0), torques="map")  # warm: compiled kernels, fine force table
    for dl in (4.0, 5.0, 7.86, 10.0, 12.0):
        dt, model = timed(lambda dl=dl: SpinnerModel(pair_params(BASE, dl * lam), torques="map"))
        (m,) = model.maps.maps
        print(f"   d/lambda {dl:5.2f}: K = {m.harmonics:2d} ({m.n_grid}^2 samples), measured error "
              f"{m.rel_error:.1e} of max|tau|, build {dt * 1e3:.0f} ms (with the pair's own table)")


def bench_ensembles() -> None:
    print("2. one geometry (d = 28 mm), 20 revolutions, per run:")
    runs = [pair_params(BASE, 28.0, (0.0, 0.0), (0.19, 0.19 + dw), revolutions=20)
            for dw in np.linspace(-0.03, 0.03, 100)]
    mapped = SpinnerModel(runs[0], torques="map")
    mapped.simulate_ensemble(runs[:2])  # warm
    t_end = runs[0].integrator.t_end_s
    t_eval = np.arange(0.0, t_end * (1 + 1e-12), 1.0 / 3.0)
    t_direct, _ = timed(lambda: [SpinnerModel(p).simulate() for p in runs[:5]])
    t_ivp_map, _ = timed(lambda: [mapped._solve_ivp(p, mapped.rhs, mapped.initial_state(), t_end, t_eval)
                                  for p in runs[:5]])
    t_one, _ = timed(lambda: [mapped.simulate_ensemble([p]) for p in runs[:20]])
    t_all, res = timed(lambda: mapped.simulate_ensemble(runs))
    nfev = np.mean([r.nfev for r in res])
    base = t_direct / 5
    print(f"   solve_ivp, direct sums (reference)   {base * 1e3:8.1f} ms")
    print(f"   solve_ivp, map                       {t_ivp_map / 5 * 1e3:8.1f} ms  ({base / (t_ivp_map / 5):5.1f}x)")
    print(f"   compiled RK45, map, one run per call {t_one / 20 * 1e3:8.2f} ms  ({base / (t_one / 20):5.1f}x)")
    print(f"   compiled RK45, map, 100 runs at once {t_all / 100 * 1e3:8.2f} ms  ({base / (t_all / 100):5.1f}x); "
          f"{nfev:.0f} evaluations per run, {t_all / 100 / nfev * 1e6:.2f} us each")


def direct_sample(kind: str, grid: dict, n: int, workers: int, revolutions: float) -> tuple[float, float]:
    """Direct-method wall and CPU time of n points of ``grid`` (n/4 random d/lambda x 4 random second-axis
    values) on ``workers`` processes, extrapolated to the whole grid."""
    rng = np.random.default_rng(16)
    dls = rng.choice(grid["d_over_lambda"], size=n // 4, replace=False)
    common = {"workers": workers, "progress": False, "method_torques": "direct"}
    if kind == "locking-band":
        total = len(grid["d_over_lambda"]) * len(grid["delta_omega_rad_s"])
        dws = rng.choice(grid["delta_omega_rad_s"], size=4, replace=False)
        t, cpu, rows = timed_cpu(lambda: atlas.locking_band(BASE, dls, dws, revolutions, **common))
    else:
        total = len(grid["d_over_lambda"]) * grid["n_initial"]
        phi = rng.choice(np.linspace(0.0, math.pi / 3.0, grid["n_initial"]), size=4, replace=False)
        t, cpu, rows = timed_cpu(lambda: atlas.mean_phase_sweep(BASE, dls, phi0_rad=phi, revolutions=revolutions,
                                                                **common))
    return t / len(rows) * total, cpu / len(rows) * total


def bench_atlases(n_direct: int) -> None:
    workers = default_workers()
    atlas.locking_band(BASE, [7.0], [0.0], 1.0, workers=workers, progress=False)  # warm the worker-side caches
    print(f"3. locking-band atlas 100 x 100 (10,000 runs of 20 revolutions), maps, {workers} processes; {load()}")
    t_band, cpu, rows = timed_cpu(lambda: atlas.locking_band(BASE, **BAND, revolutions=20.0, workers=workers))
    locked = sum(r["locked"] for r in rows)
    print(f"   {len(rows)} runs in {t_band:.1f} s (target <= 60 s), {cpu:.1f} CPU s in all processes; {locked} locked")
    t_ref, cpu_ref = direct_sample("locking-band", BAND, n_direct, workers, 20.0)
    print(f"   direct method, {n_direct} sampled points on {workers} processes, extrapolated: {t_ref:.0f} s, "
          f"{cpu_ref:.0f} CPU s -> speed-up {t_ref / t_band:.0f}x (wall), {cpu_ref / cpu:.0f}x (CPU)")
    print(f"4. mean-phase atlas 100 x 32 (3,200 runs of 6 revolutions), maps, {workers} processes; {load()}")
    t_phase, cpu, rows = timed_cpu(lambda: atlas.mean_phase_sweep(BASE, **PHASE, revolutions=6.0, workers=workers))
    deaths = sum(r["amplitude_death"] for r in rows)
    print(f"   {len(rows)} runs in {t_phase:.1f} s (target <= 30 s), {cpu:.1f} CPU s in all processes; "
          f"{deaths} end in amplitude death")
    t_ref, cpu_ref = direct_sample("mean-phase", PHASE, n_direct, workers, 6.0)
    print(f"   direct method, {n_direct} sampled points, extrapolated: {t_ref:.0f} s, {cpu_ref:.0f} CPU s "
          f"-> speed-up {t_ref / t_phase:.0f}x (wall), {cpu_ref / cpu:.0f}x (CPU)")


def bench_dask() -> None:
    import distributed

    grid = {"d_over_lambda": np.linspace(5.0, 10.0, 40), "delta_omega_rad_s": np.linspace(-0.03, 0.03, 50)}
    print(f"5. Dask LocalCluster with worker processes (1 thread each), locking band 40 x 50 = 2,000 runs; {load()}")
    times = {}
    for n in (1, 2):
        with distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None) as c:
            atlas.locking_band(BASE, [7.0, 8.0], [0.0, 0.01], 1.0, scheduler_address=c.scheduler_address,
                               progress=False)  # warm every worker
            times[n], _ = timed(lambda c=c: atlas.locking_band(BASE, **grid, revolutions=20.0,
                                                                    scheduler_address=c.scheduler_address,
                                                                    progress=False))
        print(f"   {n} worker process{'es' if n > 1 else ''}: {times[n]:.1f} s")
    print(f"   speed-up of 2 workers over 1: {times[1] / times[2]:.2f}x")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--skip-dask", action="store_true", help="skip the Dask worker-process comparison")
    ap.add_argument("--direct-sample", type=int, default=40,
                    help="points of each atlas run with the direct method (a multiple of 4)")
    args = ap.parse_args()
    print(f"before: {load()}")
    bench_maps()
    bench_ensembles()
    bench_atlases(max(4, args.direct_sample // 4 * 4))
    if not args.skip_dask:
        bench_dask()
    print(f"after: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
