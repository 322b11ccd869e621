"""The run description: the shipped default is the paper's reference case; bad values are refused."""

import math

import pytest
import yaml
from spinner_lab.run_config import default_run_path, from_dict, load


def test_default_run_is_the_reference_case():
    cfg = load()
    assert cfg.mode == "sim" and cfg.sim_output == "camera"
    assert cfg.drive.frequency_hz == 90.0 and cfg.drive.gamma_g == 1.6
    (a, b) = cfg.spinners
    assert math.dist(a.position_mm, b.position_mm) == pytest.approx(28.0)
    assert (a.theta0_rad, b.theta0_rad) == (0.0, 0.8)
    # six revolutions at the free speed
    assert cfg.duration_s == pytest.approx(6 * 2 * math.pi / 0.19, abs=0.1)


def test_round_trip_through_dict():
    cfg = load()
    assert from_dict(yaml.safe_load(yaml.safe_dump(cfg.to_dict()))) == cfg


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"mode": "rig"}, "mode must be one of"),
        ({"drive": {"frequency_hz": -5}}, "drive.frequency_hz"),
        ({"drive": {"gamma_g": float("nan")}}, "drive.gamma_g must be finite"),
        ({"spinners": [{"design": "star"}]}, "spinners[0].design"),
        ({"spinners": [{"position_mm": [0, 0]}, {"position_mm": [5, 0]}]}, "closer than 12 mm"),
        ({"spinners": [{"chirality": 0}]}, "chirality"),
        ({"camera": {"px_per_mm": 0}}, "camera.px_per_mm"),
        ({"colour": "red"}, "unknown keys"),
        ({"duration_s": 0}, "duration_s"),
    ],
)
def test_invalid_run_descriptions_are_refused_with_the_key(change, message):
    raw = yaml.safe_load(default_run_path().read_text())
    raw.update(change)
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        from_dict(raw)


def test_unreadable_file_gives_clear_error(tmp_path):
    bad = tmp_path / "run.yaml"
    bad.write_text("drive: [unclosed")
    with pytest.raises(ValueError, match="not valid YAML"):
        load(bad)
    with pytest.raises(ValueError, match="cannot read"):
        load(tmp_path / "missing.yaml")
