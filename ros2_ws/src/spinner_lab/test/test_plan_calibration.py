"""The calibration plans' core (ROS-free): decay fits, the free-speed law, the pooled calibration, the rig's
calibration written (comments kept) and read back by a simulated run of that rig, and the frame-rate refusal."""

import math

import numpy as np
import pytest
import yaml
from spinner_common.params import ConfigError
from spinner_lab import run_config
from spinner_lab.plans import plan_file
from spinner_lab.plans.calibration import (
    calibration_of,
    decay_window,
    fit_decay,
    fit_free_speed_law,
    write_rig_calibration,
)

RNG = np.random.default_rng(7)


def _decay(tau_s=0.53, omega0=0.19, rate_hz=30.0, noise=0.0, lag_s=0.2):
    """Steady speed, then (after ``lag_s`` of the drive lingering at full speed) the exponential decay."""
    t = np.arange(-1.0, 4.0, 1.0 / rate_hz)
    w = np.where(t < lag_s, omega0, omega0 * np.exp(-(t - lag_s) / tau_s))
    return t, w + noise * RNG.standard_normal(t.size)


def test_a_decay_fit_recovers_tau_and_picks_the_decay_out_of_the_samples():
    t, w = _decay()
    window = decay_window(t, w, 0.19)
    assert t[window[0]] > 0.2 and w[window[-1]] > 0.05 * 0.19 > w[window[-1] + 1]  # after the drive, above noise
    fit = fit_decay(t[window], w[window])
    assert fit.tau_nu_s == pytest.approx(0.53, rel=1e-6) and fit.samples == window.size
    t, w = _decay(noise=0.002)  # a tracker's speed noise: tau still within 2 %, with a matching error
    window = decay_window(t, w, 0.19)
    noisy = fit_decay(t[window], w[window])
    assert noisy.tau_nu_s == pytest.approx(0.53, rel=0.02) and 0 < noisy.tau_nu_err_s < 0.02
    t3, w3 = _decay(rate_hz=3.0)  # 3 fps: too few frames of the decay to fit
    assert math.isnan(fit_decay(t3[decay_window(t3, w3, 0.19)], w3[decay_window(t3, w3, 0.19)]).tau_nu_s)


def test_the_free_speed_law_is_fitted_per_spinner():
    gamma = np.array([1.0, 1.2, 1.4, 1.6])
    law = fit_free_speed_law(gamma, 0.19 * (gamma / 1.6) ** 1.7, 1.6)
    assert law.exponent == pytest.approx(1.7, rel=1e-9) and law.omega_ref_rad_s == pytest.approx(0.19)
    with pytest.raises(ValueError, match="two accelerations"):
        fit_free_speed_law([1.6, 1.6], [0.19, 0.19], 1.6)


def test_results_pool_into_the_calibration():
    rows = [{"measure": "spin_down", "gamma_g": str(g), "tau_nu_1_s": str(t1), "tau_nu_2_s": str(t2),
             "omega0_1_rad_s": "0.1", "omega0_2_rad_s": "0.1"} for g, t1, t2 in
            ((1.2, 0.50, 0.52), (1.4, 0.54, 0.56), (1.6, "nan", 0.53))]
    rows += [{"measure": "free_speed", "gamma_g": str(g), "mean_speed_1_rad_s": str(0.19 * (g / 1.6) ** 2),
              "mean_speed_2_rad_s": str(0.2 * (g / 1.6) ** 2.2)} for g in (1.0, 1.3, 1.6)]
    rows.append({"measure": "phase", "gamma_g": "1.6", "mean_speed_1_rad_s": "0.01"})
    cal = calibration_of(rows, 1.6)
    assert cal["spin_down"]["tau_nu_s"] == pytest.approx(0.53) and cal["spin_down"]["fits"] == 5
    assert cal["spin_down"]["tau_nu_std_s"] == pytest.approx(np.std([0.5, 0.52, 0.54, 0.56, 0.53], ddof=1))
    assert cal["free_speed"]["exponent"] == pytest.approx(2.1)
    assert cal["sim"] == {"tau_nu_s": cal["spin_down"]["tau_nu_s"], "free_speed_exponent": pytest.approx(2.1),
                          "gamma_ref_g": 1.6}
    assert calibration_of([{"measure": "phase"}], 1.6) == {}


def test_the_rig_keeps_its_comments_and_a_simulated_run_of_it_uses_the_measured_values(tmp_path):
    rig = tmp_path / "rig.yaml"
    rig.write_text("# rig A, bath 2\nname: rig-A\ncamera: {frame_rate_hz: 30.0}  # the Mako\n")
    write_rig_calibration(rig, {"tau_nu_s": 0.47, "free_speed_exponent": 1.8, "gamma_ref_g": 1.6})
    text = rig.read_text()
    assert "# rig A, bath 2" in text and "# the Mako" in text
    run = run_config.from_dict({"rig": "rig.yaml", "sim": {"output": "model"}}, tmp_path)
    assert (run.sim_params["tau_nu_s"], run.sim_params["free_speed_exponent"]) == (0.47, 1.8)
    own = run_config.from_dict({"rig": "rig.yaml", "sim": {"tau_nu_s": 0.6}}, tmp_path)
    assert own.sim_params["tau_nu_s"] == 0.6  # the run's own value wins
    write_rig_calibration(rig, {"tau_nu_s": 0.5})  # a later spin-down replaces only its own key
    assert yaml.safe_load(rig.read_text())["sim"] == {"tau_nu_s": 0.5, "free_speed_exponent": 1.8,
                                                      "gamma_ref_g": 1.6}


def test_a_spin_down_at_3_fps_is_refused():
    raw = yaml.safe_load((plan_file.plans_dir() / "spin_down.yaml").read_text())
    assert plan_file.from_dict(raw).steps[0]["measure"] == "spin_down"
    raw["run"]["camera"]["frame_rate_hz"] = 3.0
    with pytest.raises(ConfigError) as err:
        plan_file.from_dict(raw)
    assert len(err.value.problems) == len(raw["steps"])
    assert "a spin_down needs camera.frame_rate_hz >= 30" in err.value.problems[0]
