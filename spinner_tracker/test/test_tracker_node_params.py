"""The tracker node's settings: a parameter given at start-up beats the tracker YAML, which beats the defaults."""

import pytest
import yaml
from spinner_tracker.node_params import PARAMS, tracker_config

DEFAULTS = {s.name: s.default for s in PARAMS}


@pytest.fixture
def tracker_yaml(tmp_path):
    path = tmp_path / "tracker.yaml"
    path.write_text(yaml.safe_dump({
        "calibration": {"px_per_mm": 10.0, "centre_px": [100.0, 50.0], "rotation_rad": 0.1, "mirror": True},
        "method": "ecc", "anchors_mm": [[-10.0, 0.0], [10.0, 0.0]], "initial_theta_rad": [0.3, 0.4]}))
    return str(path)


def test_the_yaml_takes_effect_where_no_parameter_is_given(tracker_yaml):
    cfg = tracker_config({**DEFAULTS, "config_file": tracker_yaml}, {"config_file"}, 640, 480)
    cal = cfg.calibration
    assert (cal.px_per_mm, cal.centre_px, cal.rotation_rad, cal.mirror) == (10.0, (100.0, 50.0), 0.1, True)
    assert cfg.method == "ecc" and cfg.anchors_mm == ((-10.0, 0.0), (10.0, 0.0))
    assert cfg.initial_theta_rad == (0.3, 0.4)


def test_given_parameters_override_the_yaml(tracker_yaml):
    v = {**DEFAULTS, "config_file": tracker_yaml, "px_per_mm": 12.0, "centre_u_px": 200.0, "method": "moment",
         "anchors_x_mm": [1.0], "anchors_y_mm": [2.0], "initial_theta_rad": [0.0]}
    given = {"config_file", "px_per_mm", "centre_u_px", "method", "anchors_x_mm", "anchors_y_mm", "initial_theta_rad"}
    cfg = tracker_config(v, given, 640, 480)
    assert (cfg.calibration.px_per_mm, cfg.calibration.centre_px) == (12.0, (200.0, 50.0))
    assert cfg.calibration.rotation_rad == 0.1  # not given: still the YAML's
    assert cfg.method == "moment" and cfg.anchors_mm == ((1.0, 2.0),) and cfg.initial_theta_rad == (0.0,)


def test_without_a_yaml_the_parameters_defaults_hold():
    cfg = tracker_config(DEFAULTS, set(), 640, 480)
    assert (cfg.calibration.px_per_mm, cfg.calibration.centre_px) == (12.0, (319.5, 239.5))
    assert cfg.method == "profile" and cfg.anchors_mm == ((0.0, 0.0),) and cfg.initial_theta_rad is None


def test_the_lamp_comes_from_the_parameters_when_given_else_from_the_calibration(tmp_path):
    path = tmp_path / "t.yaml"
    path.write_text(yaml.safe_dump({"calibration": {"lamp_azimuth_rad": 1.0}}))
    v = {**DEFAULTS, "config_file": str(path)}
    assert tracker_config(v, {"config_file"}, 640, 480).calibration.lamp_azimuth_rad == 1.0
    known = {**v, "lamp_known": True, "lamp_azimuth_deg": 35.0}
    cal = tracker_config(known, {"config_file", "lamp_known", "lamp_azimuth_deg"}, 640, 480).calibration
    assert cal.lamp_azimuth_rad == pytest.approx(0.6108652)
    assert tracker_config(DEFAULTS, set(), 640, 480).calibration.lamp_azimuth_rad is None
