"""Emulated ``nidaqmx.system``: the local system's devices and their identity."""

from __future__ import annotations

from collections import namedtuple

from nidaqmx import emulation

DriverVersion = namedtuple("DriverVersion", ["major_version", "minor_version", "update_version"])


class Device:
    """A device by name; its properties raise DaqError (INVALID_DEVICE_ID) if there is no such device."""

    def __init__(self, name: str) -> None:
        self._name = name

    @property
    def name(self) -> str:
        """Device name."""
        return self._name

    @property
    def product_type(self) -> str:
        """Product name."""
        return emulation.device(self._name).spec.product_type

    @property
    def serial_num(self) -> int:
        """Serial number."""
        return int(emulation.device(self._name).spec.serial_num)

    @property
    def is_simulated(self) -> bool:
        """Always True: an emulated device is a simulated one, whatever else it says."""
        emulation.device(self._name)
        return True

    @property
    def ai_physical_chans(self) -> list[str]:
        """Names of the AI physical channels (``Dev1/ai0`` ...)."""
        spec = emulation.device(self._name).spec
        return [f"{spec.name}/{c}" for c in spec.ai_channels]

    @property
    def ao_physical_chans(self) -> list[str]:
        """Names of the AO physical channels."""
        spec = emulation.device(self._name).spec
        return [f"{spec.name}/{c}" for c in spec.ao_channels]

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Device) and other._name == self._name

    def __hash__(self) -> int:
        return hash(self._name)


class _DeviceCollection(list):
    """The system's devices (a list of Device), also indexable by name."""

    @property
    def device_names(self) -> list[str]:
        """Names of the devices."""
        return [d.name for d in self]

    def __getitem__(self, key):
        if isinstance(key, str):
            return next(d for d in self if d.name == key)
        return super().__getitem__(key)


class System:
    """The local system."""

    @staticmethod
    def local() -> System:
        """The system this process runs on."""
        return System()

    @property
    def devices(self) -> _DeviceCollection:
        """Every emulated device present."""
        return _DeviceCollection(Device(name) for name, dev in emulation.devices().items() if not dev.removed)

    @property
    def driver_version(self) -> DriverVersion:
        """A made-up driver version of the emulator."""
        return DriverVersion(0, 0, 0)
