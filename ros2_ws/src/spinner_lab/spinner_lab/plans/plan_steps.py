"""The bluesky plans of a plan file: one run, one checkpointed step after another, one event per step.

A step: (ask the operator,) set the drive and wait for HOLDING, (simulation: reset the pair
to its initial phase,) wait until settled, hold N revolutions, then read its result into the
primary stream. Every step's start, hold and end are published on ``plan/events``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any

import bluesky.plan_stubs as bps
import bluesky.preprocessors as bpp
from spinner_common.phase import DEATH_FRACTION

from spinner_lab.plans.devices import DriveSetpoint, OperatorPrompt, Pair, Shaker, SimReset, StepResultReadout
from spinner_lab.plans.plan_file import PlanConfig
from spinner_lab.plans.ros_link import RosLink
from spinner_lab.plans.step_analysis import PairSamples, current_phase_rad, settled, step_result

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
    hold_start = float(samples.t_s[-1])
    link.publish_event({"event": "hold_start", "index": index, "label": label, "run_time_s": hold_start,
                        "settled": ok})
    while True:
        hold = link.samples(since_s=hold_start)
        if hold.t_s.size >= REFERENCE_SAMPLES and (hold.revolutions() >= step["hold_revolutions"]
                                                   or hold.t_s[-1] - hold_start > step["hold_timeout_s"]):
            return reference, ok, hold_start, hold
        progress("holding", {"index": index, "label": label, "phase_rad": current_phase_rad(hold),
                             "fraction": hold.revolutions() / step["hold_revolutions"]})
        yield from bps.sleep(POLL_S)
        if link.interruptions != interruptions:
            return None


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
    interruptions = link.interruptions
    if step["from_rest"] and not (step["reset_phase"] and dev.sim_reset is not None):
        yield from _come_to_rest(index, step, dev, progress)
    yield from bps.mv(dev.shaker, DriveSetpoint(step["frequency_hz"], step["gamma_g"], step["ramp_time_s"]))
    if step["reset_phase"] and dev.sim_reset is not None:
        before = link.now_s() or -math.inf
        yield from bps.mv(dev.sim_reset, step["initial_phase_rad"])
        start = (yield from _wait_for_samples(link, before, 1)).t_s[0]
    else:
        start = link.now_s()
    progress("settling", {"index": index, "label": label})
    while (outcome := (yield from _settle_and_hold(index, step, link, start, interruptions, progress))) is None:
        interruptions = link.interruptions  # resumed: the moves since the checkpoint were redone
        start = link.now_s()
        link.publish_event({"event": "step_restart", "index": index, "label": label, "run_time_s": start})
    reference, ok, hold_start, hold = outcome
    result = step_result(hold.first_revolutions(step["hold_revolutions"], min_samples=REFERENCE_SAMPLES), reference)
    values = {"index": index, "label": label, "frequency_hz": step["frequency_hz"], "gamma_g": step["gamma_g"],
              "displacement_mm": step["displacement_mm"],
              "initial_phase_rad": step["initial_phase_rad"] if step["reset_phase"] else math.nan,
              "settled": ok, "settle_s": hold_start - start, **result.to_dict()}
    dev.readout.put(values)
    yield from bps.trigger_and_read([dev.readout])
    link.publish_event({"event": "step_end", **values})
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
    link.publish_event({"event": "plan_start", "name": cfg.name, "run_time_s": link.now_s()})
    yield from inner()
    link.publish_event({"event": "plan_end", "name": cfg.name, "run_time_s": link.now_s()})
