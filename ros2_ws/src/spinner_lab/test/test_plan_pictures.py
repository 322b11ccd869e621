"""The plan's summary pictures (ROS-free): which ones a plan's results call for, and that each is a real image."""

import math

import matplotlib.image
import numpy as np
from spinner_lab.plans.pictures import fan, write_pictures
from spinner_lab.plans.step_analysis import PairSamples


def _row(label, d_over_lambda=7.9, delta_omega=0.0, mode="anti-phase", phase=1.0, f=90.0, **extra):
    return {"label": label, "measure": "phase", "frequency_hz": str(f), "gamma_g": "1.6", "d_mm": "28.0",
            "d_over_lambda": str(d_over_lambda), "delta_omega_rad_s": str(delta_omega), "mode": mode,
            "mean_phase_rad": str(phase), "std_phase_rad": "0.05", "drift_rate_rad_s": "0.0", **extra}


def _image(path):
    pixels = matplotlib.image.imread(path)
    assert pixels.shape[0] > 200 and pixels.std() > 0.01  # drawn, not blank
    return pixels


def test_a_spacing_sweep_gets_fig_3c_and_a_delta_omega_sweep_gets_fig_6g(tmp_path):
    rows = [_row(f"d{k}", d_over_lambda=7.5 + 0.3 * k, phase=0.1 * k, f=90.0 + k) for k in range(4)]
    rows += [_row("w1", delta_omega=0.01, f=80.0), _row("w2", delta_omega=0.05, mode="drift", phase="nan", f=81.0,
                                                        drift_rate_rad_s="0.04")]
    rows.append({"label": "tau", "measure": "spin_down", "d_over_lambda": "3.0"})  # not a phase step: left out
    paths = write_pictures(tmp_path, rows, [], model=[(7.5, 0.0), (8.0, 0.5), (8.4, 1.0)])
    assert [p.name for p in paths] == ["phase_vs_d.png", "lock_drift_vs_delta_omega.png"]
    for p in paths:
        _image(p)
    assert write_pictures(tmp_path / "none", [_row("only")], []) == []


def test_the_fan_draws_each_trial_from_its_start(tmp_path):
    t = np.arange(0.0, 300.0, 1.0 / 3.0)
    w = 2 * math.pi / 33.0
    samples, rows = [], []
    for k, phi_end in enumerate((0.0, math.pi / 3)):  # two trials, one to each branch
        start = 1000.0 * k
        phi = phi_end + (math.pi / 6 - phi_end) * np.exp(-t / 60.0)
        samples.append(np.column_stack([start + t, w * t, w * t + phi, np.full_like(t, w), np.full_like(t, w)]))
        rows.append(_row(f"trial{k}", t_start_s=str(start + 200.0), settle_s="200.0", t_end_s=str(start + t[-1])))
    arr = np.vstack(samples)
    both = PairSamples(arr[:, 0], arr[:, 1:3], arr[:, 3:5])
    path = fan(tmp_path / "bistability_fan.png", rows, {"trial0": both, "trial1": both})
    _image(path)
