"""Every pair of an N-spinner record and the order parameter R(t) = |mean_j exp(3 i theta_j)|, offline and live.

The record is a real model run of three spinners on a line (28 mm apart, 90 Hz, 1.6 g); each
pair's mean phase is recomputed here with numpy from the angles (one-revolution trailing mean,
folded into [0, pi/3]), R with complex sums.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from spinner_common.status import SpinnerStatus
from spinner_lab.analysis.network import analyze_network, order_parameter
from spinner_lab.analysis.states import StateSample
from spinner_lab.live.sync_monitor import SyncMonitor
from spinner_sim.dynamics import SpinnerModel
from spinner_sim.params import Integrator, SimParams, Spinner

IDS = (1, 2, 3)


@pytest.fixture(scope="module")
def run():
    """Three spinners 28 mm apart on x, 8 revolutions at 3 fps, from theta = (0, 0.8, 0.3)."""
    spinners = tuple(Spinner(position_mm=(28.0 * k, 0.0), theta0_rad=t) for k, t in enumerate((0.0, 0.8, 0.3)))
    params = SimParams(spinners=spinners, integrator=Integrator(t_end_s=8 * 2 * math.pi / 0.19, sample_hz=3.0))
    return SpinnerModel(params, torques="map").simulate()


def _samples(run, lost: dict[int, int] | None = None) -> list[StateSample]:
    """The run as spinners/state frames; ``lost`` {frame: id} marks that spinner LOST at that frame."""
    out = []
    for k, (t, th, om) in enumerate(zip(run.t_s, run.theta_rad, run.omega_rad_s, strict=True)):
        states = {i: (float(th[j]), float(om[j]), int(SpinnerStatus.LOST) if (lost or {}).get(k) == i else 0, False)
                  for j, i in enumerate(IDS)}
        out.append(StateSample(round(t * 1e9), states, dict.fromkeys(IDS, "main")))
    return out


def _mean_phase(t_s, theta_i, theta_j, omega) -> float:
    """Folded one-revolution trailing mean of theta_j - theta_i at the end (window from the tail's mean |speed|)."""
    speed = float(np.mean(np.abs(omega[t_s.size // 2:])))
    window = round(2 * math.pi / speed / float(np.median(np.diff(t_s))))
    mean = float(np.mean((theta_j - theta_i)[-window:]))
    r = mean % (2 * math.pi / 3)
    return min(r, 2 * math.pi / 3 - r)


def test_every_pair_has_its_mean_phase_and_mode_and_r_is_the_complex_mean(run):
    warnings: list[str] = []
    net = analyze_network(_samples(run), 0.19, "spinners/state", warnings)
    assert [p.spinner_ids for p in net.pairs] == [(1, 2), (1, 3), (2, 3)]
    for p in net.pairs:
        i, j = (IDS.index(k) for k in p.spinner_ids)
        expected = _mean_phase(run.t_s, run.theta_rad[:, i], run.theta_rad[:, j], run.omega_rad_s[:, [i, j]])
        assert p.mean_phase_rad == pytest.approx(expected, abs=1e-9)
        assert p.mode == ("in-phase" if expected <= math.pi / 12 else
                          "anti-phase" if expected >= math.pi / 4 else "intermediate")
    r_t = np.array([abs(sum(complex(math.cos(3 * x), math.sin(3 * x)) for x in row)) / 3 for row in run.theta_rad])
    assert np.allclose(net.order_parameter, r_t, rtol=0, atol=1e-12)
    assert net.order_parameter_mean == pytest.approx(float(np.mean(r_t)), abs=1e-12)
    summary = net.summary()
    assert [e["spinner_ids"] for e in summary["spinner_pairs"]] == [[1, 2], [1, 3], [2, 3]]
    assert summary["order_parameter"] == pytest.approx(float(np.mean(r_t)), abs=1e-12)


def test_order_parameter_is_one_in_phase_and_zero_spread_over_the_period():
    assert order_parameter(np.array([0.1, 0.1 + 2 * math.pi / 3, 0.1 - 4 * math.pi / 3])) == pytest.approx(1.0)
    assert order_parameter(np.array([0.0, 2 * math.pi / 9, 4 * math.pi / 9])) == pytest.approx(0.0, abs=1e-15)
    assert order_parameter(np.zeros((5, 7))).shape == (5,)


def test_live_monitor_order_parameter_is_the_offline_one_frame_by_frame(run):
    samples = _samples(run, lost={10: 3, 11: 2})  # frames 10 and 11 do not hold every spinner usable
    net = analyze_network(samples, 0.19, "spinners/state", [])
    assert net.order_parameter.size == len(samples) - 2
    monitor = SyncMonitor(free_speed_rad_s=0.19)
    estimates = [monitor.add(s) for s in samples]
    last = estimates[-1]
    assert last.order_parameter_spinners == 3
    assert last.order_parameter == pytest.approx(float(net.order_parameter[-1]), abs=1e-15)
    assert last.order_parameter_mean == pytest.approx(net.order_parameter_mean, abs=1e-12)
    assert estimates[10] is not None and estimates[10].order_parameter == estimates[9].order_parameter  # held


def test_a_pair_without_enough_frames_is_left_out_with_a_warning(run):
    samples = _samples(run)
    for s in samples[3:]:
        del s.spinners[3]
    warnings: list[str] = []
    net = analyze_network(samples, 0.19, "spinners/state", warnings)
    assert [p.spinner_ids for p in net.pairs] == [(1, 2)]
    assert any("pair 1-3 not analysed" in w for w in warnings)
    assert net.order_parameter.size == 3


def test_analyze_of_a_simulate_csv_reports_every_pair_and_the_order_parameter(run, tmp_path):
    import yaml
    from spinner_lab.analysis.analyze import analyze_session
    from spinner_sim.cli import write_trajectory_csv

    csv = tmp_path / "three.csv"
    write_trajectory_csv(run, csv)
    analyze_session(csv, tmp_path / "out", plots=False)
    summary = yaml.safe_load((tmp_path / "out" / "summary.yaml").read_text())
    net = analyze_network(_samples(run), None, "three", [])
    assert summary["spinner_pairs"] == [p.summary() for p in net.pairs]
    r_t = np.abs(np.mean(np.exp(3j * run.theta_rad), axis=1))
    assert summary["order_parameter"] == pytest.approx(float(np.mean(r_t)), abs=1e-12)
