"""Put the emulated ``nidaqmx`` (tests/emulation/nidaqmx) where the real one sits, in-process or for a child.

In-process: :func:`emulated_nidaqmx` swaps every ``nidaqmx*`` module for the emulated
package for the duration of a ``with`` block and configures its devices. For
processes started by a test (nodes, ``spinner-lab`` verbs): :func:`emulator_env`
puts the emulation first on PYTHONPATH and names the device file.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import yaml

EMULATION_DIR = Path(__file__).resolve().parent / "emulation"


def _nidaqmx_modules() -> dict[str, Any]:
    return {k: v for k, v in sys.modules.items() if k == "nidaqmx" or k.startswith("nidaqmx.")}


@contextmanager
def emulated_nidaqmx(*specs: dict[str, Any]) -> Iterator[Any]:
    """Import ``nidaqmx`` from the emulation with devices ``specs`` (DeviceSpec fields); yields nidaqmx.emulation."""
    saved = _nidaqmx_modules()
    for name in saved:
        del sys.modules[name]
    sys.path.insert(0, str(EMULATION_DIR))
    try:
        import nidaqmx.emulation as emu

        assert Path(emu.__file__).is_relative_to(EMULATION_DIR), f"imported the real nidaqmx from {emu.__file__}"
        emu.configure([emu.DeviceSpec.from_dict(s) for s in (specs or ({},))])
        yield emu
    finally:
        sys.path.remove(str(EMULATION_DIR))
        for name in _nidaqmx_modules():
            del sys.modules[name]
        sys.modules.update(saved)


def emulator_env(config: Path, *specs: dict[str, Any]) -> dict[str, str]:
    """Write the device file ``config`` and return the environment a child process needs to use it."""
    config.write_text(yaml.safe_dump({"devices": [dict(s) for s in specs]}, sort_keys=False))
    path = os.pathsep.join(filter(None, [str(EMULATION_DIR), os.environ.get("PYTHONPATH", "")]))
    return {"PYTHONPATH": path, "SPINNER_LAB_NIDAQMX_EMULATOR": str(config)}


def read_output_log(directory: Path) -> list[dict[str, Any]]:
    """The output samples a (child's) emulated device logged (see nidaqmx.emulation.read_output_log)."""
    with emulated_nidaqmx() as emu:
        return emu.read_output_log(directory)
