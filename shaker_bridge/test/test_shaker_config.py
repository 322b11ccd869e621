import numpy as np
import pytest
from shaker_bridge.backends.base import ShakerBackend
from shaker_bridge.backends.sim import SimBackend
from shaker_bridge.config import build_config, calibration_from_signed


class _Hardware(ShakerBackend):
    """Stands in for a hardware backend (never started)."""

    def start(self): ...
    def exchange(self, drive_v): ...
    def recover(self): ...
    def stop(self): ...


def test_sim_defaults_use_commissioned_calibration_and_shipped_map():
    sim = SimBackend(seed=7)
    cfg = build_config(sim, heartbeat_timeout_s=0.5, gain_exponent=0.4)
    assert cfg.calibration.sensitivity_v_per_g == sim.true_sensitivity_v_per_g
    assert cfg.drive_map.covers(90.0) and cfg.limits.heartbeat_timeout_s == 0.5 and cfg.gain_exponent == 0.4


def test_hardware_needs_calibration_and_drive_map(tmp_path):
    hw = _Hardware()
    with pytest.raises(ValueError, match="calibration_v_per_g is required"):
        build_config(hw)
    with pytest.raises(ValueError, match="drive_map_path is required"):
        build_config(hw, calibration_v_per_g=(0.1, -0.1))


def test_signed_calibration_gives_sign_and_rejects_zero():
    cal = calibration_from_signed((0.101, -0.099))
    assert cal.sign == (1, -1) and np.allclose(cal.sensitivity_v_per_g, (0.101, 0.099))
    with pytest.raises(ValueError, match="non-zero"):
        calibration_from_signed((0.1, 0.0))
