"""The bluesky plans of a plan file: one run, one checkpointed step after another, one event per step.

A step: (ask the operator,) set the drive and wait for HOLDING, (simulation: reset the pair
to its initial phase,) then measure, and read its result into the primary stream. What it
measures (``measure``): ``phase``: wait until the phase has settled, hold N revolutions, the
pair's phase and mode; ``free_speed``: wait until the speeds have settled, hold N revolutions,
each spinner's mean speed; ``spin_down``: wait until the speeds have settled, cut the drive
(the shaker's quick stop, not a ramp), track the decay, fit Omega0 exp(-t/tau_nu) per spinner.
Every step's start, hold (or cut) and end are published on ``plan/events``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any

import bluesky.plan_stubs as bps
import bluesky.preprocessors as bpp
import numpy as np
from spinner_common.phase import DEATH_FRACTION

from spinner_lab.plans.calibration import DECAY_FROM_FRACTION, decay_window, fit_decay
from spinner_lab.plans.devices import DriveSetpoint, OperatorPrompt, Pair, Shaker, SimReset, StepResultReadout
from spinner_lab.plans.plan_file import PlanConfig
from spinner_lab.plans.ros_link import RosLink
from spinner_lab.plans.step_analysis import PairSamples, current_phase_rad, settled, speeds_settled, step_result

POLL_S = 0.5
"""Wall seconds between looks at the pair while settling and holding."""

REFERENCE_SAMPLES = 10
"""Samples at the start of a step whose mean |speed| is the step's reference (for amplitude death); also the
fewest samples a hold has (a speed transient, e.g. after a shaker fault, must not end it at once)."""


@dataclass
class PlanDevices:
    """Everything a plan drives and reads."""

    link: RosLink
    shaker: Shaker
    pair: Pair
    readout: StepResultReadout
    sim_reset: SimReset | None = None
    operator: OperatorPrompt | None = None
    positions_mm: tuple[list[tuple[float, float]], list[float]] | None = None
    """Where the spinners are now and their free speeds (None: the run's)."""


def _wait_for_samples(link: RosLink, after_s: float, count: int) -> Generator[Any, Any, PairSamples]:
    """Sleep until ``count`` pair samples at run time > ``after_s`` have arrived."""
    while True:
        samples = link.samples(since_s=after_s + 1e-9)
        if samples.t_s.size >= count:
            return samples
        yield from bps.sleep(POLL_S)


def _come_to_rest(index: int, step: dict[str, Any], dev: PlanDevices,
                  progress: Callable[[str, dict[str, Any]], None]) -> Generator[Any, Any, None]:
    """Stop the drive and wait until the pair turns slower than the death fraction of its speed before."""
    link = dev.link
    now = link.now_s()
    before = link.samples(since_s=now - 60.0).mean_speed_rad_s() if now is not None else 0.0
    progress("stopping", {"index": index, "label": step["label"]})
    yield from bps.mv(dev.shaker, DriveSetpoint(step["frequency_hz"], 0.0))
    stop_s = link.now_s()
    while True:
        yield from bps.sleep(POLL_S)
        recent = link.samples(since_s=link.now_s() - 5.0)
        if recent.mean_speed_rad_s() < DEATH_FRACTION * before or link.now_s() - stop_s > step["rest_timeout_s"]:
            return


def _settle_and_hold(index: int, step: dict[str, Any], link: RosLink, start: float, interruptions: int,
                     progress: Callable[[str, dict[str, Any]], None]) -> Generator[Any, Any, tuple | None]:
    """Settle, then hold; (reference speed, settled, hold start, hold samples), or None if a suspension cut in."""
    label = step["label"]
    reference = (yield from _wait_for_samples(link, start - 1e-9, REFERENCE_SAMPLES)).mean_speed_rad_s()
    ok = False
    while True:
        samples = link.samples(since_s=start)
        if settled(samples, step["settle_tolerance_rad"], reference):
            ok = True
            break
        if samples.t_s[-1] - start > step["settle_timeout_s"]:
            break
        progress("settling", {"index": index, "label": label, "phase_rad": current_phase_rad(samples)})
        yield from bps.sleep(POLL_S)
        if link.interruptions != interruptions:
            return None
    hold = yield from _hold(index, step, link, float(samples.t_s[-1]), ok, interruptions, progress)
    return None if hold is None else (reference, ok, float(samples.t_s[-1]), hold)


def _hold(index: int, step: dict[str, Any], link: RosLink, hold_start: float, ok: bool, interruptions: int,
          progress: Callable[[str, dict[str, Any]], None]) -> Generator[Any, Any, PairSamples | None]:
    """Hold ``hold_revolutions`` from ``hold_start``; the hold's samples, or None if a suspension cut in."""
    label = step["label"]
    link.publish_event({"event": "hold_start", "index": index, "label": label, "run_time_s": hold_start,
                        "settled": ok})
    while True:
        hold = link.samples(since_s=hold_start)
        if hold.t_s.size >= REFERENCE_SAMPLES and (hold.revolutions() >= step["hold_revolutions"]
                                                   or hold.t_s[-1] - hold_start > step["hold_timeout_s"]):
            return hold
        progress("holding", {"index": index, "label": label, "phase_rad": current_phase_rad(hold),
                             "fraction": hold.revolutions() / step["hold_revolutions"]})
        yield from bps.sleep(POLL_S)
        if link.interruptions != interruptions:
            return None


def _settle_speeds(index: int, step: dict[str, Any], link: RosLink, start: float, interruptions: int,
                   progress: Callable[[str, dict[str, Any]], None]) -> Generator[Any, Any, tuple | None]:
    """Wait until the pair's windowed mean speeds settle (or the settle timeout); (settled, run time), or None
    if a suspension cut in."""
    yield from _wait_for_samples(link, start - 1e-9, REFERENCE_SAMPLES)
    while True:
        samples = link.samples(since_s=start)
        if speeds_settled(samples, step["speed_window_s"], step["speed_tolerance"]):
            return True, float(samples.t_s[-1])
        if samples.t_s[-1] - start > step["settle_timeout_s"]:
            return False, float(samples.t_s[-1])
        progress("settling", {"index": index, "label": step["label"], "phase_rad": math.nan})
        yield from bps.sleep(POLL_S)
        if link.interruptions != interruptions:
            return None


def _free_speed(index: int, step: dict[str, Any], dev: PlanDevices, start: float, interruptions: int,
                progress: Callable[[str, dict[str, Any]], None]) -> Generator[Any, Any, tuple | None]:
    """Settle the speeds, hold; (values, settled, hold start) or None if a suspension cut in."""
    link = dev.link
    settled_at = yield from _settle_speeds(index, step, link, start, interruptions, progress)
    if settled_at is None:
        return None
    ok, hold_start = settled_at
    hold = yield from _hold(index, step, link, hold_start, ok, interruptions, progress)
    if hold is None:
        return None
    hold = hold.first_revolutions(step["hold_revolutions"], min_samples=REFERENCE_SAMPLES)
    return step_result(hold, hold.mean_speed_rad_s()).to_dict(), ok, hold_start


def _spin_down(index: int, step: dict[str, Any], dev: PlanDevices, start: float, interruptions: int,
               progress: Callable[[str, dict[str, Any]], None]) -> Generator[Any, Any, tuple | None]:
    """Settle the speeds, cut the drive (the shaker's quick stop), track the decay for ``decay_s``, fit it per
    spinner; (values, settled, cut time) or None if a suspension cut in before the cut."""
    link = dev.link
    label = step["label"]
    settled_at = yield from _settle_speeds(index, step, link, start, interruptions, progress)
    if settled_at is None:
        return None
    ok, _ = settled_at
    cut_s = link.now_s()
    before = link.samples(since_s=cut_s - step["speed_window_s"])
    link.publish_event({"event": "cut", "index": index, "label": label, "run_time_s": cut_s, "settled": ok})
    progress("cut", {"index": index, "label": label})
    yield from bps.mv(dev.shaker, DriveSetpoint(step["frequency_hz"], 0.0))
    speed_before = np.mean(np.abs(before.omega_rad_s), axis=0)
    while True:  # the decay starts when the pair sees the drive gone (the cut's messages take their time)
        decay = link.samples(since_s=cut_s + 1e-9)
        dropped = decay.t_s[np.all(np.abs(decay.omega_rad_s) < DECAY_FROM_FRACTION * speed_before, axis=1)]
        tracked_s = decay.t_s[-1] - dropped[0] if dropped.size else 0.0
        if tracked_s >= step["decay_s"] or (decay.t_s.size and decay.t_s[-1] - cut_s > step["settle_timeout_s"]):
            break
        progress("decay", {"index": index, "label": label, "fraction": tracked_s / step["decay_s"]})
        yield from bps.sleep(POLL_S)
    if dropped.size:
        decay = decay.since(cut_s).first_until(dropped[0] + step["decay_s"])
    values = step_result(before, before.mean_speed_rad_s()).to_dict()
    values["t_end_s"] = float(decay.t_s[-1]) if decay.t_s.size else values["t_end_s"]
    for k in range(2):
        window = decay_window(decay.t_s, decay.omega_rad_s[:, k], float(speed_before[k]))
        fit = fit_decay(decay.t_s[window], decay.omega_rad_s[window, k])
        values |= {f"tau_nu_{k + 1}_s": fit.tau_nu_s, f"tau_nu_{k + 1}_err_s": fit.tau_nu_err_s,
                   f"omega0_{k + 1}_rad_s": float(speed_before[k]), f"decay_samples_{k + 1}": fit.samples}
    return values, ok, cut_s


STEP_RECORD = "spinner_lab.plan_step"
"""Name prefix of a step's MCAP metadata record (``<prefix>.<index>.<label>``)."""


def step_metadata(values: dict[str, Any]) -> dict[str, Any]:
    """The MCAP metadata record of a finished step (the recorder writes it): its settings and result as strings;
    ``t_start_s``/``t_end_s`` (run time, the messages' stamps) bound the step in the recording."""
    return {"name": f"{STEP_RECORD}.{values['index']:03d}.{values['label']}",
            "data": {k: repr(v) if isinstance(v, float) else str(v) for k, v in values.items()}}


def _phase(index: int, step: dict[str, Any], dev: PlanDevices, start: float, interruptions: int,
           progress: Callable[[str, dict[str, Any]], None]) -> Generator[Any, Any, tuple | None]:
    """Settle the phase, hold; (values, settled, hold start) or None if a suspension cut in."""
    outcome = yield from _settle_and_hold(index, step, dev.link, start, interruptions, progress)
    if outcome is None:
        return None
    reference, ok, hold_start, hold = outcome
    result = step_result(hold.first_revolutions(step["hold_revolutions"], min_samples=REFERENCE_SAMPLES), reference)
    return result.to_dict(), ok, hold_start


def _place(step: dict[str, Any], dev: PlanDevices) -> Generator[Any, Any, None]:
    """Put the step's pair at its spacing: the simulated rig moves its spinners (and sets their free speeds), on
    the rig the operator is asked to move the magnets (or change the pair); nothing when both stay."""
    where = ([tuple(float(x) for x in p) for p in step["positions_mm"]], [float(w) for w in step["free_speeds_rad_s"]])
    if where == dev.positions_mm:
        return
    if dev.sim_reset is not None:
        dev.link.set_sim(*where)
    elif dev.operator is not None:
        asks = []
        if where[0] != dev.positions_mm[0]:
            centres = ", ".join(f"({x:g}, {y:g})" for x, y in where[0])
            asks.append(f"move the magnets to d = {step['d_mm']:g} mm (centres {centres} mm)")
        if where[1] != dev.positions_mm[1]:
            asks.append(f"put in a pair with free speeds {where[1][0]:g}, {where[1][1]:g} rad/s")
        yield from bps.mv(dev.operator, "; ".join(asks))
    dev.positions_mm = where


def one_step(index: int, step: dict[str, Any], dev: PlanDevices,
             progress: Callable[[str, dict[str, Any]], None]) -> Generator[Any, Any, None]:
    """The plan of one step (see the module's docstring).

    A suspension during the step makes bluesky redo the step's moves (drive, reset) from its
    checkpoint when it resumes; settling and holding then start again from there.
    """
    link = dev.link
    label = step["label"]
    yield from bps.checkpoint()
    link.publish_event({"event": "step_start", "index": index, "label": label, "run_time_s": link.now_s()})
    progress("start", {"index": index, "label": label})
    if step["operator_prompt"] and dev.operator is not None:
        yield from bps.mv(dev.operator, step["operator_prompt"])
    yield from _place(step, dev)
    interruptions = link.interruptions
    reset = step["reset_phase"] and dev.sim_reset is not None  # the rig's pair carries on from where it is
    if step["from_rest"] and not reset:
        yield from _come_to_rest(index, step, dev, progress)
    yield from bps.mv(dev.shaker, DriveSetpoint(step["frequency_hz"], step["gamma_g"], step["ramp_time_s"]))
    # from now on the pair feels the new drive: samples before (still arriving, on a loaded machine) do not count
    if reset:
        before = link.current_s() or -math.inf
        yield from bps.mv(dev.sim_reset, step["initial_phase_rad"])
        start = (yield from _wait_for_samples(link, before, 1)).t_s[0]
    else:
        start = link.current_s()
    progress("settling", {"index": index, "label": label})
    measure = {"phase": _phase, "free_speed": _free_speed, "spin_down": _spin_down}[step["measure"]]
    while (outcome := (yield from measure(index, step, dev, start, interruptions, progress))) is None:
        interruptions = link.interruptions  # resumed: the moves since the checkpoint were redone
        start = link.current_s()
        link.publish_event({"event": "step_restart", "index": index, "label": label, "run_time_s": start})
    result, ok, hold_start = outcome
    values = {"index": index, "label": label, "measure": step["measure"], "frequency_hz": step["frequency_hz"],
              "gamma_g": step["gamma_g"], "displacement_mm": step["displacement_mm"], "d_mm": step["d_mm"],
              "d_over_lambda": step["d_over_lambda"], "delta_omega_rad_s": step["delta_omega_rad_s"],
              "initial_phase_rad": step["initial_phase_rad"] if reset else math.nan,
              "settled": ok, "settle_s": hold_start - start, **result}
    dev.readout.put(values)
    yield from bps.trigger_and_read([dev.readout])
    link.publish_event({"event": "step_end", **values, "mcap_metadata": step_metadata(values)})
    progress("done", values)


def plan(cfg: PlanConfig, dev: PlanDevices, done_labels: set[str],
         progress: Callable[[str, dict[str, Any]], None]) -> Generator[Any, Any, None]:
    """The whole plan as one bluesky run; steps in ``done_labels`` (a resumed plan) are skipped."""
    md = {"plan_name": cfg.name, "mode": cfg.run.mode, "steps": [s["label"] for s in cfg.steps],
          "skipped": sorted(done_labels)}

    @bpp.run_decorator(md=md)
    def inner():
        for i, step in enumerate(cfg.steps):
            if step["label"] not in done_labels:
                yield from one_step(i, step, dev, progress)

    link = dev.link
    if dev.positions_mm is None:
        spinners = cfg.run.description["spinners"]
        dev.positions_mm = ([tuple(float(x) for x in s["position_mm"]) for s in spinners],
                            [float(s["free_speed_rad_s"]) for s in spinners])
    link.publish_event({"event": "plan_start", "name": cfg.name, "run_time_s": link.now_s()})
    yield from inner()
    link.publish_event({"event": "plan_end", "name": cfg.name, "run_time_s": link.now_s()})
