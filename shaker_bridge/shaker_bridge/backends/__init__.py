"""Backends behind one interface (:class:`base.ShakerBackend`), found by name in an entry-point group.

This package registers ``sim`` (the simulated plant, default) and ``nidaqmx`` (the rig) in
``setup.py``; any installed distribution may add one more: a module with a ShakerBackend
subclass (its own parameters in ``PARAMS``) and one line under :data:`BACKEND_GROUP`.
"""

from __future__ import annotations

from typing import Any

from spinner_common.registry import load_plugin, plugin_names

from shaker_bridge.backends.base import (
    AcquiredBlock,
    BackendError,
    BackendStallError,
    DaqUnavailableError,
    ShakerBackend,
)

BACKEND_GROUP = "spinner_lab.shaker_backends"


def backend_names() -> tuple[str, ...]:
    """Names of the registered backends."""
    return plugin_names(BACKEND_GROUP)


def backend_class(name: str) -> type[ShakerBackend]:
    """The backend class registered as ``name`` (ValueError naming the known ones if none)."""
    cls = load_plugin(BACKEND_GROUP, name, "shaker backend")
    if not (isinstance(cls, type) and issubclass(cls, ShakerBackend)):
        raise ValueError(f"shaker backend {name!r} is registered as {cls!r}, which is not a ShakerBackend")
    return cls


def make_backend(name: str, **kwargs: Any) -> ShakerBackend:
    """Construct a backend by name; keyword arguments go to its constructor."""
    return backend_class(name)(**kwargs)


__all__ = [
    "BACKEND_GROUP",
    "AcquiredBlock",
    "BackendError",
    "BackendStallError",
    "DaqUnavailableError",
    "ShakerBackend",
    "backend_class",
    "backend_names",
    "make_backend",
]
