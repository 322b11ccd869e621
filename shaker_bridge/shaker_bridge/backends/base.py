"""The backend interface: blocks in, blocks out, one sample clock.

Every call to :meth:`ShakerBackend.exchange` hands over one block of drive
samples and returns one block of the two accelerometer inputs (volts), all on the
same sample clock. Sample indices are absolute (0 = first sample after start).
The drive block written by the exchange that returns input block k plays during
input block ``k + latency_blocks``, i.e. at absolute samples starting at
:attr:`ShakerBackend.next_write_sample` (read it before the call).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

import numpy as np
from spinner_common.params import ParamSpec

if TYPE_CHECKING:
    from shaker_bridge.estimator import SensorCalibration


class BackendError(RuntimeError):
    """The DAQ (or the simulated one) failed; the output has halted (zero volts)."""


class BackendStallError(BackendError):
    """The DAQ did not deliver a block in time (stall, underflow or read timeout)."""


class DaqUnavailableError(BackendError):
    """The hardware driver (NI-DAQmx) or the device is not present on this machine."""


@dataclass(frozen=True)
class AcquiredBlock:
    """One input block: absolute first sample index, (2, n) volts, each channel's full scale (V).

    ``open_channel`` holds the DAQ's open-channel flags per channel, or None when the
    hardware cannot tell. ``truth`` is sim-only ground truth (``accel_g``: true platform
    acceleration at the sensors' mean, ``drive_v``: the drive as played), else None.
    """

    start_sample: int
    samples_v: np.ndarray
    ai_range_v: tuple[float, float]
    open_channel: tuple[bool, bool] | None = None
    truth: dict[str, np.ndarray] | None = None


class ShakerBackend(ABC):
    """Common constructor arguments and checks of every backend.

    A backend is found by name in the entry-point group ``spinner_lab.shaker_backends``
    (:mod:`shaker_bridge.backends`). Besides the common arguments below, it declares its own
    constructor keywords as :attr:`PARAMS` (ParamSpecs, names = keywords): the node declares
    them as its parameters, the CLI takes them as ``--backend-param NAME=VALUE`` and a run
    description as keys of its ``shaker`` section.

    Parameters
    ----------
    sample_rate_hz : float, default 10000
        The one sample clock of drive and inputs.
    block_s : float, default 0.05
        Block length (s); one control update per block (20 Hz by default).
    drive_limit_v : float, default 10
        Largest allowed drive magnitude (V); blocks beyond it are refused.
    ai_range_v : float, default 5
        Input full scale (+/- V) of both accelerometer channels.
    latency_blocks : int, default 1
        Output lead: blocks queued ahead of the input (zeros at start).
    """

    n_channels = 2
    PARAMS: ClassVar[tuple[ParamSpec, ...]] = ()
    """This backend's own constructor keywords, declared with their defaults and ranges."""
    paced_by_node_clock: ClassVar[bool] = False
    """True for a simulated plant: the node steps it on its (possibly simulated) clock; False for
    hardware, which a thread steps as fast as the DAQ's sample clock delivers blocks."""
    default_drive_map: ClassVar[Path | None] = None
    """The drive map used when none is given (None: a commissioning sweep's map is required)."""
    knows_its_calibration: ClassVar[bool] = False
    """True if :meth:`commissioned_calibration` gives one (a simulated plant knows its sensors);
    False: the accelerometer sensitivities must be given (checked before a run starts)."""

    def __init__(
        self,
        sample_rate_hz: float = 10_000.0,
        block_s: float = 0.05,
        drive_limit_v: float = 10.0,
        ai_range_v: float = 5.0,
        latency_blocks: int = 1,
    ) -> None:
        if not sample_rate_hz > 0:
            raise ValueError(f"sample_rate_hz must be > 0, got {sample_rate_hz!r}")
        n = round(block_s * sample_rate_hz)
        if n < 16:
            raise ValueError(f"block_s={block_s!r} gives {n} samples per block; need >= 16")
        if not drive_limit_v > 0:
            raise ValueError(f"drive_limit_v must be > 0, got {drive_limit_v!r}")
        if not ai_range_v > 0:
            raise ValueError(f"ai_range_v must be > 0, got {ai_range_v!r}")
        if latency_blocks < 0 or int(latency_blocks) != latency_blocks:
            raise ValueError(f"latency_blocks must be an integer >= 0, got {latency_blocks!r}")
        self.sample_rate_hz = float(sample_rate_hz)
        self.block_size = n
        self.drive_limit_v = float(drive_limit_v)
        self.ai_range_v = float(ai_range_v)
        self.latency_blocks = int(latency_blocks)
        self._blocks_read = 0

    @property
    def block_s(self) -> float:
        """Block duration (s) on the sample clock."""
        return self.block_size / self.sample_rate_hz

    @property
    def time_s(self) -> float:
        """Sample-clock time (s) of the next input block's first sample."""
        return self._blocks_read * self.block_s

    @property
    def next_write_sample(self) -> int:
        """Absolute sample index at which the next written drive block will start playing."""
        return (self._blocks_read + self.latency_blocks) * self.block_size

    def check_drive(self, drive_v: np.ndarray) -> np.ndarray:
        """Validate one drive block (shape and limit); return it as float64."""
        d = np.asarray(drive_v, float)
        if d.shape != (self.block_size,):
            raise ValueError(f"drive block must have shape ({self.block_size},), got {d.shape}")
        peak = float(np.max(np.abs(d))) if d.size else 0.0
        if not peak <= self.drive_limit_v * (1 + 1e-12):
            raise ValueError(f"drive block peak {peak!r} V exceeds drive_limit_v={self.drive_limit_v!r}")
        return d

    def commissioned_calibration(self) -> SensorCalibration | None:
        """The accelerometer calibration to use when none is given (None: it must be given)."""
        return None

    def inject(self, name: str, at_s: float, **params: float) -> None:
        """Schedule a fault or disturbance hook; a backend without hooks refuses (ValueError)."""
        raise ValueError(f"{type(self).__name__} takes no injections (only a simulated plant does)")

    @abstractmethod
    def start(self) -> None:
        """Start the clock with ``latency_blocks`` zero blocks queued."""

    @abstractmethod
    def exchange(self, drive_v: np.ndarray) -> AcquiredBlock:
        """Queue one drive block, return the next input block. Raises BackendError on DAQ failure."""

    @abstractmethod
    def recover(self) -> None:
        """After a BackendError: restart with zero output queued (raises if impossible)."""

    @abstractmethod
    def stop(self) -> None:
        """Stop the clock; the output goes to and stays at zero volts."""

    def close(self) -> None:
        """Release the hardware (default: stop)."""
        self.stop()

    def device_info(self) -> dict[str, object]:
        """What identifies the device behind this backend (backend name, product, serial, ...) and
        ``simulated``: True unless it is real hardware."""
        return {"backend": type(self).__name__, "simulated": True}

    def __enter__(self) -> ShakerBackend:
        self.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()
