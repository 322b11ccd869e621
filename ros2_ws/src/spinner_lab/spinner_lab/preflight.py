"""A run's preflight: every package's check items, and what the session records about its devices (ROS-free).

Items come from the functions registered in the entry-point group
``spinner_lab.checks`` (:mod:`spinner_common.checks`); ``spinner-lab check`` prints them
and a hardware run refuses to start on any FAIL. A row that opened a device names it,
and the session writes them into its ``run.yaml``: ``devices`` (by role) and
``emulated_devices`` (the roles that were not real hardware).
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any

from spinner_common.checks import CHECKS_GROUP, CheckOptions, CheckResult

from spinner_lab.run_config import RunConfig


def run_checks(cfg: RunConfig, options: CheckOptions) -> list[CheckResult]:
    """Every registered package's rows for run ``cfg`` (a provider that fails is a FAIL row naming it)."""
    rows: list[CheckResult] = []
    for ep in sorted(entry_points(group=CHECKS_GROUP), key=lambda e: e.name):
        try:
            rows += ep.load()(cfg.to_dict(), options)
        except Exception as exc:  # a broken provider must not hide the others; the table names it
            rows.append(CheckResult(f"{ep.name} checks", ep.value, False, f"{type(exc).__name__}: {exc}"))
    return rows


def session_devices(cfg: RunConfig, rows: list[CheckResult]) -> dict[str, Any]:
    """``devices`` (role -> identity) and ``emulated_devices`` for the session's run.yaml.

    In simulation every device is the simulation's; on hardware they are what the checks opened
    (a role without a row stays unknown, and counts as emulated: a session can never pass for a
    rig session by omission).
    """
    if cfg.mode == "sim":
        devices: dict[str, Any] = {
            "daq": {"backend": cfg.shaker_params.get("backend"), "simulated": True},
            "camera": {"source": "spinner_sim renderer" if cfg.measures_frames else "none (model output)",
                       "simulated": True},
        }
    else:
        devices = {"daq": {"unknown": True, "simulated": True}, "camera": {"unknown": True, "simulated": True}}
        for row in rows:
            if row.device is not None:
                info = dict(row.device)
                devices[str(info.pop("role", row.item))] = info
    return {"devices": devices, "emulated_devices": sorted(r for r, d in devices.items() if d.get("simulated", True))}
