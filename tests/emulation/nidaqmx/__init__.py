"""An emulated ``nidaqmx`` (NI-DAQmx Python API 1.7 subset) in front of the simulated shaker plant.

Test code only: put ``tests/emulation`` first on ``sys.path`` / ``PYTHONPATH`` and the
project's real NI-DAQmx backend (``shaker_bridge.backends.nidaqmx_backend``) runs
unchanged against devices emulated by :mod:`nidaqmx.emulation`, whose inputs answer
the outputs through the physics of ``shaker_bridge.backends.sim``. The constants,
error codes and exception classes are the real package's (see :mod:`nidaqmx._real`).

What is emulated: tasks with AI voltage channels (IEPE excitation, coupling,
open-channel detection) and AO voltage channels (idle behaviour), the sample clock
(AO on the AI sample clock, continuous buffers sized as NI documents), the AO
buffer's regeneration and underflow behaviour, AI buffer overflow, read and write
timeouts, range and reservation errors, device removal, ``nidaqmx.system`` device
identity. What is not: every other API, other timing modes and triggers, device
calibration, the real devices' analog front ends beyond an ideal AC coupling.
"""

from nidaqmx import _real

_real.load_real_modules()

from nidaqmx import constants, error_codes, errors, stream_readers, stream_writers, system  # noqa: E402  (the real modules, loaded above)  # noqa: E402, I001
from nidaqmx.errors import DaqError, DaqReadError, DaqWarning, DaqWriteError  # noqa: E402
from nidaqmx.task import Task  # noqa: E402

__version__ = "1.7.0+emulated"

__all__ = ["DaqError", "DaqReadError", "DaqWarning", "DaqWriteError", "Task", "constants", "error_codes", "errors",
           "stream_readers", "stream_writers", "system"]
