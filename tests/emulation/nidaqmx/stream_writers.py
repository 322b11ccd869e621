"""Emulated ``nidaqmx.stream_writers``: the analog single-channel writer."""

from __future__ import annotations

import ctypes

import numpy as np

AUTO_START_UNSET = object()


def _check_array(data: object, ndim: int) -> np.ndarray:
    """What the real writer and its C interface accept: a C-contiguous float64 array of ``ndim``."""
    if not isinstance(data, np.ndarray) or data.dtype != np.float64 or not data.flags.c_contiguous:
        raise ctypes.ArgumentError("argument 6: TypeError: array must be C-contiguous numpy.float64")
    if data.ndim != ndim:
        from nidaqmx.error_codes import DAQmxErrors
        from nidaqmx.errors import DaqError

        raise DaqError(f"Write cannot be performed because the NumPy array passed into this function is not "
                       f"shaped correctly: expected {ndim} dimension(s), got {data.ndim}.",
                       DAQmxErrors.UNKNOWN)
    return data


class AnalogSingleChannelWriter:
    """Writes blocks of samples to the one AO channel of a task."""

    def __init__(self, task_out_stream, auto_start=AUTO_START_UNSET) -> None:
        self._out_stream = task_out_stream
        self._task = task_out_stream._task
        self._auto_start = auto_start
        self.verify_array_shape = True

    @property
    def auto_start(self):
        """Whether a write starts the task (many-sample writes default to False)."""
        return self._auto_start

    def write_many_sample(self, data, timeout=10.0) -> int:
        """Queue the samples; returns how many were written."""
        data = _check_array(data, 1)
        task = self._task
        dev = task._need_device()
        written = dev.write(task, data, float(timeout))
        if self._auto_start is True and not task._running:
            task.start()
        return written
