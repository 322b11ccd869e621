"""Emulated ``nidaqmx.stream_readers``: the analog multi-channel reader."""

from __future__ import annotations

import ctypes

import numpy as np

from nidaqmx.constants import READ_ALL_AVAILABLE
from nidaqmx.error_codes import DAQmxErrors
from nidaqmx.errors import DaqError


class AnalogMultiChannelReader:
    """Reads blocks of samples of every AI channel of a task into a (channels, n) float64 array."""

    def __init__(self, task_in_stream) -> None:
        self._in_stream = task_in_stream
        self._task = task_in_stream._task
        self.verify_array_shape = True

    def read_many_sample(self, data, number_of_samples_per_channel=READ_ALL_AVAILABLE, timeout=10.0) -> int:
        """Fill ``data`` with the next samples (waiting up to ``timeout``); returns samples per channel."""
        task = self._task
        n = int(number_of_samples_per_channel)
        if n == READ_ALL_AVAILABLE:
            raise DaqError("The emulator reads a given number of samples (not READ_ALL_AVAILABLE).",
                           DAQmxErrors.INVALID_ATTRIBUTE_VALUE, task.name)
        if not isinstance(data, np.ndarray) or data.dtype != np.float64 or not data.flags.c_contiguous \
                or not data.flags.writeable:
            raise ctypes.ArgumentError("argument 5: TypeError: array must be writable C-contiguous numpy.float64")
        if self.verify_array_shape and data.shape != (self._in_stream.num_chans, n):
            raise DaqError(f"Read cannot be performed because the NumPy array passed into this function is not "
                           f"shaped correctly. You must pass in a NumPy array of the correct shape based on the "
                           f"number of channels in task and the number of samples per channel requested.\n\n"
                           f"Shape of NumPy Array provided: {data.shape}\nShape of NumPy Array required: "
                           f"{(self._in_stream.num_chans, n)}", DAQmxErrors.UNKNOWN, task.name)
        data[:] = task._need_device().read(task, n, float(timeout))
        return n
