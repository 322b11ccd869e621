"""Load the real nidaqmx package's constants, error codes and errors under their own names.

The emulator replaces the driver-facing parts of ``nidaqmx`` (tasks, streams, the
system) and nothing else: the enums and exception classes the product code compares
against are NI's own, read from the installed ``nidaqmx`` distribution (which needs
no driver for these three pure-Python modules).
"""

from __future__ import annotations

import importlib.util
import sys
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path


def _real_dir() -> Path:
    try:
        path = Path(str(distribution("nidaqmx").locate_file("nidaqmx")))
    except PackageNotFoundError:
        raise ImportError("the emulated nidaqmx needs the real nidaqmx package installed "
                          "(its constants and errors): pip install nidaqmx") from None
    if not (path / "constants.py").is_file():
        raise ImportError(f"the real nidaqmx package has no constants.py under {path}")
    return path


def load_real_modules() -> None:
    """Put nidaqmx.error_codes, nidaqmx.constants and nidaqmx.errors (NI's files) into sys.modules."""
    real = _real_dir()
    for name in ("error_codes", "constants", "errors"):
        full = f"nidaqmx.{name}"
        if full in sys.modules and getattr(sys.modules[full], "__file__", None) == str(real / f"{name}.py"):
            continue
        spec = importlib.util.spec_from_file_location(full, real / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        sys.modules[full] = module
        spec.loader.exec_module(module)
