"""Frame renderer: geometry conventions, photometry, determinism, special frames."""

import csv

import cv2
import numpy as np
import pytest
from spinner_sim.outlines import load_outline, polygon_area_mm2
from spinner_sim.render import (
    CameraModel,
    FrameRenderer,
    Occluder,
    SceneStyle,
    SpinnerPose,
    coverage,
    write_frames,
)

SMALL = {"width_px": 320, "height_px": 256}
CLEAN = {"background_dn": 0.0, "spinner_dn": 255.0, "illumination_gradient": 0.0, "ring_light": False,
         "noise_dn": 0.0}


def _clean_renderer(blur_px=0.0, **camera):
    cam = CameraModel(**{**SMALL, **camera})
    return FrameRenderer(cam, SceneStyle(**CLEAN, blur_px=blur_px))


def _moments(img):
    w = img.astype(np.float64)
    v, u = np.mgrid[0 : w.shape[0], 0 : w.shape[1]]
    m00 = w.sum()
    return m00, (w * u).sum() / m00, (w * v).sum() / m00


def _three_fold_angle_rad(img):
    """Orientation (mod 120 deg) from the third-order angular moment, y up."""
    _m00, cu, cv = _moments(img)
    v, u = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    z = (u - cu) - 1j * (v - cv)
    return np.angle(np.sum(img * z**3)) / 3.0


def test_lab_to_px_follows_the_shared_convention():
    cam = CameraModel(width_px=101, height_px=51, px_per_mm=10.0, centre_mm=(2.0, -1.0))
    np.testing.assert_allclose(cam.lab_to_px((2.0, -1.0)), (50.0, 25.0))
    np.testing.assert_allclose(cam.lab_to_px((3.0, -1.0)), (60.0, 25.0))  # x right
    np.testing.assert_allclose(cam.lab_to_px((2.0, 0.0)), (50.0, 15.0))  # y up = v down


def test_px_to_lab_inverts_lab_to_px_with_rotation_and_mirror():
    cam = CameraModel(px_per_mm=11.3, centre_mm=(5.0, 7.0), rotation_rad=0.7, mirror=True)
    xy = np.array([[0.0, 0.0], [12.5, -3.0], [-40.0, 22.0]])
    np.testing.assert_allclose(cam.px_to_lab(cam.lab_to_px(xy)), xy, atol=1e-12)


def test_camera_rejects_bad_scale():
    with pytest.raises(ValueError, match="px_per_mm"):
        CameraModel(px_per_mm=0.0)


def test_coverage_of_an_axis_aligned_rectangle_is_exact():
    rect = np.array([[2.25, 1.5], [5.75, 1.5], [5.75, 3.5], [2.25, 3.5]])  # u 2.25..5.75, v 1.5..3.5
    cov = coverage(rect, 0, 0, 8, 5, supersample=2)
    expected = np.zeros((5, 8))
    expected[2:4, 2] = 0.25  # pixel 2 spans u 1.5..2.5
    expected[2:4, 3:6] = 1.0
    expected[2:4, 6] = 0.25  # pixel 6 spans u 5.5..6.5
    np.testing.assert_allclose(cov, expected, atol=1e-6)


@pytest.mark.parametrize("blur_px", [0.0, 1.0])
@pytest.mark.parametrize("design", ["main", "phase_drift"])
def test_rendered_area_is_polygon_area_times_scale_squared(design, blur_px):
    r = _clean_renderer(blur_px=blur_px, px_per_mm=12.0)
    img = r.render([SpinnerPose(design, 1, (0.3, -0.2), 0.4)], 0)
    area_px = img.astype(np.float64).sum() / 255.0
    assert area_px == pytest.approx(polygon_area_mm2(load_outline(design)) * 12.0**2, rel=2e-3)


def test_rendered_centroid_is_at_lab_to_px_of_the_centre():
    r = _clean_renderer(blur_px=1.0, px_per_mm=10.0, centre_mm=(1.0, 2.0), rotation_rad=0.3)
    centre = (3.37, 0.81)
    img = r.render([SpinnerPose("main", -1, centre, 1.1)], 0)
    _, cu, cv = _moments(img)
    np.testing.assert_allclose((cu, cv), r.camera.lab_to_px(centre), atol=0.02)


def test_increasing_theta_rotates_the_blob_counter_clockwise_on_screen():
    r = _clean_renderer(blur_px=1.0)
    a0 = _three_fold_angle_rad(r.render([SpinnerPose("main", 1, (0.0, 0.0), 0.2)], 0))
    a1 = _three_fold_angle_rad(r.render([SpinnerPose("main", 1, (0.0, 0.0), 0.2 + np.deg2rad(10))], 0))
    assert np.rad2deg(a1 - a0) == pytest.approx(10.0, abs=0.2)


def test_mirrored_camera_shows_the_rotation_clockwise():
    r = _clean_renderer(blur_px=1.0, mirror=True)
    a0 = _three_fold_angle_rad(r.render([SpinnerPose("main", 1, (0.0, 0.0), 0.2)], 0))
    a1 = _three_fold_angle_rad(r.render([SpinnerPose("main", 1, (0.0, 0.0), 0.2 + np.deg2rad(10))], 0))
    assert np.rad2deg(a1 - a0) == pytest.approx(-10.0, abs=0.2)


def test_chirality_minus_one_renders_the_mirror_image():
    r = _clean_renderer()
    plus = r.render([SpinnerPose("main", 1, (0.0, 0.0), 0.0)], 0)
    minus = r.render([SpinnerPose("main", -1, (0.0, 0.0), 0.0)], 0)
    # the image centre (x = 0) is between columns; mirror about it
    np.testing.assert_allclose(minus.astype(int), plus[:, ::-1].astype(int), atol=1)
    assert np.abs(minus.astype(int) - plus.astype(int)).max() > 200


def test_same_seed_and_frame_give_the_same_image_and_others_differ():
    pose = [SpinnerPose("main", 1, (0.0, 0.0), 0.5)]
    cam = CameraModel(**SMALL)
    a = FrameRenderer(cam, SceneStyle(seed=3, jitter_mm=0.05)).render(pose, 7)
    b = FrameRenderer(cam, SceneStyle(seed=3, jitter_mm=0.05)).render(pose, 7)
    c = FrameRenderer(cam, SceneStyle(seed=3, jitter_mm=0.05)).render(pose, 8)
    d = FrameRenderer(cam, SceneStyle(seed=4, jitter_mm=0.05)).render(pose, 7)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c) and not np.array_equal(a, d)


def test_noise_has_the_requested_sigma():
    cam = CameraModel(**SMALL)
    style = SceneStyle(background_dn=100.0, illumination_gradient=0.0, ring_light=False, noise_dn=5.0)
    img = FrameRenderer(cam, style).render([], 0).astype(np.float64)
    assert img.mean() == pytest.approx(100.0, abs=0.1)
    assert img.std() == pytest.approx(5.0, rel=0.03)


def test_illumination_gradient_spans_the_requested_fraction():
    cam = CameraModel(**SMALL)
    r = FrameRenderer(cam, SceneStyle(illumination_gradient=0.25, ring_light=False))
    assert r.illumination.max() - r.illumination.min() == pytest.approx(0.25, rel=1e-6)


def test_jitter_moves_the_drawn_centre_by_about_the_requested_amount():
    cam = CameraModel(**SMALL)
    r = FrameRenderer(cam, SceneStyle(jitter_mm=0.1))
    poses = [SpinnerPose("main", 1, (0.0, 0.0), 0.0)]
    offsets = np.array([r.centres_mm(poses, i)[0] for i in range(200)])
    assert offsets.std() == pytest.approx(0.1, rel=0.15)


def test_partial_occlusion_hides_part_of_the_spinner():
    r = _clean_renderer()
    pose = [SpinnerPose("main", 1, (0.0, 0.0), 0.0)]
    full = r.render(pose, 0).astype(np.float64).sum()
    half_plane = Occluder(np.array([[0.0, -10.0], [10.0, -10.0], [10.0, 10.0], [0.0, 10.0]]), dn=0.0)
    occluded = r.render(pose, 0, occluders=[half_plane]).astype(np.float64).sum()
    assert 0.2 * full < occluded < 0.8 * full


def test_glare_blob_saturates_at_its_centre():
    cam = CameraModel(**SMALL)
    r = FrameRenderer(cam, SceneStyle(glare=True, glare_centre_mm=(5.0, 3.0)))
    img = r.render([SpinnerPose("main", 1, (-6.0, 0.0), 0.0)], 0)
    u, v = np.round(cam.lab_to_px((5.0, 3.0))).astype(int)
    assert img[v, u] == 255
    assert np.median(img) < 60


def test_black_and_saturated_frames():
    cam = CameraModel(**SMALL)
    pose = [SpinnerPose("main", 1, (0.0, 0.0), 0.0)]
    black = FrameRenderer(cam, SceneStyle(gain=0.0, noise_dn=0.0)).render(pose, 0)
    saturated = FrameRenderer(cam, SceneStyle(gain=20.0)).render(pose, 0)
    assert black.max() == 0
    assert saturated.min() == 255


def test_spinner_partly_outside_the_frame_is_clipped_not_an_error():
    r = _clean_renderer()
    edge_x_mm = SMALL["width_px"] / 2 / 12.0
    img = r.render([SpinnerPose("main", 1, (edge_x_mm, 0.0), 0.0)], 0)
    area_px = img.astype(np.float64).sum() / 255.0
    assert 0.1 * 30.49 * 144 < area_px < 0.9 * 30.49 * 144


def test_unknown_design_is_refused():
    with pytest.raises(ValueError, match="design"):
        SpinnerPose("square", 1, (0.0, 0.0), 0.0)


def test_bad_style_value_is_refused():
    with pytest.raises(ValueError, match="noise_dn"):
        SceneStyle(noise_dn=-1.0)


def test_write_frames_writes_pngs_and_ground_truth(tmp_path):
    r = FrameRenderer(CameraModel(**SMALL), SceneStyle(seed=1))

    def poses_at(t_s):
        return [SpinnerPose("main", 1, (-5.0, 0.0), 0.2 * t_s), SpinnerPose("phase_lock", -1, (5.0, 0.0), 1.0)]

    times = [0.0, 1.0 / 3.0, 2.0 / 3.0]
    write_frames(tmp_path, r, times, poses_at)
    with open(tmp_path / "ground_truth.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 6
    assert float(rows[2]["theta_rad"]) == 0.2 * times[1] and rows[2]["spinner"] == "1"
    img = cv2.imread(str(tmp_path / rows[2]["file"]), cv2.IMREAD_UNCHANGED)
    assert img.dtype == np.uint8 and np.array_equal(img, r.render(poses_at(times[1]), 1))


def test_write_frames_can_put_the_csv_outside_the_image_folder(tmp_path):
    r = FrameRenderer(CameraModel(**SMALL), SceneStyle())
    write_frames(tmp_path / "frames", r, [0.0, 1.0], lambda t: [SpinnerPose("main", 1, (0.0, 0.0), t)],
                 ground_truth_csv=tmp_path / "truth.csv")
    assert sorted(p.name for p in (tmp_path / "frames").iterdir()) == ["frame_000000.png", "frame_000001.png"]
    assert (tmp_path / "truth.csv").read_text().count("\n") == 3


def test_bad_occluder_polygon_is_refused():
    with pytest.raises(ValueError, match="polygon_mm"):
        Occluder(np.array([[0.0, 0.0], [1.0, 1.0]]))


def test_non_finite_centre_is_refused():
    with pytest.raises(ValueError, match="centre_mm"):
        SpinnerPose("main", 1, (float("nan"), 0.0), 0.0)
