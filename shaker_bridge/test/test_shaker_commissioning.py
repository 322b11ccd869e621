"""Commissioning on the simulated plant: the map it measures, its file, its refusals; the operator's quick stop."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

import numpy as np
import pytest
from shaker_bridge.backends.sim import SimBackend
from shaker_bridge.commissioning import CommissioningAborted, CommissionSettings, check_rest, commission
from shaker_bridge.commissioning_file import commissioning_problems, load_commissioning, write_commissioning
from shaker_bridge.safety import FaradayTable, SafetyCeiling
from shaker_bridge.states import ShakerState
from shaker_test_helpers import make_controller, run_for

F_HZ = (40.0, 50.0, 80.0, 120.0)


def _sweep(sim: SimBackend, stop=lambda: None, **kw):
    sim.start()
    return commission(sim, CommissionSettings(f_hz=F_HZ, **kw), sim.true_calibration(),
                      SafetyCeiling(FaradayTable.load()), stop)


def test_sweep_measures_the_plants_drive_per_g_skips_mains_and_ends_at_zero(tmp_path):
    sim = SimBackend(seed=3)
    result = _sweep(sim)
    assert [p.f_hz for p in result.points] == [40.0, 80.0, 120.0]  # 50 Hz: mains pickup on the fundamental
    for p in result.points:
        assert p.drive_per_g_v_per_g == pytest.approx(sim.true_drive_per_g(p.f_hz, p.t_s, p.drive_v), rel=2e-3)
        assert p.gamma_g == pytest.approx(min(0.2, 0.5 * SafetyCeiling(FaradayTable.load()).gamma_max_g(p.f_hz)),
                                          rel=0.05)
    assert abs(result.points[0].amplitude_ratio - 1) < 0.01 and max(result.points[0].thd) < 0.01
    assert 0.002 < result.noise_floor_g[0] < 0.005  # the plant's 0.003 g sensor noise (+ mains pickup)
    daq = sim.device_info()
    path = write_commissioning(tmp_path, result, CommissionSettings(f_hz=F_HZ), daq, (0.1, -0.1), 10_000.0,
                               ("A", "B"), "water-glycerol")
    c = load_commissioning(tmp_path)
    assert c.path == path and c.daq == daq and c.sensitivity_v_per_g == (0.1, -0.1) and c.fluid == "water-glycerol"
    assert np.allclose(c.drive_map.drive_per_g, result.drive_map().drive_per_g, rtol=1e-12)
    assert commissioning_problems(c, daq, (0.1, -0.1), max_age_days=1.0) == []
    later = datetime.now(UTC) + timedelta(days=40)
    problems = commissioning_problems(c, {**daq, "seed": 4}, (0.1, 0.1), max_age_days=30.0, now=later)
    assert len(problems) == 3 and "seed" in problems[0] and "sensor 1" in problems[1] and "days" in problems[2]


def test_a_dead_sensor_a_swapped_sensor_or_a_stop_request_ends_the_sweep_at_zero_drive():
    sim = SimBackend(seed=1)
    sim.inject("accel_loss", 0.0, channel=0)
    with pytest.raises(CommissioningAborted, match=r"nearly silent|ACCEL_LOSS"):
        _sweep(sim)
    sim = SimBackend(seed=1)
    sim.inject("accel_polarity", 3.0, channel=1)
    with pytest.raises(CommissioningAborted, match="SENSOR_POLARITY") as info:
        _sweep(sim)
    assert info.value.points == ()
    calls = []
    sim = SimBackend(seed=1)
    with pytest.raises(CommissioningAborted, match="interrupted") as info:
        _sweep(sim, stop=lambda: calls.append(1) or ("interrupted" if len(calls) > 60 else None))
    n = sim.block_size
    tail = [sim.exchange(np.zeros(n)).truth["drive_v"] for _ in range(2)]
    assert np.all(np.concatenate(tail) == 0.0)  # what the sweep queued last was zero


def test_check_rest_names_a_silent_or_noisy_sensor():
    rng = np.random.default_rng(0)
    live = 0.003 * rng.standard_normal((2, 10_000))
    assert check_rest(live) == []
    dead = live * np.array([[1.0], [0.01]])
    assert "sensor 1 is nearly silent" in check_rest(dead)[0]
    assert "noise" in check_rest(live * 30)[0]


def test_operator_stop_reaches_zero_drive_within_its_taper_after_the_queued_block():
    ctl, _ = make_controller()
    assert ctl.set_drive(90.0, 1.0)[0]
    run_for(ctl, 2.0)
    assert ctl.stop(within_s=0.02)[0]
    recs = run_for(ctl, 0.3)
    played = np.concatenate([d for _, d in recs if d is not None])
    lead = ctl.backend.latency_blocks * ctl.n  # blocks already queued when the stop came
    assert np.max(np.abs(played[:lead])) > 0.5
    assert np.all(played[lead + round(0.02 * ctl.fs):] == 0.0)
    assert recs[-1][0].state is ShakerState.IDLE
    assert not ctl.stop(within_s=-1.0)[0]
    ctl.request_stop(0.02)  # from another thread; a set point given after it supersedes it
    assert ctl.set_drive(90.0, 0.5)[0]
    assert run_for(ctl, 0.5)[-1][0].state is ShakerState.RAMPING
