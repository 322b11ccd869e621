"""The live-view nodes a run starts (ROS-free): the sync monitor always, the view bridge on request.

:func:`live_nodes` gives them in the form of :func:`spinner_lab.run_nodes.node_parameters`
({process name: (package, executable, parameters)}).
"""

from __future__ import annotations

from spinner_lab.live.view_spec import ViewSpec


def live_nodes(free_speeds_rad_s: list[float], px_per_mm: float, view: ViewSpec) -> dict[str, tuple[str, str, dict]]:
    """{process name: (package, executable, parameters)} of the sync monitor and (if enabled) the view bridge."""
    free = sum(abs(s) for s in free_speeds_rad_s) / len(free_speeds_rad_s) if free_speeds_rad_s else 0.0
    nodes = {"sync_monitor": ("spinner_lab", "sync_monitor", {"free_speed_rad_s": float(free)})}
    if view.enabled:
        nodes["view_bridge"] = ("spinner_lab", "view_bridge", {"host": view.host, "port": view.port,
                                                               "px_per_mm": float(px_per_mm)})
    return nodes
