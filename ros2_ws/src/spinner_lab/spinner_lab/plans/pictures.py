"""Summary pictures of a finished plan, into its directory (matplotlib, Agg), from results.csv and the recordings.

- ``phase_vs_d.png`` (Fig. 3c), when the plan's phase steps span two spacings or more: each step's
  mean phase +/- its standard deviation against d / lambda, the model's curve (``spinner-lab sweep``)
  overlaid when the plan asks for it (``pictures: {model_curve: true}``);
- ``lock_drift_vs_delta_omega.png`` (Fig. 6g), when they span two free-speed differences or more:
  the mean phase of the locked steps and the drift rate of the drifting ones against delta Omega;
- ``bistability_fan.png`` (Fig. 2d), when two phase steps or more share one drive and spacing: each
  step's one-revolution mean phase against time from its start (read back from the recording).
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from spinner_common.phase import fold_phase

from spinner_lab.plans.step_analysis import PairSamples, one_revolution_mean

ROUND = 6
"""Decimals two steps' settings must share to count as the same."""


def _f(row: Mapping[str, Any], key: str) -> float:
    value = row.get(key)
    return float(value) if value not in (None, "") else math.nan


def _axes():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=110)
    return plt, fig, ax


def phase_vs_d(path: Path, rows: Sequence[Mapping[str, Any]], model: Sequence[tuple[float, float]] = ()) -> Path:
    """Fig. 3c: mean phase +/- std against d / lambda (drift steps left out); ``model``: (d/lambda, phase) points."""
    plt, fig, ax = _axes()
    x = np.array([_f(r, "d_over_lambda") for r in rows])
    y = np.array([_f(r, "mean_phase_rad") for r in rows])
    e = np.array([_f(r, "std_phase_rad") for r in rows])
    ax.errorbar(x, y, yerr=e, fmt="o", capsize=3, label="plan steps (mean $\\pm$ std)")
    if len(model):
        mx, my = np.array(model, dtype=float).T
        ax.plot(mx, my, ".", color="0.4", label="model (spinner-lab sweep)")
    ax.set(xlabel="$d/\\lambda$", ylabel="mean phase $\\bar\\phi$ (rad)", ylim=(-0.05, math.pi / 3 + 0.05))
    for level in (0.0, math.pi / 6, math.pi / 3):
        ax.axhline(level, color="0.85", lw=0.8, zorder=0)
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def lock_drift(path: Path, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Fig. 6g: locked steps' mean phase and drifting steps' drift rate against delta Omega."""
    plt, fig, ax = _axes()
    dw = np.array([_f(r, "delta_omega_rad_s") for r in rows])
    drift = np.array([r.get("mode") == "drift" for r in rows])
    ax.plot(dw[~drift], [_f(r, "mean_phase_rad") for r, d in zip(rows, drift, strict=True) if not d], "o",
            label="locked: mean phase (rad)")
    ax.plot(dw[drift], [_f(r, "drift_rate_rad_s") for r, d in zip(rows, drift, strict=True) if d], "x",
            color="C3", label="drift: rate (rad/s)")
    ax.set(xlabel="$\\Delta\\Omega = \\Omega_2 - \\Omega_1$ (rad/s)", ylabel="mean phase / drift rate")
    ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def step_samples(bag_dirs: Sequence[Path]) -> dict[str, PairSamples]:
    """Each finished step's recording: label -> every /spinners/state of the attempt that finished it (marked
    ``step_end`` on /plan/events; attempts' clocks may overlap, so each step reads only its own), mcap reader."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out: dict[str, PairSamples] = {}
    for bag in bag_dirs:
        rows, labels = [], []
        for mcap_file in sorted(Path(bag).glob("*.mcap")):
            with open(mcap_file, "rb") as fh:
                reader = make_reader(fh, decoder_factories=[DecoderFactory()])
                for _s, channel, _m, msg in reader.iter_decoded_messages(topics=["/spinners/state", "/plan/events"]):
                    if channel.topic == "/plan/events":
                        mark = json.loads(msg.data)
                        labels += [mark["label"]] if mark.get("event") == "step_end" else []
                    elif len(msg.spinners) >= 2:
                        a, b = msg.spinners[0], msg.spinners[1]
                        rows.append((msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9, a.theta_rad, b.theta_rad,
                                     a.omega_rad_s, b.omega_rad_s))
        arr = np.array(sorted(rows), dtype=float).reshape(-1, 5)
        samples = PairSamples(arr[:, 0], arr[:, 1:3], arr[:, 3:5])
        out.update({label: samples for label in labels})
    return out


def fan(path: Path, rows: Sequence[Mapping[str, Any]], samples: Mapping[str, PairSamples]) -> Path:
    """Fig. 2d: each step's one-revolution mean phase (folded) from its settling start to its hold's end."""
    plt, fig, ax = _axes()
    for r in rows:
        if r["label"] not in samples:
            continue
        t0, t1 = _f(r, "t_start_s") - _f(r, "settle_s"), _f(r, "t_end_s")
        s = samples[r["label"]]
        keep = (s.t_s >= t0) & (s.t_s <= t1) & np.all(np.isfinite(s.theta_rad), axis=1)
        part = PairSamples(s.t_s[keep], s.theta_rad[keep], s.omega_rad_s[keep])
        if part.t_s.size >= 4:
            ax.plot(part.t_s - t0, fold_phase(one_revolution_mean(part)), lw=1.0)
    ax.set(xlabel="time from the step's start (s)", ylabel="one-revolution mean phase (rad, folded)")
    for level in (0.0, math.pi / 6, math.pi / 3):
        ax.axhline(level, color="0.85", lw=0.8, zorder=0)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def _key(row: Mapping[str, Any], *names: str) -> tuple[float, ...]:
    return tuple(round(_f(row, n), ROUND) for n in names)


def write_pictures(plan_dir: Path, rows: Sequence[Mapping[str, Any]], bag_dirs: Sequence[Path],
                   model: Sequence[tuple[float, float]] = ()) -> list[Path]:
    """The plan's summary pictures that its phase steps call for (see the module's docstring); their paths."""
    phase = [r for r in rows if r.get("measure", "phase") == "phase"]
    out = []
    if len({_key(r, "d_over_lambda") for r in phase}) >= 2:
        out.append(phase_vs_d(plan_dir / "phase_vs_d.png", phase, model))
    if len({_key(r, "delta_omega_rad_s") for r in phase}) >= 2:
        out.append(lock_drift(plan_dir / "lock_drift_vs_delta_omega.png", phase))
    groups = Counter(_key(r, "frequency_hz", "gamma_g", "d_mm") for r in phase)
    if groups and max(groups.values()) >= 2:
        common = groups.most_common(1)[0][0]
        trials = [r for r in phase if _key(r, "frequency_hz", "gamma_g", "d_mm") == common]
        out.append(fan(plan_dir / "bistability_fan.png", trials, step_samples(bag_dirs)))
    return out
