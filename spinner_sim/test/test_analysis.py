"""Analyses of the model: torque maps, the mean-phase sweep, the locking band, parallel back ends."""

import csv
import math

import distributed
import numpy as np
import pytest
from spinner_sim.params import SimParams
from spinner_sim.sweep import run_tasks

from spinner_sim import analysis as A
from spinner_sim import atlas

BASE = SimParams()


def test_torque_map_anti_phase_is_balanced_and_death_needs_a_strongly_negative_sum():
    tm = A.torque_map(BASE, [5.0, 8.0], n_phi=7)
    assert tm.difference.shape == tm.total.shape == (2, 7)
    assert tm.phi_rad[-1] == pytest.approx(math.pi / 3)
    # anti-phase (phi = pi/3) is exactly symmetric: equal torques on both spinners
    assert np.all(np.abs(tm.difference[:, -1]) < 1e-9 * np.abs(tm.difference).max())
    # Fig. 7g: at d/lambda = 5 the summed wave torque beats the two self-propulsion torques
    assert tm.total[0, -1] < -2.0
    assert tm.total[1, -1] > -2.0


def test_torque_map_writers(tmp_path):
    tm = A.torque_map(BASE, [8.0], n_phi=5)
    A.write_torque_map_csv(tm, tmp_path / "t.csv")
    A.plot_torque_map(tm, tmp_path / "t.png")
    rows = list(csv.DictReader(open(tmp_path / "t.csv")))
    assert list(rows[0]) == ["d_over_lambda", "phi_rad", "dtau_over_tau_p", "sumtau_over_tau_p"]
    assert [float(r["dtau_over_tau_p"]) for r in rows] == tm.difference[0].tolist()
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"


def test_mean_phase_sweep_marks_amplitude_death_and_is_identical_in_parallel(tmp_path):
    kwargs = {"n_initial": 2, "revolutions": 3.0, "progress": False}
    dl = [5.0, 7.86]
    serial = atlas.mean_phase_sweep(BASE, dl, workers=1, **kwargs)
    parallel = atlas.mean_phase_sweep(BASE, dl, workers=2, **kwargs)
    assert serial == parallel
    assert [r["phi0_rad"] for r in serial] == [0.0, math.pi / 3, 0.0, math.pi / 3]
    death = {(r["d_over_lambda"], r["phi0_rad"]): r["amplitude_death"] for r in serial}
    assert death[(5.0, math.pi / 3)] and not death[(7.86, 0.0)]
    atlas.write_rows_csv(serial, tmp_path / "s.csv")
    atlas.plot_mean_phase_sweep(serial, tmp_path / "s.png")
    rows = list(csv.DictReader(open(tmp_path / "s.csv")))
    assert float(rows[1]["mean_phase_rad"]) == serial[1]["mean_phase_rad"]


def test_locking_band_locks_small_and_drifts_large_mismatch(tmp_path):
    rows = atlas.locking_band(BASE, [7.86], [-0.04, 0.0], revolutions=12.0, workers=1, progress=False)  # d = 28 mm
    assert [r["locked"] for r in rows] == [False, True]
    assert rows[0]["drift_rate_rad_s"] == pytest.approx(-0.037, abs=0.005)
    atlas.plot_locking_band(rows, tmp_path / "b.png")
    assert (tmp_path / "b.png").stat().st_size > 0


def _square(x):
    return x * x


def test_dask_cluster_gives_the_same_results_as_local_processes():
    tasks = list(range(6))
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as c:
        with distributed.Client(c) as client:
            on_dask = run_tasks(_square, tasks, scheduler_address=client, progress=False)
            by_address = run_tasks(_square, tasks, scheduler_address=c.scheduler_address, progress=False)
    assert on_dask == by_address == run_tasks(_square, tasks, workers=2, progress=False) == [t * t for t in tasks]


def test_dask_sweep_matches_the_local_sweep():
    kwargs = {"n_initial": 2, "revolutions": 2.0, "progress": False}
    local = atlas.mean_phase_sweep(BASE, [8.0], workers=1, **kwargs)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as c:
        on_dask = atlas.mean_phase_sweep(BASE, [8.0], scheduler_address=c.scheduler_address, **kwargs)
    assert on_dask == local


def test_bad_worker_count_and_progress_sizes_are_refused():
    with pytest.raises(ValueError, match="workers"):
        run_tasks(_square, [1], workers=0)
    with pytest.raises(ValueError, match="sizes"):
        run_tasks(_square, [1, 2], sizes=[3])
