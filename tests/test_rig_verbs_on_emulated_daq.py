"""``spinner-lab commission`` and ``spinner-lab stop`` as a lab member runs them, each a process of its own,
against the emulated NI DAQ (the project's real nidaqmx backend; the plant's physics behind it)."""

from __future__ import annotations

import os
import re
import subprocess
import time

import numpy as np
import pytest
import yaml
from emulated_camera import read_records, require_aravis, start_camera_process
from emulated_daq import emulator_env, read_output_log
from probe import Probe
from rosproc import stop
from shaker_bridge.backends.sim import SimBackend, SimPlant
from shaker_bridge.drive_map import DEFAULT_SIM_MAP
from spinner_common.phase import classify
from spinner_lab.run_nodes import find_executable
from spinner_lab.session.reader import SessionReader

from spinner_interfaces.msg import ShakerState

pytestmark = [pytest.mark.integration, pytest.mark.alone]

F_HZ = "40,70,100,130,160"


def _plant(seed: int) -> SimBackend:
    """The emulated device's plant, rebuilt here for its ground truth (same seed, rate and ADC)."""
    return SimBackend(sample_rate_hz=10_000.0, block_s=32 / 10_000.0, latency_blocks=0, ai_range_v=100.0, seed=seed,
                      plant=SimPlant(adc_bits=24))


def _rig(tmp_path, seed: int = 5) -> None:
    """rig.yaml (the emulated DAQ, the plant's sensor certificates) and a 10 s hardware run.yaml using it."""
    rig = {"name": "rig-test", "fluid": {"name": "water-glycerol", "depth_mm": 5.7},
           "shaker": {"backend": "nidaqmx", "device": "Dev1", "block_s": 0.025, "latency_blocks": 4,
                      "realtime_priority": 10, "sensor_ids": ["SN-A", "SN-B"],
                      "calibration_v_per_g": list(_plant(seed).true_sensitivity_v_per_g)}}
    (tmp_path / "rig.yaml").write_text(yaml.safe_dump(rig))
    run = {"name": "hw", "mode": "hardware", "rig": "rig.yaml", "duration_s": 8.0, "settle_s": 3.0,
           "drive": {"frequency_hz": 90.0, "gamma_g": 0.8, "ramp_g_s": 1.0},
           "spinners": [{"design": "main", "position_mm": [0.0, 0.0]}]}
    (tmp_path / "run.yaml").write_text(yaml.safe_dump(run))


def _lab(tmp_path, env, *args, timeout=300):
    return subprocess.run(["spinner-lab", *args], capture_output=True, text=True, cwd=tmp_path,
                          env={**os.environ, **env}, timeout=timeout)


def _rows(stdout: str) -> dict[str, str]:
    """{item: OK/FAIL} of a check table."""
    out = {}
    for line in stdout.splitlines()[2:]:
        m = re.match(r"(.+?)\s{2,}.*?\s(OK|FAIL)(\s|$)", line)
        if m:
            out[m.group(1).strip()] = m.group(2)
    return out


DEV = {"clock": "on_demand", "seed": 5, "serial_num": 0xC0FFEE}


@pytest.fixture(scope="module")
def rig_dir(tmp_path_factory):
    """A rig description commissioned by ``spinner-lab commission --rig`` on the emulated DAQ, and a run using it;
    the emulated DAQ's output log of the sweep in ``ao/``."""
    d = tmp_path_factory.mktemp("rig")
    _rig(d)
    done = _lab(d, emulator_env(d / "daq.yaml", {**DEV, "output_log": str(d / "ao")}), "commission", "--rig",
                "rig.yaml", "--f-hz", F_HZ, "--out", "comm")
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "comm/commissioning.yaml"
    with open(d / "rig.yaml", "a") as fh:
        fh.write("  commissioning_file: comm/commissioning.yaml\n")
    return d


def test_commission_recovers_the_emulated_plants_map_and_refuses_a_disconnected_sensor(rig_dir):
    rec = yaml.safe_load((rig_dir / "comm" / "commissioning.yaml").read_text())
    assert rec["daq"] == {"backend": "nidaqmx", "device": "Dev1", "product_type": "EMULATED-DSA",
                          "serial_num": "0x00C0FFEE", "simulated": True}
    assert rec["accelerometers"]["ids"] == ["SN-A", "SN-B"] and rec["fluid"]["name"] == "water-glycerol"
    plant = _plant(5)
    err = [p["drive_per_g_v_per_g"] / plant.true_drive_per_g(p["f_hz"], p["t_s"], p["drive_v"]) - 1
           for p in rec["points"]]
    assert len(err) == 5 and np.max(np.abs(err)) < 0.005, err
    assert (rig_dir / "comm" / "commissioning.png").stat().st_size > 10_000
    log = read_output_log(rig_dir / "ao")[-1]
    assert np.max(np.abs(log["samples_v"][-100:])) == 0.0 and log["idle_v"] == 0.0  # ended at zero, idles at 0 V
    env = emulator_env(rig_dir / "refused.yaml", {**DEV, "events": [{"name": "disconnect", "at_s": 0.0,
                                                                     "channel": 1}]})
    refused = _lab(rig_dir, env, "commission", "--rig", "rig.yaml", "--f-hz", F_HZ, "--out", "refused")
    assert refused.returncode == 1
    assert "ACCEL_OPEN" in refused.stderr and "No commissioning file written" in refused.stderr
    assert not (rig_dir / "refused").exists()


def test_check_passes_on_a_commissioned_rig_and_names_what_does_not_fit(rig_dir):
    ok = _lab(rig_dir, emulator_env(rig_dir / "check.yaml", DEV), "check", "run.yaml")
    assert ok.returncode == 0, ok.stdout + ok.stderr
    rows = _rows(ok.stdout)
    assert len(rows) == 11 and set(rows.values()) == {"OK"} and "camera opens" in rows, ok.stdout
    assert "EMULATED-DSA s/n 0x00C0FFEE (simulated)" in ok.stdout and ok.stdout.strip().endswith("items OK")
    cases = [({**DEV, "events": [{"name": "disconnect", "at_s": 0.0, "channel": 0}]}, (), "sensors agree at rest"),
             ({**DEV, "serial_num": 0xBEEF}, (), "commissioning fits this rig"),
             (DEV, ("--max-age-days", "1e-9"), "commissioning age")]
    for spec, extra, item in cases:
        bad = _lab(rig_dir, emulator_env(rig_dir / "check.yaml", spec), "check", "run.yaml", *extra)
        rows = _rows(bad.stdout)
        assert bad.returncode == 1 and [k for k, v in rows.items() if v == "FAIL"] == [item], bad.stdout


CAMERA = {"width_px": 576, "height_px": 240, "px_per_mm": 11.7, "centre_mm": [-0.6, 0.4], "rotation_rad": -0.02}
DRIVE = {"frequency_hz": 90.0, "gamma_g": 1.6}
SCENE_SPINNERS = [{"position_mm": [-14.0, 0.0], "theta0_rad": 0.0, "omega_rad_s": 0.6},
                  {"position_mm": [14.0, 0.0], "theta0_rad": 0.8, "omega_rad_s": 0.6}]
"""What the emulated camera sees: two co-chiral main spinners 28 mm apart moved by the paper's model at the
run's drive (1.6 g at 90 Hz; free speed 0.6 rad/s, so that 60 s hold about six revolutions): anti-phase."""
CAMERA_FPS = 5.0


def _stamp_s(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _camera_run(rig_dir, calibration: str) -> None:
    """run-camera.yaml: the commissioned rig, the Aravis camera, 60 s at the scene's drive."""
    run = {"name": "hw-camera", "mode": "hardware", "rig": "rig.yaml", "duration_s": 60.0, "settle_s": 3.0,
           "drive": {**DRIVE, "ramp_g_s": 1.0}, "camera": {"frame_rate_hz": CAMERA_FPS},
           "shaker": {"block_s": 0.05, "latency_blocks": 8, "buffer_blocks": 16},  # 0.4 s queued: with the camera
           # and the tracker on this shared 2-core machine (load 11-19) 0.1 s and 0.2 s underflowed in some 60 s runs
           "tracker": {"source": "aravis:127.0.0.1", "calibration_file": calibration},
           "spinners": [{"design": "main", "chirality": 1, "position_mm": s["position_mm"],
                         "free_speed_rad_s": s["omega_rad_s"]} for s in SCENE_SPINNERS]}
    (rig_dir / "run-camera.yaml").write_text(yaml.safe_dump(run))


def test_a_hardware_run_on_the_emulated_daq_and_camera_preflights_holds_tracks_and_is_classified(rig_dir):
    """The issue's headline: ``spinner-lab run`` with ``mode: hardware``, the real nidaqmx backend over the emulated
    DAQ (wall-clock sample clock, the plant behind it) and the real Aravis source over Aravis's fake camera in a
    process of its own (rendered spinners behind its fill hook): preflight first (a FAIL starts nothing), 60 s
    held within the sim backend's figure, tracked against the outline with no slip, analysed, and recorded as
    emulated on both devices."""
    require_aravis()
    scene = {"camera": CAMERA, "style": {"seed": 4}, "model": {"drive": DRIVE},
             "spinners": [{"design": "main", "chirality": 1, **s} for s in SCENE_SPINNERS]}
    (rig_dir / "scene.yaml").write_text(yaml.safe_dump(scene))
    camera = start_camera_process(rig_dir, "RIGCAM01", "--records", "frames.csv")
    try:
        calibrated = _lab(rig_dir, {}, "calibrate-camera", "--source", "aravis:127.0.0.1", "--frame-rate-hz",
                          str(CAMERA_FPS), "--frames", "3", "--spinner", "main,+1,-14,0", "--spinner", "main,+1,14,0",
                          "--out", "camera_calibration.yaml")
        assert calibrated.returncode == 0, calibrated.stdout + calibrated.stderr
        _camera_run(rig_dir, "camera_calibration.yaml")
        unplugged = emulator_env(rig_dir / "run-daq.yaml", {**DEV, "events": [{"name": "disconnect", "at_s": 0.0,
                                                                               "channel": 1}]})
        refused = _lab(rig_dir, unplugged, "run", "run-camera.yaml", "--out", "refused", "--no-analysis")
        assert refused.returncode == 1 and "preflight failed (sensors agree at rest)" in refused.stderr, \
            refused.stderr
        assert not (rig_dir / "refused").exists()
        env = emulator_env(rig_dir / "run-daq.yaml", {**DEV, "clock": "realtime"})
        done = _lab(rig_dir, env, "run", "run-camera.yaml", "--out", "session", "--max-age-days", "1")
    finally:
        _, camera_err = stop(camera)
    assert camera.returncode == 0, camera_err  # no fill-hook error in the emulated camera
    preflight = _rows(done.stderr)
    assert preflight["commissioning fits this rig"] == preflight["camera frame rate"] == "OK", done.stderr
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip().splitlines()[-1] == "session"
    session = yaml.safe_load((rig_dir / "session" / "run.yaml").read_text())
    assert session["devices"]["daq"]["serial_num"] == "0x00C0FFEE" and session["devices"]["camera"][
        "serial_number"] == "RIGCAM01"
    assert session["emulated_devices"] == ["camera", "daq"]  # never mistaken for a rig session
    assert session["run"]["rig"]["name"] == "rig-test" and session["run"]["fluid"]["name"] == "water-glycerol"

    bag = SessionReader(rig_dir / "session" / "bag")
    states = [m.message for m in bag.decoded_messages({"/shaker/state"})]
    faults = {(s.fault, s.fault_reason) for s in states if s.fault}
    assert states and all(s.backend == "nidaqmx" for s in states) and faults <= {("abort", "node shutting down")}, \
        faults  # the only fault: the node's own taper to zero when the run stops it
    held = [s for s in states if s.state == ShakerState.STATE_HOLDING]
    hold_error = np.array([s.gamma_meas_g for s in held]) / DRIVE["gamma_g"] - 1.0
    t0_s = _stamp_s(states[0])
    plant = _plant(5)  # the platform's true acceleration: the drive through the emulated plant's transfer function
    true_error = np.array([s.drive_amplitude / plant.true_drive_per_g(90.0, _stamp_s(s) - t0_s, s.drive_amplitude)
                           for s in held[::20]]) / DRIVE["gamma_g"] - 1.0
    assert len(held) > 60 / 0.05 * 0.95  # 0.05 s blocks: the 60 s hold, all published
    assert abs(np.mean(hold_error)) < 0.005  # the sim backend's node test: measured mean within 0.5 %
    # the sim backend's controller test: true within 0.1 % (1 block queued); with 8 blocks (0.4 s) queued here the
    # correction reaches the plant later: up to 0.123 % at the hold's start measured (1 run of 5), 0.005 % at its end
    assert np.max(np.abs(true_error)) < 1.5e-3

    rendered = read_records(rig_dir / "frames.csv")
    tracked = [m.message for m in bag.decoded_messages({"/spinners/state"})]
    frames = np.array([m.frame_index for m in tracked])
    assert len(tracked) >= 0.9 * 63.0 * CAMERA_FPS and frames[-1] > 65535  # ids wrapped (16 bits) and unwrapped
    assert all(s.status == s.STATUS_OK for m in tracked for s in m.spinners)
    resets = [i for i, m in enumerate(tracked) if any(s.unwrap_reset for s in m.spinners)] or [0]
    assert resets[-1] <= 2, resets  # a new branch only while the speed is not yet known (the first frames)
    truth = np.array([rendered[(m.frame_index - 1) % 65535 + 1][1] for m in tracked])
    theta = np.array([[s.theta_rad for s in m.spinners] for m in tracked])
    error_deg = np.degrees(theta - truth)
    wrapped = (error_deg + 60.0) % 120.0 - 60.0  # the outline fixes the angle modulo its symmetry
    rms = np.sqrt(np.mean(wrapped**2, axis=0))
    print(f"hardware run: hold error measured mean {100 * np.mean(hold_error):+.3f} %, max "
          f"{100 * np.max(np.abs(hold_error)):.3f} %, true max {100 * np.max(np.abs(true_error)):.3f} % "
          f"({len(held)} states); tracker vs rendered RMS "
          f"{rms.round(3).tolist()} deg, max {np.abs(wrapped).max():.3f} deg over {len(tracked)} frames, "
          f"{int(np.sum(np.diff(frames) - 1))} dropped (load {os.getloadavg()[0]:.1f})")
    assert np.abs(wrapped).max() < 0.5, wrapped
    assert np.ptp(error_deg[resets[-1]:], axis=0).max() < 1.0  # one branch throughout: no slip

    summary = yaml.safe_load((rig_dir / "session" / "analysis" / "summary.yaml").read_text())
    t = np.array([rendered[(m.frame_index - 1) % 65535 + 1][0] for m in tracked])
    speeds = np.gradient(truth, t, axis=0)
    expected = classify(t, truth[:, 1] - truth[:, 0], speeds, revolution_speed_rad_s=0.6)  # the rendered truth's
    assert summary["pairs"][0]["mode"] == expected.mode == "anti-phase", summary["pairs"]
    assert "tracking_error" not in summary  # nothing on the rig knows the truth


def test_spinner_lab_stop_zeroes_the_emulated_daq_output_within_0p2_s(tmp_path):
    """A holding shaker node on the emulated DAQ (wall-clock sample clock); ``spinner-lab stop`` from another
    process; the DAQ's output samples show the drive at zero within 0.2 s of the node having the request.

    The node runs with SCHED_RR and 7 queued blocks of 0.02 s (0.14 s of margin against underflow on this
    saturated shared machine):
    at most (7 + 1) x 0.02 + 0.02 s (operator_stop_s) = 0.18 s from the request to zero drive.
    """
    env = emulator_env(tmp_path / "daq.yaml", {"clock": "realtime", "seed": 0, "output_log": str(tmp_path / "ao")})
    cert = list(SimBackend(seed=0).true_sensitivity_v_per_g)
    probe = Probe()
    probe.listen(ShakerState, "shaker/state", 100)
    node = subprocess.Popen(  # in a session of its own, as a run starts it (its nice value then counts)
        [str(find_executable("shaker_bridge", "shaker_node")), "--ros-args", "-p", "backend:=nidaqmx",
         "-p", f"calibration_v_per_g:={cert}", "-p", f"drive_map_file:={DEFAULT_SIM_MAP}", "-p", "autostart:=true",
         "-p", "gamma_g:=0.5", "-p", "ramp_g_s:=2.0", "-p", "block_s:=0.02", "-p", "latency_blocks:=7",
         "-p", "realtime_priority:=10"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, **env}, start_new_session=True)
    try:
        assert probe.spin_until(lambda: any(m.state == ShakerState.STATE_HOLDING for m in probe.msgs["shaker/state"]),
                                60.0), node.stderr.read() if node.poll() is not None else "never held"
        launched = time.time()
        before = len(probe.msgs["shaker/state"])
        done = subprocess.run(["spinner-lab", "stop", "--domain-id", os.environ["ROS_DOMAIN_ID"]],  # this node only
                              capture_output=True, text=True, timeout=60, env={**os.environ})
        assert done.returncode == 0, done.stdout + done.stderr
        sent = float(re.search(r"at (\d+\.\d+)", done.stdout).group(1))

        def ended() -> list[int]:
            """Indices of the states since the request that are IDLE or FAULT."""
            states = probe.msgs["shaker/state"]
            return [i for i in range(before, len(states))
                    if states[i].state in (ShakerState.STATE_IDLE, ShakerState.STATE_FAULT)]

        probe.spin_until(ended, 10.0)
        states = probe.msgs["shaker/state"]
        # the stop ends the drive cleanly: IDLE, with no fault on the way there
        assert ended() and states[ended()[0]].state == ShakerState.STATE_IDLE, [states[i] for i in ended()[:1]]
        assert all(m.fault == "" for m in states[:ended()[0] + 1])
    finally:
        _, err = stop(node)
        probe.close()
    heard = float(re.search(r"\[INFO\] \[(\d+\.\d+)\] \[\S+\]: shaker/stop: stopping", err).group(1))
    seg = next(s for s in read_output_log(tmp_path / "ao") if s["start_unix_s"] < sent)
    v, fs = seg["samples_v"], seg["sample_rate_hz"]
    t = seg["start_unix_s"] + np.arange(len(v)) / fs
    assert np.max(np.abs(v[(t > sent - 0.2) & (t < sent)])) > 0.3  # driving until the request
    zero = t[np.flatnonzero(np.abs(v) > 1e-6)[-1]]
    print(f"stop: drive at zero {1000 * (zero - heard):.0f} ms after the shaker node had the request, "
          f"{1000 * (zero - sent):.0f} ms after 'spinner-lab stop' sent it, {1000 * (zero - launched):.0f} ms after "
          f"the command was launched (load {os.getloadavg()[0]:.1f}; 0.02 s blocks, 7 queued)")
    assert zero - heard <= 0.2  # what the shaker does with a stop; DDS delivery and Python start-up come on top
