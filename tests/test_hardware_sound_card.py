"""The second DAQ path: the shaker node on a sound card (``backend:=sounddevice``, found through the
``spinner_lab.shaker_backends`` entry point) through PortAudio's JACK host API, against JACK's dummy
driver with the simulated plant as another JACK client (tests/emulated_sound_card.py).

Real: jackd2 (dummy driver: JACK's period clock, no sound hardware), PortAudio and sounddevice,
the product's backend and node. Emulated: what the line output drives and the line input hears
(the plant's physics). A missing package fails with the command that installs it.
"""

from __future__ import annotations

import ctypes.util
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from probe import Probe
from rosproc import start_node, stop
from shaker_bridge.backends.sim import SimBackend
from shaker_bridge.drive_map import DEFAULT_SIM_MAP

from spinner_interfaces.msg import ShakerState

pytestmark = [pytest.mark.integration, pytest.mark.alone]

APT_HINT = "as root: apt-get install -y jackd2 libportaudio2 (make setup does it when run as root)"


def _require_jack() -> None:
    assert shutil.which("jackd"), f"jackd (JACK 2) is missing: {APT_HINT}"
    assert ctypes.util.find_library("portaudio"), f"PortAudio (libportaudio2) is missing: {APT_HINT}"


@pytest.fixture
def jack_plant():
    """A JACK server on the dummy driver (10 kHz) named for this test, and the plant as its client."""
    _require_jack()
    server = f"spinner-lab-{os.getpid()}"
    env = {"JACK_DEFAULT_SERVER": server, "JACK_NO_START_SERVER": "1"}
    jackd = subprocess.Popen(["jackd", "--no-realtime", "-t", "10000", "-n", server, "-d", "dummy", "-r", "10000",
                              "-p", "250", "-C", "0", "-P", "0"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True, start_new_session=True)
    plant = None
    try:
        time.sleep(1.0)
        assert jackd.poll() is None, jackd.stderr.read()
        plant = subprocess.Popen([sys.executable, str(Path(__file__).parent / "emulated_sound_card.py"), "--server",
                                  server, "--output-full-scale-v", "2.0"], stdout=subprocess.PIPE,
                                 stderr=subprocess.PIPE, text=True, env={**os.environ, **env}, start_new_session=True)
        assert plant.stdout.readline().strip() == "ready", plant.stderr.read()
        yield env
    finally:
        if plant is not None:
            _, err = stop(plant)
            assert plant.returncode == 0, err  # no error in the plant's JACK callback
        stop(jackd)


def test_the_shaker_node_holds_on_a_sound_card_through_jack(jack_plant):
    probe = Probe()
    probe.listen(ShakerState, "shaker/state", 100)
    cert = list(SimBackend(seed=0).true_sensitivity_v_per_g)
    node = start_node("shaker_bridge", "shaker_node", "-p", "backend:=sounddevice", "-p", "device:=plant",
                      "-p", "output_full_scale_v:=2.0", "-p", f"calibration_v_per_g:={cert}",
                      "-p", f"drive_map_file:={DEFAULT_SIM_MAP}", "-p", "autostart:=true", "-p", "gamma_g:=0.5",
                      "-p", "ramp_g_s:=1.0", "-p", "frequency_hz:=90.0", "-p", "latency_blocks:=2",
                      env=jack_plant)
    try:
        holding = lambda: [m for m in probe.msgs["shaker/state"] if m.state == ShakerState.STATE_HOLDING]  # noqa: E731
        assert probe.spin_until(lambda: len(holding()) >= 40, 90.0), \
            node.stderr.read() if node.poll() is not None else [m.fault_reason for m in probe.msgs["shaker/state"]][-3:]
    finally:
        stop(node)
        probe.close()
    states = probe.msgs["shaker/state"]
    assert all(m.backend == "sounddevice" for m in states)
    assert {m.fault for m in states} <= {"", "abort"}, {m.fault_reason for m in states}
    gamma = np.array([m.gamma_meas_g for m in holding()])
    print(f"sound card via JACK: held 0.5 g at {np.mean(gamma):.4f} g mean, spread {np.std(gamma):.2e} g over "
          f"{len(gamma)} states (load {os.getloadavg()[0]:.1f})")
    assert np.mean(gamma) == pytest.approx(0.5, rel=0.005)  # the sim backend's node test: 0.5 %
