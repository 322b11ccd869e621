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
from emulated_daq import emulator_env, read_output_log
from probe import Probe
from rosproc import stop
from shaker_bridge.backends.sim import SimBackend, SimPlant
from shaker_bridge.drive_map import DEFAULT_SIM_MAP
from spinner_lab.run_nodes import find_executable

from spinner_interfaces.msg import ShakerState

pytestmark = pytest.mark.integration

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


def test_a_hardware_run_on_the_emulated_daq_preflights_holds_and_records_its_devices(rig_dir):
    unplugged = emulator_env(rig_dir / "run-daq.yaml", {**DEV, "events": [{"name": "disconnect", "at_s": 0.0,
                                                                           "channel": 1}]})
    refused = _lab(rig_dir, unplugged, "run", "run.yaml", "--out", "refused", "--no-analysis")
    assert refused.returncode == 1 and "preflight failed" in refused.stderr and not (rig_dir / "refused").exists()
    env = emulator_env(rig_dir / "run-daq.yaml", {**DEV, "clock": "realtime"})
    done = _lab(rig_dir, env, "run", "run.yaml", "--out", "session", "--no-analysis", "--max-age-days", "1")
    assert "commissioning fits this rig" in done.stderr, done.stderr  # the preflight table
    assert (rig_dir / "session" / "run.yaml").exists(), done.stderr
    session = yaml.safe_load((rig_dir / "session" / "run.yaml").read_text())
    assert session["devices"]["daq"]["serial_num"] == "0x00C0FFEE" and "daq" in session["emulated_devices"]
    assert session["run"]["rig"]["name"] == "rig-test" and session["run"]["fluid"]["name"] == "water-glycerol"
    from spinner_lab.session.reader import SessionReader

    states = [m.message for m in SessionReader(rig_dir / "session" / "bag").decoded_messages({"/shaker/state"})]
    faults = {(s.fault, s.fault_reason) for s in states if s.fault}
    assert states and all(s.backend == "nidaqmx" for s in states) and faults <= {("abort", "node shutting down")}, \
        faults  # the only fault: the node's own taper to zero when the run stops it
    holding = [s.gamma_meas_g for s in states if s.state == ShakerState.STATE_HOLDING]
    assert len(holding) > 20 and np.mean(holding) == pytest.approx(0.8, rel=0.005)
    assert done.returncode == 0, done.stderr


def test_spinner_lab_stop_zeroes_the_emulated_daq_output_within_0p2_s(tmp_path):
    """A holding shaker node on the emulated DAQ (wall-clock sample clock); ``spinner-lab stop`` from another
    process; the DAQ's output samples show the drive at zero within 0.2 s of the node having the request.

    The node runs with SCHED_RR and 5 queued blocks of 0.02 s (0.1 s of margin against underflow on this
    saturated shared machine):
    at most (5 + 1) x 0.02 + 0.02 s (operator_stop_s) = 0.14 s from the request to zero drive.
    """
    env = emulator_env(tmp_path / "daq.yaml", {"clock": "realtime", "seed": 0, "output_log": str(tmp_path / "ao")})
    cert = list(SimBackend(seed=0).true_sensitivity_v_per_g)
    probe = Probe()
    probe.listen(ShakerState, "shaker/state", 100)
    node = subprocess.Popen(  # in a session of its own, as a run starts it (its nice value then counts)
        [str(find_executable("shaker_bridge", "shaker_node")), "--ros-args", "-p", "backend:=nidaqmx",
         "-p", f"calibration_v_per_g:={cert}", "-p", f"drive_map_file:={DEFAULT_SIM_MAP}", "-p", "autostart:=true",
         "-p", "gamma_g:=0.5", "-p", "ramp_g_s:=2.0", "-p", "block_s:=0.02", "-p", "latency_blocks:=5",
         "-p", "realtime_priority:=10"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env={**os.environ, **env}, start_new_session=True)
    try:
        assert probe.spin_until(lambda: any(m.state == ShakerState.STATE_HOLDING for m in probe.msgs["shaker/state"]),
                                60.0), node.stderr.read() if node.poll() is not None else "never held"
        launched = time.time()
        done = subprocess.run(["spinner-lab", "stop"], capture_output=True, text=True, timeout=60,
                              env={**os.environ})
        assert done.returncode == 0, done.stdout + done.stderr
        sent = float(re.search(r"at (\d+\.\d+)", done.stdout).group(1))
        probe.spin_until(lambda: probe.msgs["shaker/state"][-1].state == ShakerState.STATE_IDLE, 10.0)
        assert probe.msgs["shaker/state"][-1].state == ShakerState.STATE_IDLE
        assert all(m.fault == "" for m in probe.msgs["shaker/state"])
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
          f"the command was launched (load {os.getloadavg()[0]:.1f}; 0.02 s blocks, 5 queued)")
    assert zero - heard <= 0.2  # what the shaker does with a stop; DDS delivery and Python start-up come on top
