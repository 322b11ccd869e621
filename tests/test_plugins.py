"""A shaker backend and a frame source registered from outside the project (entry point only) are
usable by the CLI, the node and the run, found through their registries."""

from __future__ import annotations

import csv
import os
import subprocess

import pytest
from plugin_dist import install_plugin
from probe import Probe
from rosproc import start_node, stop

from spinner_interfaces.msg import ShakerState

BACKEND = '''
"""The simulated plant with another gain: a backend that is not the project's."""
from shaker_bridge.backends.sim import SimBackend, SimPlant
from spinner_common.params import ParamSpec


class StiffSimBackend(SimBackend):
    PARAMS = (*SimBackend.PARAMS, ParamSpec("gain_g_per_v", 1.0, "plant gain, g/V", 0.1, 10.0))

    def __init__(self, *args, gain_g_per_v=1.0, **kwargs):
        super().__init__(*args, plant=SimPlant(gain_g_per_v=gain_g_per_v), **kwargs)
'''

SOURCE = '''
"""Blank frames, as many as the target says: a frame source that is not the project's."""
import time

import numpy as np
from spinner_common.params import ParamSpec
from spinner_tracker.sources.base import Frame, FrameSource


class BlankSource(FrameSource):
    PARAMS = (ParamSpec("level_dn", 40, "grey level of every frame", 0, 255),)

    def __init__(self, target, fps=None, level_dn=40):
        super().__init__()
        self.count, self.level_dn, self.index = int(target), level_dn, 0

    def _next(self, timeout_s):
        if self.index >= self.count:
            self.finished = True
            return None
        self.index += 1
        return Frame(np.full((48, 64), self.level_dn, np.uint8), self.index - 1, None, time.time())
'''


@pytest.fixture(scope="module")
def plugins(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plugins")
    install_plugin(folder, "stiff_backend", BACKEND, "spinner_lab.shaker_backends",
                   "stiff = stiff_backend:StiffSimBackend")
    install_plugin(folder, "blank_source", SOURCE, "spinner_lab.frame_sources", "blank = blank_source:BlankSource")
    return {"PYTHONPATH": os.pathsep.join([str(folder), os.environ.get("PYTHONPATH", "")])}


def _shaker_cli(env, tmp_path, *extra):
    out = tmp_path / "log.csv"
    done = subprocess.run(["spinner-lab", "shaker", "--backend", "stiff", "--f-hz", "90", "--gamma-g", "1.0",
                           "--duration-s", "2.5", "--ramp-g-s", "1.0", "--out", str(out), *extra],
                          capture_output=True, text=True, timeout=120, env={**os.environ, **env})
    return done, out


def test_the_shaker_cli_runs_a_registered_backend_with_its_own_parameter(plugins, tmp_path):
    done, out = _shaker_cli(plugins, tmp_path, "--backend-param", "gain_g_per_v=1.1")
    assert done.returncode == 0, done.stderr
    with open(out) as fh:
        rows = list(csv.DictReader(fh))
    assert rows[-1]["state"] == "HOLDING" and float(rows[-1]["gamma_true_g"]) == pytest.approx(1.0, rel=5e-3)
    refused, _ = _shaker_cli(plugins, tmp_path, "--backend-param", "gain_g_per_v=50")
    assert refused.returncode == 2 and "gain_g_per_v = 50 is outside its range [0.1, 10.0]" in refused.stderr


@pytest.mark.integration
def test_the_shaker_node_runs_a_registered_backend(plugins):
    probe = Probe("plugin_probe")
    probe.listen(ShakerState, "shaker/state", 100)
    node = start_node("shaker_bridge", "shaker_node", "-p", "backend:=stiff", "-p", "gain_g_per_v:=1.1",
                      "-p", "autostart:=true", "-p", "gamma_g:=0.6", "-p", "ramp_g_s:=0.6", env=plugins)
    try:
        holding = lambda: [m for m in probe.msgs["shaker/state"] if m.state == ShakerState.STATE_HOLDING]  # noqa: E731
        assert probe.spin_until(lambda: len(holding()) >= 10, 60.0), node.stderr
    finally:
        stop(node)
        probe.close()
    assert all(m.backend == "stiff" and m.fault == "" for m in holding())
    assert holding()[-1].gamma_meas_g == pytest.approx(0.6, rel=0.01)


def test_the_run_checks_a_registered_backend_and_source_against_their_own_parameters(plugins, monkeypatch):
    monkeypatch.syspath_prepend(plugins["PYTHONPATH"].split(os.pathsep)[0])
    from spinner_common.params import ConfigError
    from spinner_lab.run_config import from_dict, load
    from spinner_tracker.sources import open_source

    raw = load().to_dict()
    cfg = from_dict({**raw, "shaker": {"backend": "stiff", "gain_g_per_v": 1.1}})
    assert cfg.shaker_params["backend"] == "stiff" and cfg.shaker_params["gain_g_per_v"] == 1.1
    with pytest.raises(ConfigError, match=r"shaker.gain_g_per_v = 0 is outside its range \[0.1, 10.0\]"):
        from_dict({**raw, "shaker": {"backend": "stiff", "gain_g_per_v": 0}})
    rig = {"drive_map_file": str(_sim_map()), "calibration_v_per_g": [0.1, -0.1]}
    hardware = from_dict({**raw, "mode": "hardware", "shaker": rig, "tracker": {"source": "blank:3", "level_dn": 90}})
    assert hardware.tracker_params["source"] == "blank:3" and hardware.tracker_params["level_dn"] == 90
    with pytest.raises(ConfigError, match=r"tracker.level_dn = 300 is outside its range \[0, 255\]"):
        from_dict({**raw, "mode": "hardware", "shaker": rig, "tracker": {"source": "blank:3", "level_dn": 300}})
    with open_source("blank:3", level_dn=7) as source:
        frames = list(source)
    assert len(frames) == 3 and int(frames[0].image[0, 0]) == 7


def _sim_map():
    from shaker_bridge.drive_map import DEFAULT_SIM_MAP

    return DEFAULT_SIM_MAP
