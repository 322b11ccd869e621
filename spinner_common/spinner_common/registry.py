"""Plug-ins found by entry-point group, the way the ``spinner-lab`` verbs are (ROS-free).

A package offers a shaker backend, a frame source, ... by naming its class in its
``setup.py`` under the group, e.g.::

    entry_points={"spinner_lab.shaker_backends": ["sim = shaker_bridge.backends.sim:SimBackend"]}

and every user (node, command line, run) finds it by name here; nobody keeps a list.
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Any


def plugin_names(group: str) -> tuple[str, ...]:
    """The names registered in ``group``, sorted (without importing them)."""
    return tuple(sorted({ep.name for ep in entry_points(group=group)}))


def load_plugin(group: str, name: str, what: str) -> Any:
    """The object registered as ``name`` in ``group``.

    ValueError naming ``what`` (e.g. "shaker backend") and the known names if there is none;
    an ImportError of the plug-in's module propagates (its message says what is missing).
    """
    for ep in entry_points(group=group):
        if ep.name == name:
            return ep.load()
    known = ", ".join(plugin_names(group)) or "none registered"
    raise ValueError(f"unknown {what} {name!r} (known: {known})")
