"""PNG plots of a pair analysis in the style of the paper's Fig. 2 and Fig. 6 (matplotlib, Agg).

Time in seconds, angles in radians, speeds in rad/s. Raw series are drawn faintly,
one-revolution trailing means opaquely, as in the paper. Only :mod:`.outputs` imports
this module: the maths never needs matplotlib.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from spinner_common.phase import ANTI_PHASE_RAD, fold_phase, trailing_mean

from .network import NetworkResult
from .pair import PairResult, PairSeries, TrackingError

_FAINT = 0.3
DPI = 90


def _mode_lines(ax: plt.Axes) -> None:
    for y, name in ((0.0, "in-phase"), (ANTI_PHASE_RAD, "anti-phase")):
        ax.axhline(y, color="0.5", lw=0.8, ls="--")
        ax.text(0.01, y, name, transform=ax.get_yaxis_transform(), va="bottom", fontsize=7, color="0.4")


def plot_phase_difference(path: Path, series: list[PairSeries], results: list[PairResult]) -> Path:
    """Fig. 2 style: phi (raw, smoothed) vs time, and the folded smoothed phi with the mean phase.

    One record: raw phi faint and its one-revolution trailing mean. Several records
    (Fig. 2d): every smoothed record coloured by its initial phase difference.
    """
    fig, (ax_phi, ax_fold) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    several = len(series) > 1
    cmap = plt.get_cmap("viridis")
    for s, r in zip(series, results, strict=True):
        colour = cmap(float(fold_phase(s.phi_rad[0])) / ANTI_PHASE_RAD) if several else "C0"
        if not several:
            ax_phi.plot(s.t_s, s.phi_rad, color=colour, alpha=_FAINT, lw=0.8, label="phi raw")
        ax_phi.plot(s.t_s, r.phi_smooth_rad, color=colour, lw=1.4,
                    label=None if several else f"trailing mean, {r.window_samples} samples")
        ax_fold.plot(s.t_s, fold_phase(r.phi_smooth_rad), color=colour, lw=1.2)
        if math.isfinite(r.mean_phase_rad):
            ax_fold.plot(s.t_s[-1], r.mean_phase_rad, "o", color=colour, ms=4)
    ax_phi.set_ylabel("phi = theta_2 - theta_1 (rad)")
    if several:
        sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0.0, ANTI_PHASE_RAD))
        fig.colorbar(sm, ax=[ax_phi, ax_fold], label="initial phi, folded (rad)")
        ax_phi.set_title(f"{len(series)} records: " + ", ".join(
            f"{m} {sum(r.mode == m for r in results)}" for m in sorted({r.mode for r in results})))
    else:
        ax_phi.legend(fontsize=8, loc="best")
        r = results[0]
        ax_phi.set_title(f"{r.label}: {r.mode}, mean phase {r.mean_phase_rad:.3f} rad, "
                         f"drift {r.drift_rate_rad_s:+.4f} rad/s")
    _mode_lines(ax_fold)
    ax_fold.set_ylim(-0.05, ANTI_PHASE_RAD + 0.1)
    ax_fold.set_ylabel("smoothed phi mod 2pi/3, folded (rad)")
    ax_fold.set_xlabel("t (s)")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_speeds_and_phase(path: Path, series: list[PairSeries], results: list[PairResult]) -> Path:
    """Fig. 6 style, for the first record with per-spinner speeds: speeds and phi vs time."""
    s, r = next((s, r) for s, r in zip(series, results, strict=True)
                if s.omega_rad_s is not None and s.omega_rad_s.shape[1] == 2)
    fig, (ax_w, ax_phi) = plt.subplots(2, 1, figsize=(7.0, 6.0), sharex=True)
    fig.subplots_adjust(left=0.12, right=0.97, top=0.94, bottom=0.09, hspace=0.12)
    for k in (0, 1):
        w = s.omega_rad_s[:, k]
        name = f"spinner {s.spinner_ids[k]}" + (f" ({s.designs[k]})" if s.designs[k] else "")
        ax_w.plot(s.t_s, w, color=f"C{k}", alpha=_FAINT, lw=0.8)
        ax_w.plot(s.t_s, trailing_mean(w, r.window_samples), color=f"C{k}", lw=1.4,
                  label=f"{name}, mean {np.mean(w):.3f} rad/s")
    if s.free_speed_rad_s:
        ax_w.axhline(s.free_speed_rad_s, color="0.4", ls="--", lw=0.8, label="free speed")
    ax_w.set_ylabel("omega (rad/s)")
    ax_w.legend(fontsize=8, loc="best")
    ax_w.set_title(f"{r.label}: {r.mode}, drift {r.drift_rate_rad_s:+.4f} rad/s")
    ax_phi.plot(s.t_s, s.phi_rad, color="C2", alpha=_FAINT, lw=0.8, label="phi raw")
    ax_phi.plot(s.t_s, r.phi_smooth_rad, color="C2", lw=1.4, label="one-revolution trailing mean")
    ax_phi.set_ylabel("phi (rad)")
    ax_phi.set_xlabel("t (s)")
    ax_phi.legend(fontsize=8, loc="best")
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_tracking_error(path: Path, tracking: TrackingError) -> Path:
    """Tracker-minus-truth angle error per spinner vs time."""
    fig, ax = plt.subplots(figsize=(7.0, 3.0))
    fig.subplots_adjust(left=0.12, right=0.97, top=0.95, bottom=0.17)
    for k in (0, 1):
        ax.plot(tracking.t_s, tracking.error_rad[:, k], lw=0.8,
                label=f"spinner {k + 1}, rms {tracking.rms_rad[k]:.2e} rad")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("tracked - true theta (rad)")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def plot_shadow_error(path: Path, t_s: np.ndarray, lead_s: np.ndarray, error_rad: np.ndarray,
                      lead_max_s: float) -> Path:
    """The live shadow's measured minus predicted phi over the run, coloured by how far ahead it was predicted."""
    fig, ax = plt.subplots(figsize=(7.0, 3.0))
    fig.subplots_adjust(left=0.12, right=0.97, top=0.95, bottom=0.17)
    near = lead_s <= lead_max_s + 1e-6
    ax.plot(t_s[~near], error_rad[~near], ".", ms=2, color="0.6", label=f"predicted > {lead_max_s:.0f} s ahead")
    ax.plot(t_s[near], error_rad[near], ".", ms=2, label=f"predicted <= {lead_max_s:.0f} s ahead")
    ax.set_xlabel("t from the first prediction (s)")
    ax.set_ylabel("measured - predicted phi (rad)")
    ax.legend(fontsize=8)
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


BOND_COLOURS = {"in-phase": "tab:blue", "anti-phase": "tab:red", "intermediate": "tab:green", "drift": "0.6",
                "amplitude-death": "k"}


def plot_bond_map(path: Path, network: NetworkResult) -> Path:
    """The frustration picture: spinners at their centres (mm), nearest-neighbour bonds coloured by the pair's mode.

    The title carries the mean order parameter R.
    """
    pos = network.positions_mm or {}
    fig, ax = plt.subplots(figsize=(6.0, 5.5))
    for b in network.bonds:
        (x1, y1), (x2, y2) = pos[b.spinner_ids[0]], pos[b.spinner_ids[1]]
        ax.plot([x1, x2], [y1, y2], color=BOND_COLOURS.get(b.mode, "m"), lw=3.0, solid_capstyle="round")
    xy = np.array([pos[i] for i in network.spinner_ids])
    ax.scatter(xy[:, 0], xy[:, 1], s=220, color="w", edgecolors="k", zorder=3)
    for i, (x, y) in zip(network.spinner_ids, xy, strict=True):
        ax.text(x, y, str(i), ha="center", va="center", fontsize=8, zorder=4)
    for mode in dict.fromkeys(b.mode for b in network.bonds):
        ax.plot([], [], color=BOND_COLOURS.get(mode, "m"), lw=3.0, label=mode)
    if network.bonds:
        ax.legend(fontsize=8, loc="upper right")
    r = network.order_parameter_mean
    ax.set_title(f"nearest-neighbour pair modes; order parameter R = {r:.3f}" if math.isfinite(r)
                 else "nearest-neighbour pair modes", fontsize=10)
    ax.set_aspect("equal")
    ax.margins(0.15)
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("y (mm)")
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path
