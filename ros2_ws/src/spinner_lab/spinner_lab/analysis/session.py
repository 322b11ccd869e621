"""A recorded session as pair series, ROS-free: tracked states, ground truth, free speed.

Input: a session directory of ``spinner-lab run`` (``run.yaml``, ``bag/``), a bag
directory or a bare ``.mcap``. Topic ``spinners/state`` (SpinnerStateArray) is read
decoded by :meth:`spinner_lab.session.SessionReader.decoded_messages` (the definitions
stored in the file), and, when present, ``sim/ground_truth`` (for the tracker-vs-truth
error at identical header stamps). The spinners' free speed comes from the run
description in ``run.yaml``; a ``graph.yaml`` naming foreign publishers is a warning.
Damage gives what is readable, with warnings; unusable
input raises ValueError naming the file and the problem.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..isolation import GRAPH_RECORD
from ..run_config import spinners_of
from ..session import SessionReader, resolve_bag
from .network import NetworkResult, analyze_network
from .pair import PairSeries, TrackingError
from .states import StateSample, pair_from_states, truth_error

STATE_TOPIC = "spinners/state"
TRUTH_TOPIC = "sim/ground_truth"
STATE_TYPE = "spinner_interfaces/msg/SpinnerStateArray"


@dataclass
class SessionRecord:
    """A session's tracked pair, its ground-truth pair and tracking error (when recorded), and warnings."""

    tracked: PairSeries
    truth: PairSeries | None = None
    tracking: TrackingError | None = None
    warnings: list[str] = field(default_factory=list)
    network: NetworkResult | None = None


def run_free_speed(run_yaml: Path | None, warnings: list[str]) -> float | None:
    """Mean |free speed| (rad/s) of the spinners of the run description in ``run_yaml``; None if unknown.

    ``spinner-lab run`` writes the description under ``run:`` (beside the software
    version); a bare run description is read as well. The spinners are read by the
    run's own reader (:func:`spinner_lab.run_config.spinners_of`), so a spinner without a
    free speed has the default the run used. Unreadable: a warning, and None.
    """
    if run_yaml is None:
        return None
    try:
        doc = yaml.safe_load(run_yaml.read_text(encoding="utf-8"))
        spinners = spinners_of(doc if isinstance(doc, dict) and "run" in doc else {"run": doc or {}})
    except (OSError, yaml.YAMLError, ValueError, TypeError, AttributeError) as exc:
        warnings.append(f"{run_yaml}: no usable run description ({exc}); free speed unknown")
        return None
    return float(np.mean([abs(s["free_speed_rad_s"]) for s in spinners]))


def run_positions(run_yaml: Path | None) -> dict[int, tuple[float, float]] | None:
    """The spinners' centres (mm) by id (id k is the run's k-th spinner, as the simulator and tracker
    number them) from ``run_yaml``; None if unknown (:func:`run_free_speed` warns about that file)."""
    if run_yaml is None:
        return None
    try:
        doc = yaml.safe_load(run_yaml.read_text(encoding="utf-8"))
        spinners = spinners_of(doc if isinstance(doc, dict) and "run" in doc else {"run": doc or {}})
    except (OSError, yaml.YAMLError, ValueError, TypeError, AttributeError):
        return None
    return {k + 1: (float(s["position_mm"][0]), float(s["position_mm"][1])) for k, s in enumerate(spinners)}


def graph_warnings(run_yaml: Path | None, warnings: list[str]) -> None:
    """Warn when the run's graph record (``graph.yaml`` beside ``run.yaml``) names publishers from outside
    the run: their messages on the recorded topics may be in the recording (:mod:`spinner_lab.isolation`)."""
    if run_yaml is None or not (path := run_yaml.parent / GRAPH_RECORD).is_file():
        return
    try:
        foreign = (yaml.safe_load(path.read_text(encoding="utf-8")) or {}).get("foreign_publishers") or []
        found = [f"{f['topic']} from {f['node']} (seen at {f['first_seen_s']} s)" for f in foreign]
    except (OSError, yaml.YAMLError, AttributeError, KeyError, TypeError) as exc:
        warnings.append(f"{path}: unreadable graph record ({exc}); whether the graph was the run's own is unknown")
        return
    if found:
        warnings.append(f"{path}: nodes outside the run published on recorded topics: {'; '.join(found)}; "
                        f"their messages may be in the recording")


def _find_topic(topics: dict, suffix: str) -> str | None:
    names = [n for n, t in topics.items() if n.rstrip("/").endswith(suffix) and t.type == STATE_TYPE]
    return min(names, key=len) if names else None


def state_sample(msg: Any) -> StateSample:
    """A decoded SpinnerStateArray as a sample (header stamp, per-id state and design)."""
    stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
    return StateSample(
        stamp,
        {int(s.id): (float(s.theta_rad), float(s.omega_rad_s), int(s.status), bool(s.unwrap_reset))
         for s in msg.spinners},
        {int(s.id): str(s.design) for s in msg.spinners},
    )


def read_session_states(path: str | Path) -> tuple[list[StateSample], list[StateSample], Path | None, list[str]]:
    """Decoded ``spinners/state`` and ``sim/ground_truth`` samples, run.yaml path, warnings."""
    try:
        where = resolve_bag(path)
    except FileNotFoundError as exc:
        raise ValueError(str(exc)) from None
    bag, run_yaml = where.bag, where.run_yaml
    warnings: list[str] = []
    try:
        reader = SessionReader(bag, on_warning=warnings.append)
        topics = reader.topics()
    except (FileNotFoundError, OSError, ValueError) as exc:
        raise ValueError(f"{bag}: unreadable session: {exc}") from None
    state_topic = _find_topic(topics, STATE_TOPIC)
    if state_topic is None:
        found = ", ".join(f"{n} ({t.type})" for n, t in sorted(topics.items())) or "no topics"
        raise ValueError(f"{bag}: no {STATE_TOPIC} topic of type {STATE_TYPE} (found: {found})")
    truth_topic = _find_topic(topics, TRUTH_TOPIC)
    samples: dict[str, list[StateSample]] = {state_topic: [], **({truth_topic: []} if truth_topic else {})}
    messages = reader.decoded_messages(set(samples))  # ValueError: no usable definition stored
    try:
        for m in messages:
            samples[m.topic].append(state_sample(m.message))
    except (OSError, ValueError, EOFError) as exc:
        warnings.append(f"{bag}: reading stopped early: {exc}")
    return samples[state_topic], samples.get(truth_topic, []), run_yaml, warnings


def load_session(path: str | Path, pair: tuple[int, int] | None = None) -> SessionRecord:
    """A session's tracked pair (``pair`` ids, default the two seen most), its ground truth and tracking error,
    and every pair of its spinners with their order parameter (:mod:`.network`)."""
    states, truth, run_yaml, warnings = read_session_states(path)
    free = run_free_speed(run_yaml, warnings)
    graph_warnings(run_yaml, warnings)
    tracked, stamps, ids = pair_from_states(states, free, STATE_TOPIC, warnings, pair)
    network = analyze_network(states, free, STATE_TOPIC, warnings, truth, run_positions(run_yaml))
    record = SessionRecord(tracked, warnings=warnings, network=network)
    if truth:
        try:
            record.truth = pair_from_states(truth, free, TRUTH_TOPIC, warnings, ids)[0]
        except ValueError as exc:
            warnings.append(f"{TRUTH_TOPIC}: not analysed: {exc}")
        record.tracking = truth_error(tracked, stamps, truth, ids, TRUTH_TOPIC, warnings)
    return record
