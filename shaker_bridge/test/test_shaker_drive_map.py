import numpy as np
import pytest
from shaker_bridge.backends.sim import SimBackend
from shaker_bridge.drive_map import DEFAULT_SIM_MAP, DriveMap, commission_sweep


def test_map_interpolates_in_log_and_refuses_outside_range(tmp_path):
    m = DriveMap(np.array([50.0, 100.0]), np.array([1.0, 4.0]))
    assert m(75.0) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="outside the drive map"):
        m(120.0)
    m.save(tmp_path / "m.csv", "a comment")
    back = DriveMap.load(tmp_path / "m.csv")
    assert np.array_equal(back.f_hz, m.f_hz) and np.array_equal(back.drive_per_g, m.drive_per_g)
    with pytest.raises(ValueError, match="increasing"):
        DriveMap(np.array([2.0, 1.0]), np.array([1.0, 1.0]))


def test_commissioning_sweep_measures_the_sim_plant_and_matches_the_shipped_map():
    rig = SimBackend(seed=0)
    rig.start()
    m = commission_sweep(rig, [60.0, 90.0], rig.true_calibration())
    # the plant's linear acceleration per volt at 90 Hz is ~1.05 g/V (suspension and platform modes)
    assert 1 / m(90.0) == pytest.approx(1.05, rel=0.05)
    shipped = DriveMap.load(DEFAULT_SIM_MAP)
    assert m(60.0) == pytest.approx(shipped(60.0), rel=0.01) and m(90.0) == pytest.approx(shipped(90.0), rel=0.01)
