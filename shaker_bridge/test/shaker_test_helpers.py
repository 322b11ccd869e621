"""Helpers shared by the shaker_bridge tests.

Plain functions, not conftest fixtures: several packages' tests run in one pytest
session, so this module has a unique name.
"""

from __future__ import annotations

import functools

import numpy as np
from shaker_bridge.backends.sim import SimBackend
from shaker_bridge.controller import ControllerConfig, ShakerController
from shaker_bridge.drive_map import DriveMap, commission_sweep
from shaker_bridge.faults import FaultLimits
from shaker_bridge.safety import FaradayTable, SafetyCeiling


@functools.cache
def drive_map() -> DriveMap:
    """A drive map commissioned once on the sim rig (60..120 Hz)."""
    rig = SimBackend(seed=0)
    rig.start()
    return commission_sweep(rig, np.arange(60.0, 121.0, 10.0), rig.true_calibration())


def make_controller(seed: int = 0, calibration=None, limits: FaultLimits | None = None, **cfg) -> tuple:
    """(started controller, its sim backend) with the commissioned calibration and a fast 1 g/s ramp."""
    sim = SimBackend(seed=seed)
    config = ControllerConfig(
        calibration=calibration or sim.true_calibration(),
        drive_map=drive_map(),
        ceiling=SafetyCeiling(FaradayTable.load()),
        limits=limits or FaultLimits(),
        ramp_g_s=cfg.pop("ramp_g_s", 1.0),
        **cfg,
    )
    ctl = ShakerController(sim, config)
    ctl.start()
    return ctl, sim


def run_for(ctl: ShakerController, duration_s: float, heartbeat: bool = True) -> list:
    """Step for duration_s; returns [(status, drive as played in that block or None)]."""
    out = []
    for _ in range(round(duration_s / ctl.dt_s)):
        if heartbeat:
            ctl.heartbeat()
        st = ctl.step()
        blk = ctl.last_block
        fresh = blk is not None and blk.truth is not None and (blk.start_sample + ctl.n) / ctl.fs == st.t_s
        out.append((st, blk.truth["drive_v"] if fresh else None))
    return out
