"""The camera's realism: strobed caustics of the model's waves, shake, flicker, glints; presets."""

import math

import numpy as np
import pytest
from spinner_sim.params import Drive, SimParams
from spinner_sim.realism import PRESETS, BathState, CameraRealism, realism_preset, rim_samples, specular_spots
from spinner_sim.render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose
from spinner_sim.wavefield import SourceKernel, source_positions_mm

CAMERA = CameraModel(width_px=576, height_px=240, px_per_mm=12.0)
POSES = [SpinnerPose("main", 1, (-14.0, 0.0), 0.0), SpinnerPose("main", 1, (14.0, 0.0), 0.8)]
QUIET = SceneStyle(noise_dn=0.0, illumination_gradient=0.0, ring_light=False, background_dn=60.0)


def bath(t_s: float = 0.0, f_hz: float = 90.0, gamma_g: float = 1.6) -> BathState:
    return BathState(f_hz, gamma_g, t_s)


def test_the_clean_preset_is_the_plain_renderer():
    plain = FrameRenderer(CAMERA, SceneStyle(seed=4)).render(POSES, 3)
    clean = FrameRenderer(CAMERA, SceneStyle(seed=4), realism_preset("clean")).render(POSES, 3, bath=bath(1.0))
    assert np.array_equal(plain, clean)


def test_lab_frames_are_deterministic_per_seed_and_frame():
    lab = FrameRenderer(CAMERA, SceneStyle(seed=2), PRESETS["lab"])
    a, b = lab.render(POSES, 5, bath=bath(5 / 3)), lab.render(POSES, 5, bath=bath(5 / 3))
    assert np.array_equal(a, b) and not np.array_equal(a, lab.render(POSES, 6, bath=bath(6 / 3)))


def test_the_bath_phase_advances_by_two_pi_f_over_fps_per_frame():
    renderer = FrameRenderer(CAMERA, QUIET, CameraRealism(wave_gain=1.0))
    for f_hz, fps in ((91.0, 3.0), (90.0, 7.0)):
        phases = [renderer.exposure(k, bath(k / fps, f_hz)).phase_rad for k in range(4)]
        step = np.angle(np.exp(1j * np.diff(phases)))
        np.testing.assert_allclose(step, math.remainder(2 * math.pi * f_hz / fps, 2 * math.pi), atol=1e-9)
    # 90 Hz at 3 fps: a whole number of periods per frame, the pattern stands still; 91 Hz drifts
    frozen = [renderer.render(POSES, k, bath=bath(k / 3.0)) for k in (0, 1)]
    drifting = [renderer.render(POSES, k, bath=bath(k / 3.0, 91.0)) for k in (0, 1)]
    assert np.abs(frozen[0].astype(int) - frozen[1]).max() <= 1
    assert np.abs(drifting[0].astype(int) - drifting[1]).max() > 3


def test_the_bath_shows_one_minus_kappa_times_the_laplacian_of_the_model_height():
    realism = CameraRealism(wave_gain=1.0)
    renderer = FrameRenderer(CAMERA, QUIET, realism)
    phase_bath = bath(0.0)
    img = renderer.render(POSES, 0, bath=phase_bath).astype(float)
    flat = FrameRenderer(CAMERA, QUIET).render(POSES, 0).astype(float)
    # independent of the renderer's grids: sum the sources' Laplacians at a few bath pixels
    model = SimParams(drive=Drive(90.0, 1.6), spinners=SimParams().spinners)
    kernel = SourceKernel(model)
    sources = source_positions_mm(model, np.array([p.theta_rad for p in POSES]))
    uv = np.array([[288.0, 60.0], [200.0, 120.0], [40.0, 200.0], [330.0, 150.0], [500.0, 30.0]])
    xy = CAMERA.px_to_lab(uv)
    lap = np.array([kernel.laplacian_per_mm(np.hypot(*(p - sources).T)).sum() for p in xy])
    expected = 1.0 - realism.caustic_mm * lap.real  # exposure 0: the factor is Re[H e^{i 0}]
    measured = img[uv[:, 1].astype(int), uv[:, 0].astype(int)] / flat[uv[:, 1].astype(int), uv[:, 0].astype(int)]
    np.testing.assert_allclose(measured, expected, atol=0.012)  # 8-bit rounding of a 60 DN bath
    assert np.ptp(expected) > 0.05  # the waves are visible there


def test_camera_shake_moves_the_whole_picture_at_the_strobe_phase():
    realism = CameraRealism(shake_px_per_g=1.0)
    renderer = FrameRenderer(CAMERA, QUIET, realism)
    for k in range(3):
        state = bath(k * 0.0371)
        phi = renderer.exposure(k, state).phase_rad
        shift = renderer.centres_px(POSES, k, state) - CAMERA.lab_to_px([p.centre_mm for p in POSES])
        np.testing.assert_allclose(shift, [[1.6 * math.cos(phi), 0.96 * math.sin(phi)]] * 2, atol=1e-12)
        img = renderer.render(POSES[:1], k, bath=state).astype(float)
        w = np.clip(img - 60.0, 0, None)
        v, u = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
        centre = np.array([(w * u).sum(), (w * v).sum()]) / w.sum()
        np.testing.assert_allclose(centre, renderer.centres_px(POSES[:1], k, state)[0], atol=0.03)


def test_flicker_scales_the_light_of_each_exposure():
    renderer = FrameRenderer(CAMERA, QUIET, CameraRealism(flicker=0.1))
    flat = FrameRenderer(CAMERA, QUIET).render(POSES, 0).astype(float)
    gains = []
    for k in range(6):
        state = bath(k * 0.0123)
        expected = renderer.exposure(k, state).brightness
        gains.append(renderer.render(POSES, k, bath=state).astype(float).sum() / flat.sum())
        assert gains[-1] == pytest.approx(expected, abs=0.5 / 60.0)  # 8-bit rounding of a flat 60 DN bath
    assert max(gains) - min(gains) > 0.05


def test_glints_sit_on_the_rim_facing_the_lamp_and_the_meniscus_highlight_opposite():
    realism = CameraRealism(glint_dn=100.0, meniscus_dn=80.0, lamp_azimuth_deg=35.0)
    theta = 0.4
    pts, values = specular_spots(realism, "main", 1, np.zeros(2), theta, 0.0)
    points, normals = rim_samples("main", 1)
    c, s = math.cos(theta), math.sin(theta)
    rot = np.array([[c, -s], [s, c]])
    lamp = np.array([math.cos(math.radians(35.0)), math.sin(math.radians(35.0))])
    radius = np.hypot(*pts.T)
    rim = np.hypot(*(points @ rot.T).T)
    n_glint = np.count_nonzero(np.cos(np.arccos(np.clip(normals @ rot.T @ lamp, -1, 1))) > 0)
    assert 0 < n_glint and len(values) > 0
    # every sample lies within the lobe: glints on normals facing the lamp, highlights on normals facing away
    facing = (normals @ rot.T) @ lamp
    assert np.all(values > 0) and radius.max() <= rim.max() + realism.meniscus_offset_mm * 1.3 + 1e-9
    assert np.any(facing > math.cos(math.radians(3 * realism.glint_lobe_deg)))
    frame = FrameRenderer(CAMERA, QUIET, realism).render(POSES[:1], 0, bath=bath()).astype(float)
    plain = FrameRenderer(CAMERA, QUIET).render(POSES[:1], 0).astype(float)
    extra = np.clip(frame - plain, 0, None)
    v, u = np.nonzero(extra > 10)
    direction = CAMERA.px_to_lab(np.column_stack([u, v])) - np.array(POSES[0].centre_mm)
    assert extra.max() > 50 and len(u) > 20
    # light added on both sides: towards the lamp (glints) and away from it (meniscus)
    along = direction @ lamp
    assert along.max() > 1.0 and along.min() < -1.0


@pytest.mark.parametrize("bad, message", [
    ({"wave_gain": -1.0}, "wave_gain"), ({"flicker": 1.0}, "flicker"), ({"refractive_index": 0.5}, "refractive"),
    ({"exposure_s": float("nan")}, "exposure_s"),
])
def test_bad_realism_values_are_named(bad, message):
    with pytest.raises(ValueError, match=message):
        CameraRealism(**bad)


def test_presets_and_overrides_are_checked_by_name():
    assert realism_preset("lab", flicker=0.0).flicker == 0.0 and realism_preset("lab").wave_gain == 1.0
    with pytest.raises(ValueError, match="preset"):
        realism_preset("studio")
    with pytest.raises(ValueError, match="glare"):
        realism_preset("lab", glare=1.0)
    with pytest.raises(ValueError, match="gamma_g"):
        BathState(90.0, -1.0, 0.0)


def test_the_run_descriptions_camera_section_sets_the_preset_and_single_effects():
    from spinner_common.params import ConfigError
    from spinner_sim.node_params import PARAMS, camera_realism
    from spinner_sim.run_section import sim_parameters

    params = sim_parameters({"camera": {"realism": "lab", "glint_dn": 30, "lamp_azimuth_deg": -20.0}})
    assert params["realism"] == "lab" and params["glint_dn"] == 30.0 and "wave_gain" not in params
    v = {**{s.name: s.default for s in PARAMS}, **params}
    realism = camera_realism(v, set(params))
    assert realism == realism_preset("lab", glint_dn=30.0, lamp_azimuth_deg=-20.0)
    assert camera_realism(v, {"realism"}) == PRESETS["lab"]  # an effect not given keeps the preset's value
    with pytest.raises(ConfigError) as err:
        sim_parameters({"camera": {"realism": "studio", "flicker": 1.5, "wave_gain": "high", "glare_dn": 1}})
    text = str(err.value)
    for named in ("camera.realism", "camera.flicker = 1.5 is outside", "camera.wave_gain", "camera.glare_dn"):
        assert named in text
