"""ophyd-async devices over the plan's ROS link: the shaker, the pair, the simulated rig's reset, the operator.

- :class:`Shaker`: readable (state, frequency, target and measured gamma, fault) and settable:
  ``set(DriveSetpoint)`` calls ``shaker/set_drive`` and completes when the shaker HOLDS the new
  set point (fails on a refusal or the timeout; through a FAULT it keeps waiting: the
  suspenders hold the plan); a 0 g set point calls ``shaker/stop`` and completes on IDLE.
- :class:`Pair`: readable measured pair (run time, one-revolution mean phase, mean speed, LOST).
- :class:`SimReset`: settable; ``set(phi0_rad)`` resets the simulated spinners to (0, phi0).
- :class:`OperatorPrompt`: settable; ``set(text)`` asks the operator and completes on Enter.
- :class:`StepResultReadout`: readable result of the last step (one event per step).

Signals are soft signals the :func:`pump` coroutine refreshes from the link (10 Hz) in the
RunEngine's event loop.
"""

from __future__ import annotations

import asyncio
import math
import sys
import time
from dataclasses import dataclass

from ophyd_async.core import AsyncStatus, StandardReadable, soft_signal_r_and_setter

from spinner_lab.plans.ros_link import RosLink
from spinner_lab.plans.step_analysis import StepResult, current_phase_rad

PUMP_PERIOD_S = 0.1
"""Wall seconds between refreshes of the devices' signals from the link."""

STALE_STATES = 5
"""shaker/state messages after an accepted set point that may still predate it (delivered late)."""


@dataclass(frozen=True)
class DriveSetpoint:
    """A drive set point: frequency (Hz), peak acceleration (g), ramp time (s; 0 = the shaker's rate)."""

    frequency_hz: float
    gamma_g: float
    ramp_time_s: float = 0.0
    timeout_s: float = 600.0
    """Wall seconds to reach HOLDING."""


class Shaker(StandardReadable):
    """The bath shaker as a settable device whose set completes on HOLDING."""

    def __init__(self, link: RosLink, name: str = "shaker") -> None:
        self._link = link
        with self.add_children_as_readables():
            self.state, self._set_state = soft_signal_r_and_setter(str, "NONE")
            self.frequency_hz, self._set_f = soft_signal_r_and_setter(float, math.nan, units="Hz")
            self.gamma_target_g, self._set_target = soft_signal_r_and_setter(float, math.nan, units="g")
            self.gamma_meas_g, self._set_meas = soft_signal_r_and_setter(float, math.nan, units="g")
            self.fault, self._set_fault = soft_signal_r_and_setter(str, "")
        super().__init__(name=name)

    def refresh(self) -> None:
        """Copy the link's latest shaker state into the signals."""
        s = self._link.shaker()
        if s is not None:
            self._set_state(s.state)
            self._set_f(s.frequency_hz)
            self._set_target(s.gamma_target_g)
            self._set_meas(s.gamma_meas_g)
            self._set_fault(s.fault)

    @AsyncStatus.wrap
    async def set(self, value: DriveSetpoint) -> None:
        """Ask for the set point, then wait until the shaker HOLDS it (0 g: stop, wait until IDLE)."""
        loop = asyncio.get_running_loop()
        stopping = value.gamma_g == 0.0
        if stopping:
            await loop.run_in_executor(None, self._link.stop_shaker)
        deadline = time.monotonic() + value.timeout_s
        while not stopping:
            try:
                await loop.run_in_executor(None, self._link.set_drive, value.frequency_hz, value.gamma_g,
                                           value.ramp_time_s)
                break
            except ValueError as exc:  # refused in a latched FAULT: retry until it clears (suspenders hold the plan)
                if "fault" not in str(exc).lower() or time.monotonic() > deadline:
                    raise
                await asyncio.sleep(PUMP_PERIOD_S)
        await asyncio.sleep(2 * PUMP_PERIOD_S)  # the state published after the request
        accepted_at = self._link.shaker_states
        faulted = False  # after a FAULT is reset the shaker is IDLE: the suspenders redo this set
        while True:
            s = self._link.shaker()
            faulted = faulted or (s is not None and s.state == "FAULT")
            if not stopping and not faulted and s is not None and s.state == "IDLE" \
                    and self._link.shaker_states > accepted_at + STALE_STATES:
                raise RuntimeError(f"the shaker was stopped while going to {value} (shaker/stop from elsewhere: "
                                   "spinner-lab stop, the live view, an operator)")
            # a FAULT is the suspenders' to handle (the plan waits, then redoes this set); else the timeout ends it
            if s is not None and (s.state == "IDLE" if stopping else (
                    s.state == "HOLDING" and abs(s.frequency_hz - value.frequency_hz) < 1e-6
                    and abs(s.gamma_target_g - value.gamma_g) < 1e-6)):
                return
            if time.monotonic() > deadline:
                raise TimeoutError(f"the shaker did not reach {value} within {value.timeout_s:.0f} s "
                                   f"(state {s.state if s else 'unknown'})")
            await asyncio.sleep(PUMP_PERIOD_S)


class Pair(StandardReadable):
    """The measured pair (tracker, or the model on the simulated rig) as readable signals."""

    def __init__(self, link: RosLink, name: str = "pair") -> None:
        self._link = link
        with self.add_children_as_readables():
            self.run_time_s, self._set_t = soft_signal_r_and_setter(float, math.nan, units="s")
            self.phase_rad, self._set_phase = soft_signal_r_and_setter(float, math.nan, units="rad")
            self.mean_speed_rad_s, self._set_speed = soft_signal_r_and_setter(float, math.nan, units="rad/s")
            self.lost, self._set_lost = soft_signal_r_and_setter(bool, False)
        super().__init__(name=name)
        self.window_s = 120.0
        """Run-time seconds of samples the phase signal is computed from (a few revolutions: refreshed at 10 Hz)."""

    def refresh(self) -> None:
        """Copy the link's latest pair state into the signals (the phase: one-revolution mean, folded)."""
        now = self._link.now_s()
        self._set_lost(self._link.spinner_lost())
        if now is None:
            return
        self._set_t(now)
        recent = self._link.samples(since_s=now - self.window_s)
        if recent.t_s.size >= 2:
            self._set_phase(current_phase_rad(recent))
            self._set_speed(recent.mean_speed_rad_s())


class SimReset(StandardReadable):
    """The simulated rig's reset: ``set(phi0_rad)`` puts the pair at theta = (0, phi0), free speeds."""

    def __init__(self, link: RosLink, name: str = "sim_reset") -> None:
        self._link = link
        with self.add_children_as_readables():
            self.phi0_rad, self._set_phi0 = soft_signal_r_and_setter(float, math.nan, units="rad")
        super().__init__(name=name)

    @AsyncStatus.wrap
    async def set(self, value: float) -> None:
        """Reset the simulated pair (blocking service call in a worker thread)."""
        await asyncio.get_running_loop().run_in_executor(None, self._link.sim_reset, [0.0, float(value)])
        self._set_phi0(float(value))


class OperatorPrompt(StandardReadable):
    """An operator's manual step: ``set(text)`` prints the request and completes when the operator presses Enter."""

    def __init__(self, name: str = "operator", stream=None) -> None:
        self._stream = stream if stream is not None else sys.stdin
        with self.add_children_as_readables():
            self.last_prompt, self._set_prompt = soft_signal_r_and_setter(str, "")
        super().__init__(name=name)

    @AsyncStatus.wrap
    async def set(self, value: str) -> None:
        """Ask, then wait for a line on the input stream."""
        print(f"\n[operator] {value}\n[operator] press Enter when done.", file=sys.stderr, flush=True)
        line = await asyncio.get_running_loop().run_in_executor(None, self._stream.readline)
        if not line:
            raise RuntimeError(f"no operator to answer {value!r} (input closed)")
        self._set_prompt(value)


RESULT_FIELDS = tuple(StepResult.__dataclass_fields__)

CALIBRATION_FIELDS = {**{f"{name}_{k}{unit}": (float, math.nan) for name, unit in (
    ("tau_nu", "_s"), ("tau_nu", "_err_s"), ("omega0", "_rad_s")) for k in (1, 2)},
    "decay_samples_1": (int, 0), "decay_samples_2": (int, 0)}
"""A spin_down step's fit per spinner (tau_nu, its standard error, the speed before the cut, samples fitted);
NaN / 0 for the other steps."""


class StepResultReadout(StandardReadable):
    """The last step's result and settings, read once per step into the plan's primary stream."""

    def __init__(self, name: str = "step") -> None:
        self._setters = {}
        with self.add_children_as_readables():
            for field, kind in (("index", int), ("label", str), ("measure", str), ("frequency_hz", float),
                                ("gamma_g", float),
                                ("displacement_mm", float), ("d_mm", float), ("d_over_lambda", float),
                                ("delta_omega_rad_s", float),
                                ("initial_phase_rad", float), ("settled", bool),
                                ("settle_s", float)):
                sig, setter = soft_signal_r_and_setter(kind, kind())
                setattr(self, field, sig)
                self._setters[field] = setter
            for field in RESULT_FIELDS:
                kind = {"mode": str, "samples": int}.get(field, float)
                sig, setter = soft_signal_r_and_setter(kind, kind())
                setattr(self, field, sig)
                self._setters[field] = setter
            for field, (kind, default) in CALIBRATION_FIELDS.items():
                sig, setter = soft_signal_r_and_setter(kind, default)
                setattr(self, field, sig)
                self._setters[field] = setter
        super().__init__(name=name)

    def put(self, values: dict) -> None:
        """Set the readout's signals (keys: the settings above, the StepResult fields and, for a spin_down, the
        CALIBRATION_FIELDS; those not given are reset)."""
        for key, (_kind, default) in CALIBRATION_FIELDS.items():
            self._setters[key](values.get(key, default))
        for key, value in values.items():
            if key in self._setters:
                self._setters[key](value)


async def pump(devices: list, stop: asyncio.Event) -> None:
    """Refresh the devices' signals from the link until ``stop`` is set."""
    while not stop.is_set():
        for d in devices:
            d.refresh()
        try:
            await asyncio.wait_for(stop.wait(), PUMP_PERIOD_S)
        except TimeoutError:
            pass
