"""Backends behind one interface (:class:`base.ShakerBackend`): ``sim`` (default) and ``nidaqmx``."""

from __future__ import annotations

from shaker_bridge.backends.base import (
    AcquiredBlock,
    BackendError,
    BackendStallError,
    DaqUnavailableError,
    ShakerBackend,
)

BACKEND_NAMES = ("sim", "nidaqmx")


def make_backend(name: str, **kwargs) -> ShakerBackend:
    """Construct a backend by name; keyword arguments go to its constructor."""
    if name == "sim":
        from shaker_bridge.backends.sim import SimBackend

        return SimBackend(**kwargs)
    if name == "nidaqmx":
        from shaker_bridge.backends.nidaqmx_backend import NidaqmxBackend

        return NidaqmxBackend(**kwargs)
    raise ValueError(f"backend must be one of {BACKEND_NAMES}, got {name!r}")


__all__ = [
    "BACKEND_NAMES",
    "AcquiredBlock",
    "BackendError",
    "BackendStallError",
    "DaqUnavailableError",
    "ShakerBackend",
    "make_backend",
]
