"""The files and lines of an analysis: ``phase.csv``, ``tracking_error.csv``, the plots, ``summary.yaml``.

File names and CSV columns are depended on (``spinner-lab run`` writes them into every
session's ``analysis/``); the plots themselves are drawn by :mod:`.plots`.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np
import yaml
from spinner_common.phase import fold_phase

from .network import NetworkResult
from .pair import AnalysisResult, PairResult, PairSeries, TrackingError, bistable_split
from .plots import plot_bond_map, plot_phase_difference, plot_shadow_error, plot_speeds_and_phase, plot_tracking_error
from .shadow import recorded_shadow

LOG = logging.getLogger("spinner_lab.analysis")
PHASE_CSV_COLUMNS = (
    "trial", "t_s", "theta_1_rad", "theta_2_rad", "omega_1_rad_s", "omega_2_rad_s",
    "phi_rad", "phi_smooth_rad", "phi_smooth_folded_rad",
)
TRACKING_CSV_COLUMNS = ("t_s", "error_1_rad", "error_2_rad")
SHADOW_CSV_COLUMNS = ("t_s", "lead_s", "error_rad")


def write_phase_csv(path: Path, series: list[PairSeries], results: list[PairResult]) -> None:
    """Long-format CSV (columns PHASE_CSV_COLUMNS, NaN where unknown), full precision."""
    blocks = []
    for k, (s, r) in enumerate(zip(series, results, strict=True)):
        n = s.t_s.size
        theta = s.theta_rad if s.theta_rad is not None else np.full((n, 2), np.nan)
        omega = s.omega_rad_s if s.omega_rad_s is not None and s.omega_rad_s.shape[1] == 2 else np.full((n, 2), np.nan)
        blocks.append(np.column_stack([
            np.full(n, k), s.t_s, theta, omega, s.phi_rad, r.phi_smooth_rad, fold_phase(r.phi_smooth_rad),
        ]))
    table = np.vstack(blocks)
    fmt = ["%d"] + ["%.17g"] * (len(PHASE_CSV_COLUMNS) - 1)
    np.savetxt(path, table, delimiter=",", header=",".join(PHASE_CSV_COLUMNS), comments="", fmt=fmt)


def write_outputs(
    out_dir: Path,
    source: str,
    kind: str,
    series: list[PairSeries],
    results: list[PairResult],
    *,
    truth: PairResult | None = None,
    tracking: TrackingError | None = None,
    warnings: list[str] | None = None,
    plots: bool = True,
    network: NetworkResult | None = None,
) -> AnalysisResult:
    """Write phase.csv, the plots (unless ``plots`` is False) and summary.yaml into ``out_dir``.

    Returns the result; its warnings are also logged.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    files = [out_dir / "phase.csv"]
    write_phase_csv(files[0], series, results)
    if plots:
        files.append(plot_phase_difference(out_dir / "phase_difference.png", series, results))
    if plots and any(s.omega_rad_s is not None and s.omega_rad_s.shape[1] == 2 for s in series):
        files.append(plot_speeds_and_phase(out_dir / "speeds_and_phase.png", series, results))
    if tracking is not None:
        err_path = out_dir / "tracking_error.csv"
        np.savetxt(err_path, np.column_stack([tracking.t_s, tracking.error_rad]), delimiter=",",
                   header=",".join(TRACKING_CSV_COLUMNS), comments="", fmt="%.17g")
        files.append(err_path)
        if plots:
            files.append(plot_tracking_error(out_dir / "tracking_error.png", tracking))
    if plots and network is not None and network.positions_mm is not None and len(network.spinner_ids) > 2:
        files.append(plot_bond_map(out_dir / "bond_map.png", network))
    all_warnings = list(warnings or [])
    for s in series:
        all_warnings.extend(w for w in s.warnings if w not in all_warnings)
    result = AnalysisResult(
        source=source, kind=kind, pairs=tuple(results), bistable=bistable_split(results),
        truth=truth, tracking=tracking, files=(*files, out_dir / "summary.yaml"), warnings=tuple(all_warnings),
        network=network,
    )
    (out_dir / "summary.yaml").write_text(yaml.safe_dump(result.summary(), sort_keys=False))
    for w in all_warnings:
        LOG.warning("%s", w)
    return result


def format_result(result: AnalysisResult) -> list[str]:
    """Human-readable lines: one per record, then the split when there are several."""
    lines = []
    for p in result.pairs:
        phase = "n/a" if not math.isfinite(p.mean_phase_rad) else f"{p.mean_phase_rad:.4f} rad"
        lines.append(f"{p.label}: {p.mode}, mean phase {phase}, drift {p.drift_rate_rad_s:+.4f} rad/s, "
                     f"window {p.window_samples} samples, {p.n_samples} samples")
    if result.bistable is not None:
        b = result.bistable
        lines.append(f"groups: {b.low_mean_rad:.4f} rad ({len(b.low_members)}) and {b.high_mean_rad:.4f} rad "
                     f"({len(b.high_members)}): {'bistable' if b.bistable else 'not bistable'}")
    if result.tracking is not None:
        t = result.tracking
        lines.append(f"tracker vs truth: rms {t.rms_rad[0]:.3g}, {t.rms_rad[1]:.3g} rad; "
                     f"max {t.max_abs_rad[0]:.3g}, {t.max_abs_rad[1]:.3g} rad; slips {t.branch_slips}; "
                     f"phase bias {t.phase_bias_rad:+.3g} rad, rms {t.phase_rms_rad:.3g} rad")
    return lines


def add_recorded_shadow(out_dir: Path, session: Path, plots: bool = True) -> dict | None:
    """When the session recorded the live shadow: ``shadow_error.csv`` (SHADOW_CSV_COLUMNS: measured minus
    predicted phi per frame and lead, s from the first prediction), ``shadow_error.png`` and ``shadow`` in
    ``summary.yaml``; returns that section (None: no shadow recorded)."""
    recorded = recorded_shadow(session)
    if recorded is None:
        return None
    np.savetxt(out_dir / "shadow_error.csv", np.column_stack([recorded.t_s, recorded.lead_s, recorded.error_rad]),
               delimiter=",", header=",".join(SHADOW_CSV_COLUMNS), comments="", fmt="%.17g")
    section = recorded.summary()
    if plots:
        plot_shadow_error(out_dir / "shadow_error.png", recorded.t_s, recorded.lead_s, recorded.error_rad,
                          section["lead_s"])
    path = out_dir / "summary.yaml"
    summary = yaml.safe_load(path.read_text()) or {}
    summary["shadow"] = section
    summary["files"] = [*summary.get("files", []), "shadow_error.csv", *(["shadow_error.png"] if plots else [])]
    path.write_text(yaml.safe_dump(summary, sort_keys=False))
    return section
