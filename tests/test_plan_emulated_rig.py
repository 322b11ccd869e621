"""One plan file, the simulated rig or the (emulated) hardware with nothing changed but the rig's name.

The plan names ``sim-rig.yaml`` (no shaker backend: the simulated plant) and is a simulated plan; with only that
name changed to ``rig.yaml`` (the real nidaqmx backend over the emulated NI DAQ with its wall-clock sample clock,
the plant behind it; the real Aravis source over Aravis's fake camera in a process of its own, rendering two
spinners turning at a constant phase difference) it runs on the rig: two Fig. 3b steps, each driven to HOLDING,
settled, held one revolution; recorded (every step marked on plan/events), the results table written, and each
step's mean phase the rendered one.
"""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
from pathlib import Path

import pytest
import yaml
from emulated_camera import require_aravis, start_camera_process
from emulated_daq import emulator_env
from rosproc import stop
from shaker_bridge.backends.sim import SimBackend
from shaker_bridge.drive_map import DEFAULT_SIM_MAP
from spinner_common.phase import fold_phase
from spinner_lab.plans import plan_file
from spinner_lab.session.reader import SessionReader

from spinner_interfaces.msg import ShakerState

pytestmark = [pytest.mark.integration, pytest.mark.alone]  # Aravis's fake camera; the DAQ's wall clock

CAMERA = {"width_px": 576, "height_px": 240, "px_per_mm": 11.7, "centre_mm": [0.0, 0.0], "rotation_rad": 0.0}
OMEGA_RAD_S = 3.0
"""The rendered spinners' speed (2.1 s a revolution: a short plan on the wall clock)."""
THETA0_RAD = (0.0, 0.5236)
"""The rendered spinners' angles at the camera's start (the plan's spinners' theta0_rad: the tracker starts there)."""
FPS = 10.0
"""Camera frames a second: 0.3 rad of turn a frame."""
TOLERANCE_RAD = 0.01

PLAN = f"""\
name: emulated
run:
  rig: sim-rig.yaml
  real_time_factor: 40.0
  drive: {{frequency_hz: 85.0, gamma_g: 1.4, ramp_g_s: 1.0}}
  spinners:
    - {{design: main, chirality: 1, position_mm: [-14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: {THETA0_RAD[0]}}}
    - {{design: main, chirality: 1, position_mm: [14.0, 0.0], free_speed_rad_s: 0.19, theta0_rad: {THETA0_RAD[1]}}}
  sim: {{output: model, follow_shaker: true, seed: 1}}
  record: {{topics: all, exclude: ['^/camera/image_raw$']}}
defaults:
  displacement_mm: 0.049
  initial_phase_rad: 0.5235987755982988
  hold_revolutions: 1
  settle_tolerance_rad: 0.02
  settle_timeout_s: 60
suspenders: {{abort_after_s: 20.0}}
steps:
  - {{frequency_hz: 85.0}}
  - {{frequency_hz: 90.0}}
"""


def _rig(d: Path) -> None:
    """rig.yaml: the emulated NI DAQ (the simulated plant's sensor certificates and drive map), the fake camera."""
    rig = {"name": "rig-emulated", "fluid": {"name": "water-glycerol", "depth_mm": 5.7},
           "shaker": {"backend": "nidaqmx", "device": "Dev1", "realtime_priority": 10,
                      # 0.4 s queued: with the camera and the tracker on this shared 2-core machine
                      "block_s": 0.05, "latency_blocks": 8, "buffer_blocks": 16,
                      "sensor_ids": ["SN-A", "SN-B"], "drive_map_file": str(DEFAULT_SIM_MAP),
                      "calibration_v_per_g": list(SimBackend(seed=5).true_sensitivity_v_per_g)},
           "camera": {"frame_rate_hz": FPS},
           "tracker": {"source": "aravis:127.0.0.1", "calibration_file": "camera_calibration.yaml"}}
    (d / "rig.yaml").write_text(yaml.safe_dump(rig))
    (d / "sim-rig.yaml").write_text("name: sim-rig\n")
    scene = {"camera": CAMERA, "style": {"seed": 4},
             "spinners": [{"design": "main", "chirality": 1, "position_mm": [x, 0.0], "theta0_rad": t,
                           "omega_rad_s": OMEGA_RAD_S} for x, t in zip((-14.0, 14.0), THETA0_RAD, strict=True)]}
    (d / "scene.yaml").write_text(yaml.safe_dump(scene))


def _lab(d: Path, env: dict[str, str], *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(["spinner-lab", *args], capture_output=True, text=True, cwd=d, env={**os.environ, **env},
                          timeout=timeout)


def test_the_same_plan_runs_on_the_emulated_rig_with_only_the_rig_name_changed(tmp_path):
    require_aravis()
    _rig(tmp_path)
    (tmp_path / "plan-sim.yaml").write_text(PLAN)
    assert plan_file.load(tmp_path / "plan-sim.yaml").sim  # as written: the simulated rig
    hw_text = PLAN.replace("rig: sim-rig.yaml", "rig: rig.yaml")
    changed = [(a, b) for a, b in zip(PLAN.splitlines(), hw_text.splitlines(), strict=True) if a != b]
    assert changed == [("  rig: sim-rig.yaml", "  rig: rig.yaml")]
    (tmp_path / "plan.yaml").write_text(hw_text)

    camera = start_camera_process(tmp_path, "PLANCAM1")
    try:
        calibrated = _lab(tmp_path, {}, "calibrate-camera", "--source", "aravis:127.0.0.1", "--frame-rate-hz",
                          str(FPS), "--frames", "2", "--spinner", "main,+1,-14,0", "--spinner", "main,+1,14,0",
                          "--out", "camera_calibration.yaml")
        assert calibrated.returncode == 0, calibrated.stdout + calibrated.stderr
        cfg = plan_file.load(tmp_path / "plan.yaml")
        assert cfg.run.mode == "hardware" and cfg.run.shaker_params["backend"] == "nidaqmx"
        env = emulator_env(tmp_path / "daq.yaml", {"clock": "realtime", "seed": 5, "serial_num": 0xC0FFEE})
        done = _lab(tmp_path, env, "plan", "plan.yaml", "--out", "hw")
    finally:
        _, camera_err = stop(camera)
    assert camera.returncode == 0, camera_err  # no fill-hook error in the emulated camera
    assert done.returncode == 0, done.stderr[-3000:]
    out = tmp_path / "hw"
    assert done.stdout.strip().splitlines()[-1] == "hw"
    with open(out / "results.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["label"] for r in rows] == [s["label"] for s in cfg.steps] == ["step1", "step2"]
    rendered = float(fold_phase(THETA0_RAD[1] - THETA0_RAD[0]))
    for row, step in zip(rows, cfg.steps, strict=True):
        assert row["settled"] == "True" and float(row["revolutions"]) >= 1.0
        assert math.isnan(float(row["initial_phase_rad"]))  # no sim/reset on the rig: the pair carries on
        assert abs(float(row["mean_phase_rad"]) - rendered) < TOLERANCE_RAD, row
        # turning at the rendered speed (a loaded host's fake camera sends some frames late: a few % slower)
        assert float(row["mean_speed_1_rad_s"]) == pytest.approx(OMEGA_RAD_S, rel=0.15)
        assert float(row["gamma_g"]) == step["gamma_g"]

    session = yaml.safe_load((out / "attempt_1" / "run.yaml").read_text())
    assert session["run"]["mode"] == "hardware" and session["run"]["rig"]["name"] == "rig-emulated"
    bag = SessionReader(out / "attempt_1" / "bag")
    states = [m.message for m in bag.decoded_messages({"/shaker/state"})]
    assert states and all(s.backend == "nidaqmx" for s in states)
    for step in cfg.steps:  # each step's drive held on the emulated DAQ
        held = [s for s in states if s.state == ShakerState.STATE_HOLDING
                and abs(s.frequency_hz - step["frequency_hz"]) < 1e-6]
        assert held and abs(sum(s.gamma_meas_g for s in held) / len(held) / step["gamma_g"] - 1.0) < 0.01
    marks = [json.loads(m.message.data) for m in bag.decoded_messages({"/plan/events"})]
    for step in cfg.steps:
        assert [m["event"] for m in marks if m.get("label") == step["label"]] == ["step_start", "hold_start",
                                                                                   "step_end"]

