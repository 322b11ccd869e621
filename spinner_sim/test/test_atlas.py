"""Atlases of the model: mapped against direct torques on random points, f and gamma axes, pictures, Dask."""

import csv
import math

import atlas_reference
import distributed
import numpy as np
import pytest
from spinner_sim.params import SimParams

from spinner_sim import atlas

BASE = SimParams()


INPUTS = ("d_over_lambda", "d_mm", "delta_omega_rad_s", "phi0_rad", "frequency_hz", "gamma_g")


def _same_inputs(a: dict, b: dict) -> bool:
    """The same run: each input present in both and equal to 1e-12, or absent from both."""
    return all((k in a) == (k in b) and (k not in a or a[k] == pytest.approx(b[k], rel=1e-12)) for k in INPUTS)


def test_the_stored_direct_reference_is_what_the_direct_method_gives_today():
    """A sample of the stored direct rows (atlas_reference.py), recomputed with the direct sums: same rows."""
    band, phase = atlas_reference.points()
    stored = atlas_reference.read_reference()
    sample_band = {"d_over_lambda": band["d_over_lambda"][:2], "delta_omega_rad_s": band["delta_omega_rad_s"]}
    sample_phase = {"d_over_lambda": phase["d_over_lambda"][:4], "phi0_rad": phase["phi0_rad"]}
    fresh = atlas_reference.rows("direct", sample_band, sample_phase)
    expected = stored[:8] + stored[100:116]  # the band's first 2 d (x 4), the phase sweep's first 4 d (x 4)
    assert len(fresh) == len(expected) == 24
    for got, ref in zip(fresh, expected, strict=True):
        assert _same_inputs(got, ref), (got, ref)
        assert got["mode"] == ref["mode"]
        # the same runs repeated agree exactly, but at the paper's rtol 1e-3 a run's last digits depend on the
        # batch it is integrated in (measured: 2.9e-7 rad in mean phase, 1.1e-7 rad/s in drift rate)
        if "mean_phase_rad" in ref:
            assert got["mean_phase_rad"] == pytest.approx(ref["mean_phase_rad"], abs=1e-6)
        if "drift_rate_rad_s" in ref:
            assert got["drift_rate_rad_s"] == pytest.approx(ref["drift_rate_rad_s"], abs=1e-5)


def test_mapped_atlases_agree_with_the_direct_sums_on_500_random_points():
    """Modes identical for >= 99.5 %; where they agree, mean phases within 1e-3 rad.

    100 locking-band runs (20 revolutions) and 400 mean-phase runs (6 revolutions) at random
    spacings, Delta Omega and phi(0) (atlas_reference.points), computed with maps now and compared
    with the direct sums' stored rows (checked against the direct method by the test above).
    """
    direct = atlas_reference.read_reference()
    mapped = atlas_reference.rows("map", *atlas_reference.points())
    assert len(direct) == len(mapped) == 500
    for a, b in zip(direct, mapped, strict=True):
        assert _same_inputs(a, b), (a, b)
    same = [a["mode"] == b["mode"] for a, b in zip(direct, mapped, strict=True)]
    assert sum(same) >= 0.995 * 500, [(a, b) for a, b, s in zip(direct, mapped, same, strict=True) if not s]
    phases = [(a, b) for a, b, s in zip(direct, mapped, same, strict=True) if s and "mean_phase_rad" in a]
    off = [(a, b) for a, b in phases if abs(a["mean_phase_rad"] - b["mean_phase_rad"]) >= 1e-3]
    assert len(phases) >= 390 and not off, off
    kinds = {r["mode"] for r in direct}
    assert {"in-phase", "intermediate", "drift", "amplitude-death"} <= kinds  # the points cover the regimes


def test_frequency_and_gamma_axes_and_the_new_columns():
    rows = atlas.locking_band(BASE, [7.0, 8.0], [-0.04, 0.0], revolutions=8.0, frequency_hz=[70.0, 90.0],
                              gamma_g=[0.0, 1.6], workers=1, progress=False)
    assert len(rows) == 16
    assert list(rows[0]) == ["d_over_lambda", "d_mm", "delta_omega_rad_s", "mode", "locked", "drift_rate_rad_s",
                             "frequency_hz", "gamma_g"]
    assert [(r["frequency_hz"], r["gamma_g"]) for r in rows[::4]] == [(70.0, 0.0), (70.0, 1.6), (90.0, 0.0),
                                                                     (90.0, 1.6)]
    # d = (d/lambda) lambda(f): lambda = 4.212 mm at 70 Hz, 3.5625 mm at 90 Hz (MODEL_NOTES.md)
    assert rows[0]["d_mm"] == pytest.approx(7.0 * 4.212, rel=1e-3) and rows[8]["d_mm"] == pytest.approx(7.0 * 3.5625,
                                                                                                           rel=1e-3)
    no_drive = [r for r in rows if r["gamma_g"] == 0.0]
    assert all(r["mode"] == "drift" for r in no_drive if r["delta_omega_rad_s"] != 0.0)  # no waves, no coupling
    coupled = [r for r in rows if r["gamma_g"] == 1.6 and r["delta_omega_rad_s"] == 0.0]
    assert all(r["locked"] for r in coupled)
    with pytest.raises(ValueError, match="frequency_hz"):
        atlas.locking_band(BASE, [7.0], [0.0], frequency_hz=[-70.0], workers=1, progress=False)
    with pytest.raises(ValueError, match="method_torques"):
        atlas.locking_band(BASE, [7.0], [0.0], method_torques="fast", workers=1, progress=False)


def test_rows_do_not_depend_on_how_runs_are_grouped_into_tasks():
    kwargs = {"n_initial": 5, "revolutions": 2.0, "progress": False}
    one = atlas.mean_phase_sweep(BASE, [5.0, 7.86], workers=1, **kwargs)
    split = atlas.mean_phase_sweep(BASE, [5.0, 7.86], workers=4, **kwargs)  # groups cut into smaller tasks
    assert one == split


def test_atlas_pictures_and_the_force_envelope(tmp_path):
    band = atlas.locking_band(BASE, np.linspace(6.5, 8.5, 5), np.linspace(-0.03, 0.03, 7), revolutions=20.0,
                              workers=2, progress=False)
    atlas.write_rows_csv(band, tmp_path / "b.csv")
    assert [float(r["drift_rate_rad_s"]) for r in csv.DictReader(open(tmp_path / "b.csv"))] == \
        [r["drift_rate_rad_s"] for r in band]
    atlas.plot_locking_band(band, tmp_path / "b.png")
    assert (tmp_path / "b.png").read_bytes()[:4] == b"\x89PNG"
    xs = np.array([0.0, 1.0, 2.0])
    ys = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
    locked = np.array([[0, 0, 0], [0, 1, 0], [1, 1, 1], [0, 1, 0], [0, 0, 0]], dtype=bool)
    envelope = np.array([1.0, 2.0, 0.25])
    # half-widths 0.5, 1.5, 0.5 (edges half a step past the locked cells) under envelopes 1, 2, 0.25
    assert atlas.band_envelope(xs, ys, locked, envelope) == 2.0
    assert atlas.band_envelope(xs, ys, np.ones_like(locked), envelope) is None  # no closed band: nothing to scale
    e = atlas.force_envelope_n(BASE, 90.0, 1.6, np.array([17.8, 28.0, 35.6]))
    assert np.all(np.diff(e) < 0) and 1e-10 < e[0] < 1e-7  # decays with distance; nanonewtons
    phase = atlas.mean_phase_sweep(BASE, [5.0, 8.0], n_initial=3, revolutions=3.0, gamma_g=[1.2, 1.6], workers=1,
                                   progress=False)
    assert any(r["amplitude_death"] for r in phase)
    atlas.plot_mean_phase_sweep(phase, tmp_path / "p.png")
    assert (tmp_path / "p.png").read_bytes()[:4] == b"\x89PNG"


def test_dask_worker_processes_give_the_local_rows():
    """A scheduler and two worker processes (distributed.LocalCluster with processes), by address."""
    kwargs = {"revolutions": 5.0, "progress": False}
    dl, dw = [6.0, 7.86, 9.0], [-0.03, 0.0, 0.01]
    local_band = atlas.locking_band(BASE, dl, dw, workers=1, **kwargs)
    local_phase = atlas.mean_phase_sweep(BASE, dl, n_initial=2, workers=1, **kwargs)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        with distributed.Client(c) as client:
            pids = set(client.run(lambda: __import__("os").getpid()).values())
        assert len(pids) == 2 and all(p != __import__("os").getpid() for p in pids)
        band = atlas.locking_band(BASE, dl, dw, scheduler_address=c.scheduler_address, **kwargs)
        phase = atlas.mean_phase_sweep(BASE, dl, n_initial=2, scheduler_address=c.scheduler_address, **kwargs)
    assert band == local_band and phase == local_phase
    assert {r["mode"] for r in band} >= {"drift"} and not math.isnan(phase[0]["mean_phase_rad"])
