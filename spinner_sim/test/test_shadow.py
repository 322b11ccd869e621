"""The shadow simulation (spinner_sim.shadow): prediction on matched parameters, the free-speed fit, the flag.

The plant is the simulated rig (spinner_sim.rig.SimRig) sampled at the tracker's 3 fps; the shadow sees only
its sampled angles and speeds and the drive, as the shadow node does.
"""

import dataclasses
import math

import numpy as np
import pytest
from spinner_common.phase import fold_phase
from spinner_sim.params import SimParams
from spinner_sim.rig import SimRig
from spinner_sim.shadow import Shadow, ShadowSettings, time_to_lock

BELIEF = SimParams()  # 90 Hz, 1.6 g, d = 28 mm, Omega = 0.19 rad/s (MODEL_NOTES.md reference run)
FPS = 3.0
RUN_S = 150.0
REVOLUTION_S = 2.0 * math.pi / 0.19
LEAD_S = 30.0


def shadow_run(plant_speeds, theta0, fit=True, reset_at_s=None):
    """Feed a shadow with a simulated plant's frames; (shadow, comparisons, predictions, diverged per frame).
    ``reset_at_s``: from then on the tracker reports spinner 2 a third of a turn on (an unwrap reset)."""
    spinners = tuple(dataclasses.replace(s, free_speed_rad_s=w, theta0_rad=th)
                     for s, w, th in zip(BELIEF.spinners, plant_speeds, theta0, strict=True))
    plant = SimRig(BELIEF.replace(spinners=spinners))
    plant.reset()  # the configured angles, free speeds
    shadow = Shadow(BELIEF, settings=ShadowSettings(horizon_s=60.0, frame_rate_hz=FPS, fit=fit))
    shadow.drive(90.0, 1.6)
    comparisons, predictions, diverged = [], [], []
    for k in range(round(RUN_S * FPS) + 1):
        plant.advance_to(k / FPS)
        theta, reset = plant.theta_rad, False
        if reset_at_s is not None and k / FPS >= reset_at_s:
            theta[1] += 2 * math.pi / 3
            reset = k == math.ceil(reset_at_s * FPS)
        step = shadow.measure(k / FPS, theta, plant.omega_rad_s, unwrap_reset=reset)
        comparisons += step.comparisons
        predictions += [step.prediction] if step.prediction else []
        diverged.append(step.diverged)
    return shadow, comparisons, predictions, diverged


@pytest.fixture(scope="module", params=[(0.0, 0.8), (0.0, 0.3)], ids=["anti-phase", "in-phase"])
def matched(request):
    return shadow_run((0.19, 0.19), request.param)


def test_prediction_on_matched_parameters_is_within_0_02_rad_rms_30_s_ahead(matched):
    _, comparisons, predictions, diverged = matched
    errors = np.array([c.error_rad for c in comparisons if c.lead_s <= LEAD_S + 1e-9 and c.t_s > REVOLUTION_S])
    assert errors.size >= 3 * 60  # three predictions' first 30 s, at least
    rms = float(np.sqrt(np.mean(errors**2)))
    assert rms <= 0.02, f"30 s-ahead phi RMS {rms:.4g} rad"
    assert not any(diverged[round(REVOLUTION_S * FPS):])
    assert len(predictions) >= 4  # once per revolution (33 s) over 150 s
    assert np.diff([p.t0_s for p in predictions]) == pytest.approx(REVOLUTION_S, abs=1.0 / FPS)
    assert all(p.t_s.size == 180 and p.t_s[0] - p.t0_s == pytest.approx(1.0 / FPS) for p in predictions)


def test_predicted_mode_is_the_mode_the_plant_locks_in(matched):
    _, comparisons, predictions, _ = matched
    mode = "anti-phase" if fold_phase(comparisons[-1].phi_measured_rad) > math.pi / 6 else "in-phase"
    assert {p.mode for p in predictions[1:]} == {mode}
    assert all(math.isfinite(p.time_to_lock_s) for p in predictions[1:])


@pytest.fixture(scope="module")
def spinner_2_fast():
    """A plant whose spinner 2 is 10 % faster (0.209 rad/s) than the shadow believes."""
    return {fit: shadow_run((0.19, 0.209), (0.0, 0.8), fit=fit) for fit in (True, False)}


def test_fit_recovers_a_10_percent_free_speed_difference_of_spinner_2_within_20_percent(spinner_2_fast):
    _, _, predictions, diverged = spinner_2_fast[True]
    belief = np.array([0.19, 0.19])
    for p in predictions[1:]:  # every prediction after the first fit window
        assert p.fitted
        recovered = p.free_speeds_rad_s - belief
        assert recovered[1] == pytest.approx(0.019, rel=0.2)
        assert abs(recovered[0]) <= 0.2 * 0.019
    assert not diverged[-1]  # the fitted shadow follows the plant again


def test_sustained_error_beyond_the_tolerance_is_flagged(spinner_2_fast):
    shadow, comparisons, _, diverged = spinner_2_fast[False]  # the shadow keeps its wrong belief
    assert diverged[-1] and shadow.recent_rms_rad() > shadow.settings.tolerance_rad
    first_flag_s = diverged.index(True) / FPS
    assert first_flag_s >= comparisons[0].t_s + shadow.settings.divergence_s / 2  # sustained, not one frame
    matched_shadow = shadow_run((0.19, 0.19), (0.0, 0.8), fit=False)[0]
    assert not matched_shadow.diverged and matched_shadow.recent_rms_rad() < 0.01  # the same belief, right


def test_time_to_lock_counts_from_the_start_until_phi_stays_near_the_mode():
    t = np.arange(10.0)
    phi = np.array([0.9, 0.7, 0.5, 0.3, 0.1, 0.05, 0.0, 0.0, 0.0, 0.0])
    assert time_to_lock(t, phi, "in-phase", 0.0) == pytest.approx(4.0)  # |phi| <= pi/12 from t = 4 s on
    assert time_to_lock(t, np.zeros(10), "in-phase", 0.0) == 0.0
    assert math.isnan(time_to_lock(t, phi, "drift", math.nan))
    assert math.isnan(time_to_lock(t, phi[::-1], "in-phase", 0.0))  # leaves the mode at the end


def test_an_unwrap_reset_restarts_the_fit_and_is_no_prediction_error():
    shadow, comparisons, predictions, diverged = shadow_run((0.19, 0.19), (0.0, 0.8), reset_at_s=50.0)
    assert max(abs(c.error_rad) for c in comparisons if c.t_s > REVOLUTION_S) < 0.01  # modulo 2 pi/3
    assert all(p.free_speeds_rad_s == pytest.approx([0.19, 0.19], rel=0.01) for p in predictions)
    after = next(p for p in predictions if p.t0_s > 50.0)  # fitted from the reset on only (or not at all)
    assert after.fitted == (after.t0_s - 50.0 >= shadow.settings.fit_min_s) and not any(diverged)


def test_no_prediction_and_no_fit_while_the_shaker_ramps():
    spinners = tuple(dataclasses.replace(s, theta0_rad=th) for s, th in zip(BELIEF.spinners, (0.0, 0.8), strict=True))
    plant = SimRig(BELIEF.replace(spinners=spinners))
    plant.reset()
    shadow = Shadow(BELIEF, settings=ShadowSettings(frame_rate_hz=FPS, fit_min_s=10.0))
    made = []
    for k in range(round(35 * FPS) + 1):  # less than a fit window (20 s) after the hold starts
        t = k / FPS
        shadow.drive(90.0, 1.6, steady=t >= 20.0)  # ramping (not HOLDING) until 20 s
        plant.advance_to(t)
        step = shadow.measure(t, plant.theta_rad, plant.omega_rad_s)
        made += [step.prediction] if step.prediction else []
    assert made[0].t0_s == pytest.approx(20.0) and not made[0].fitted  # the first steady frame, no fit yet
    assert shadow.fit.frames[0][0] == pytest.approx(20.0)  # the window starts with the hold
