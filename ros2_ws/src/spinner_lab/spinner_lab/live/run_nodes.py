"""The live-view nodes a run starts (ROS-free): the sync monitor always, the view bridge on request.

:func:`live_nodes` gives them in the form of :func:`spinner_lab.run_nodes.node_parameters`
({process name: (package, executable, parameters)}).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from spinner_lab.run_config import RunConfig


def live_nodes(cfg: RunConfig) -> dict[str, tuple[str, str, dict]]:
    """{process name: (package, executable, parameters)} of the sync monitor and (if enabled) the view bridge."""
    speeds = [abs(float(s["free_speed_rad_s"])) for s in cfg.description.get("spinners", [])]
    nodes = {"sync_monitor": ("spinner_lab", "sync_monitor",
                              {"free_speed_rad_s": sum(speeds) / len(speeds) if speeds else 0.0})}
    if cfg.view.enabled:
        px_per_mm = cfg.sim_params.get("px_per_mm") or cfg.tracker_params.get("px_per_mm") or 12.0
        nodes["view_bridge"] = ("spinner_lab", "view_bridge", {"host": cfg.view.host, "port": cfg.view.port,
                                                               "px_per_mm": float(px_per_mm)})
    return nodes
