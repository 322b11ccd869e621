"""The rig description: read relative to the run, its sections under the run's, validated by the owners;
the session names its devices and which were emulated."""

from __future__ import annotations

import pytest
import yaml
from shaker_bridge.drive_map import DEFAULT_SIM_MAP
from spinner_common.checks import CheckResult
from spinner_common.params import ConfigError
from spinner_common.rig import load_rig
from spinner_lab.preflight import session_devices
from spinner_lab.run_config import load

RIG = {"name": "rig-A", "fluid": {"name": "water-glycerol", "depth_mm": 5.7},
       "shaker": {"backend": "nidaqmx", "device": "Dev3", "calibration_v_per_g": [0.1, -0.1],
                  "drive_map_file": "maps/map.csv", "ceiling_g": 2.5}}


def _write(tmp_path, rig: dict, run: dict):
    (tmp_path / "maps").mkdir(exist_ok=True)
    (tmp_path / "maps" / "map.csv").write_text(DEFAULT_SIM_MAP.read_text())
    (tmp_path / "rig.yaml").write_text(yaml.safe_dump(rig))
    (tmp_path / "runs").mkdir(exist_ok=True)
    path = tmp_path / "runs" / "run.yaml"
    path.write_text(yaml.safe_dump({"mode": "hardware", "rig": "../rig.yaml", **run}))
    return path


def test_a_hardware_run_takes_the_rigs_sections_and_overrides_them_key_by_key(tmp_path):
    cfg = load(_write(tmp_path, RIG, {"shaker": {"ceiling_g": 2.0}, "drive": {"gamma_g": 0.8}}))
    p = cfg.shaker_params
    assert (p["backend"], p["device"], p["calibration_v_per_g"], p["ceiling_g"]) == ("nidaqmx", "Dev3", [0.1, -0.1],
                                                                                      2.0)
    assert p["drive_map_file"] == str((tmp_path / "maps" / "map.csv").resolve())  # relative to the rig file
    assert cfg.description["rig"] == {"file": str((tmp_path / "rig.yaml").resolve()), "name": "rig-A"}
    assert cfg.description["fluid"]["name"] == "water-glycerol"
    assert load_rig(tmp_path / "rig.yaml")["shaker"]["ceiling_g"] == 2.5


def test_a_bad_rig_is_refused_before_anything_starts_naming_the_file_and_key(tmp_path):
    bad = {**RIG, "shaker": {**RIG["shaker"], "ceiling_g": 50.0}, "fluid": {"depth_mm": -1}, "lasers": {}}
    with pytest.raises(ConfigError) as info:
        load(_write(tmp_path, bad, {}))
    text = "\n".join(info.value.problems)
    assert "rig.yaml: lasers: unknown key" in text and "fluid.depth_mm must be a positive number" in text
    with pytest.raises(ConfigError) as info:
        load(_write(tmp_path, {**RIG, "shaker": {**RIG["shaker"], "ceiling_g": 50.0}}, {}))
    assert any(p.startswith("shaker.ceiling_g = 50.0") for p in info.value.problems)
    with pytest.raises(ConfigError, match="cannot read the rig description"):
        load(_write(tmp_path, RIG, {"rig": "nowhere.yaml"}))


def test_the_session_names_its_devices_and_an_unopened_device_counts_as_emulated(tmp_path):
    cfg = load(_write(tmp_path, RIG, {}))
    daq = CheckResult("DAQ opens", "x", True, device={"role": "daq", "backend": "nidaqmx", "serial_num": "0x1",
                                                      "simulated": False})
    rec = session_devices(cfg, [daq])
    assert rec["devices"]["daq"] == {"backend": "nidaqmx", "serial_num": "0x1", "simulated": False}
    assert rec["emulated_devices"] == ["camera"]  # no camera was checked: never a rig session by omission
    assert session_devices(load(), [])["emulated_devices"] == ["camera", "daq"]  # a simulated run
