"""The stepped simulated rig: follows the drive, matches the one-shot model, validates resets."""

import numpy as np
import pytest
from spinner_sim.dynamics import SpinnerModel
from spinner_sim.params import SimParams
from spinner_sim.rig import DriveAssumption, SimRig


def test_stepping_matches_one_shot_integration_at_the_reference_drive():
    params = SimParams()
    rig = SimRig(params)
    for k in range(1, 201):
        rig.advance_to(0.1 * k)
    one_shot = SpinnerModel(params).simulate(t_end_s=20.0, t_eval_s=np.array([20.0]))
    assert rig.theta_rad == pytest.approx(one_shot.theta_rad[-1], abs=2e-3)


def test_without_drive_spinners_spin_down_and_stay_at_rest():
    rig = SimRig(SimParams())
    rig.set_drive(90.0, 0.0)
    rig.advance_to(10.0)
    assert np.all(np.abs(rig.omega_rad_s) < 1e-5)  # 0.19 exp(-10 / 0.53) ~ 1e-9, plus solver tolerance
    theta = rig.theta_rad
    rig.advance_to(20.0)
    assert rig.theta_rad == pytest.approx(theta, abs=1e-4)


def test_free_speed_follows_gamma_squared_by_default():
    rig = SimRig(SimParams())
    rig.set_drive(90.0, 0.8)
    assert rig.free_speeds_rad_s() == pytest.approx([0.19 / 4, 0.19 / 4])
    rig = SimRig(SimParams(), DriveAssumption(free_speed_exponent=1.0))
    rig.set_drive(90.0, 0.8)
    assert rig.free_speeds_rad_s() == pytest.approx([0.19 / 2, 0.19 / 2])


def test_weaker_drive_weakens_the_coupling():
    """Half the acceleration: a quarter of the wave torque at the same angles."""
    strong, weak = SimRig(SimParams()), SimRig(SimParams())
    weak.set_drive(90.0, 0.8)
    y = strong.y.copy()
    n = strong.n
    tau_strong = (strong._rhs(0.0, y)[n:] - (strong.free_speeds_rad_s() - y[n:]) / 0.53) * 0.64
    tau_weak = (weak._rhs(0.0, y)[n:] - (weak.free_speeds_rad_s() - y[n:]) / 0.53) * 0.64
    assert tau_weak == pytest.approx(tau_strong / 4, rel=1e-9)
    assert np.all(np.abs(tau_strong) > 0)


def test_frequency_change_rebuilds_the_kernel_only_when_f_moves():
    rig = SimRig(SimParams())
    rig.set_drive(90.01, 1.6)
    assert rig.kernel_builds == 1
    rig.set_drive(70.0, 1.6)
    assert rig.kernel_builds == 2


@pytest.mark.parametrize(("f_hz", "gamma_g"), [(float("nan"), 1.6), (-3.0, 1.6), (90.0, -0.1), (90.0, float("inf"))])
def test_invalid_drive_is_refused(f_hz, gamma_g):
    with pytest.raises(ValueError, match="drive"):
        SimRig(SimParams()).set_drive(f_hz, gamma_g)


def test_reset_validates_and_applies():
    rig = SimRig(SimParams())
    rig.advance_to(1.0)
    with pytest.raises(ValueError, match="theta_rad must hold 2"):
        rig.reset(np.array([0.0, 1.0, 2.0]))
    with pytest.raises(ValueError, match="finite"):
        rig.reset(np.array([0.0, np.nan]))
    rig.reset(np.array([0.5, 0.1]), np.array([0.0, 0.0]), restart_time=True)
    assert rig.t_s == 0.0 and rig.theta_rad == pytest.approx([0.5, 0.1]) and rig.omega_rad_s == pytest.approx([0, 0])
    with pytest.raises(ValueError, match="backwards"):
        rig.advance_to(1.0) or rig.advance_to(0.5)


def test_the_rig_with_torque_maps_follows_the_direct_rig_and_rebuilds_on_a_new_frequency():
    direct, mapped = SimRig(SimParams()), SimRig(SimParams(), method_torques="map")
    for rig in (direct, mapped):
        rig.advance_to(20.0)
        rig.set_drive(70.0, 1.2)
        rig.advance_to(40.0)
    assert mapped.kernel_builds == 2 and mapped._model.maps is not None
    assert mapped.theta_rad == pytest.approx(direct.theta_rad, abs=2e-3)  # integration error at rtol 1e-3
    with pytest.raises(ValueError, match="method_torques"):
        SimRig(SimParams(), method_torques="fast")
