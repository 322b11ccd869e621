"""``analysis/report.html``: one offline page per analysed session (ROS-free).

:func:`write_report` reads an analysis output directory (``summary.yaml`` and the PNG
plots written by the analysis) and the session's ``run.yaml`` (the directory's parent,
when there is one) and writes ``report.html`` beside the PNGs: the summary table, the
plots (referenced by file name, so the page works offline and moves with the folder)
and the run description. No script, no network resource.
"""

from __future__ import annotations

import math
from html import escape
from pathlib import Path
from typing import Any

import yaml

REPORT_NAME = "report.html"
PLOT_TITLES = {
    "phase_difference.png": "Phase difference and its one-revolution mean",
    "speeds_and_phase.png": "Angular speeds and phase difference",
    "tracking_error.png": "Tracker angle minus ground truth",
    "shadow_error.png": "Shadow simulation: measured minus predicted phase difference over the run",
    "bond_map.png": "Nearest-neighbour pair modes (bond map) and the order parameter",
}
_STYLE = """body{font-family:sans-serif;margin:2em auto;max-width:72em;color:#222}
table{border-collapse:collapse;margin:1em 0}th,td{border:1px solid #bbb;padding:.3em .6em;text-align:right}
th{background:#eee}td.text{text-align:left}img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
pre{background:#f6f6f6;padding:1em;overflow:auto}.warn{color:#a40}"""


def _fmt(value: Any, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return escape(str(value))


def _deg(value_rad: Any) -> str:
    """A value in radians shown in degrees to three significant figures ("n/a" if missing)."""
    if not isinstance(value_rad, int | float) or not math.isfinite(value_rad):
        return "n/a"
    return f"{math.degrees(value_rad):#.3g}"


def _summary_table(summary: dict) -> str:
    cols = [("record", "label"), ("mode", "mode"), ("mean phase (rad)", "mean_phase_rad"),
            ("drift rate (rad/s)", "drift_rate_rad_s"), ("mean speed (rad/s)", "mean_speed_rad_s"),
            ("window (samples)", "window_samples"), ("samples", "n_samples"), ("duration (s)", "duration_s")]
    head = "".join(f"<th>{escape(c)}</th>" for c, _ in cols)
    rows = []
    pairs = list(summary.get("pairs", []))
    if summary.get("ground_truth"):
        pairs.append({**summary["ground_truth"], "label": f"{summary['ground_truth'].get('label', '')} (ground truth)"})
    for p in pairs:
        cells = "".join(f"<td class=\"text\">{_fmt(p.get(k))}</td>" if k in ("label", "mode")
                        else f"<td>{_fmt(p.get(k))}</td>" for _, k in cols)
        rows.append(f"<tr>{cells}</tr>")
    return f"<table class=\"summary\"><tr>{head}</tr>{''.join(rows)}</table>"


def _extras(summary: dict) -> str:
    parts = []
    b = summary.get("bistable")
    if b:
        low, high = len(b.get("low_members", [])), len(b.get("high_members", []))
        parts.append(f"<p>Two groups of mean phases: {_fmt(b.get('low_mean_rad'))} rad ({low}) and "
                     f"{_fmt(b.get('high_mean_rad'))} rad ({high}): "
                     f"{'bistable' if b.get('bistable') else 'not bistable'}.</p>")
    t = summary.get("tracking_error")
    if t:
        parts.append("<p>Tracker vs ground truth: rms " + ", ".join(_deg(x) for x in t.get("rms_rad", []))
                     + " deg; max " + ", ".join(_deg(x) for x in t.get("max_abs_rad", []))
                     + " deg (each spinner's constant offset removed); phase difference bias "
                     + f"{_deg(t.get('phase_bias_rad'))} deg, rms {_deg(t.get('phase_rms_rad'))} deg (no offset "
                     + f"removed); branch slips {escape(str(t.get('branch_slips')))}; "
                     + f"{_fmt(t.get('paired_samples'))} paired samples.</p>")
    s = summary.get("shadow")
    if s:
        parts.append(f"<p>Shadow simulation: {_fmt(s.get('predictions'))} predictions {_fmt(s.get('horizon_s'), 0)} s "
                     f"ahead; measured minus predicted phi {_fmt(s.get('prediction_rms_rad'))} rad RMS up to "
                     f"{_fmt(s.get('lead_s'), 0)} s ahead ({_fmt(s.get('compared'))} frames); "
                     f"{_fmt(s.get('diverged_frames'))} frames flagged as diverged; last predicted mode "
                     f"{_fmt(s.get('final_mode'))}.</p>")
    if summary.get("order_parameter") is not None:
        bonds = ", ".join(f"{escape(str(m))} {n}" for m, n in (summary.get("bond_modes") or {}).items())
        parts.append(f"<p>{len(summary.get('spinner_pairs') or [])} spinner pairs; order parameter "
                     f"R = |mean exp(3i&theta;)| = {_fmt(summary['order_parameter'], 3)}"
                     + (f"; nearest-neighbour bonds: {bonds}" if bonds else "") + ".</p>")
    warnings = summary.get("warnings") or []
    if warnings:
        parts.append("<h2>Warnings</h2><ul>" + "".join(f"<li class=\"warn\">{escape(str(w))}</li>" for w in warnings)
                     + "</ul>")
    return "".join(parts)


def write_report(analysis_dir: str | Path, run_yaml: str | Path | None = None) -> Path:
    """Write ``analysis_dir/report.html``; ``run_yaml`` defaults to ``analysis_dir/../run.yaml`` if it exists.

    Raises ValueError when the directory holds no readable ``summary.yaml``.
    """
    out_dir = Path(analysis_dir)
    try:
        summary = yaml.safe_load((out_dir / "summary.yaml").read_text(encoding="utf-8")) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ValueError(f"{out_dir}: no readable summary.yaml ({exc})") from None
    run_path = Path(run_yaml) if run_yaml else out_dir.parent / "run.yaml"
    run_text = run_path.read_text(encoding="utf-8") if run_path.is_file() else ""
    plots = sorted(out_dir.glob("*.png"), key=lambda p: (list(PLOT_TITLES).index(p.name)
                                                         if p.name in PLOT_TITLES else len(PLOT_TITLES), p.name))
    figures = "".join(
        f"<figure><img src=\"{escape(p.name)}\" alt=\"{escape(PLOT_TITLES.get(p.name, p.stem))}\">"
        f"<figcaption>{escape(PLOT_TITLES.get(p.name, p.stem))}</figcaption></figure>" for p in plots)
    title = f"Session report: {summary.get('source', out_dir.parent.name)}"
    run_section = (f"<h2>Run description</h2><pre class=\"run\">{escape(run_text)}</pre>" if run_text
                   else "<p>No run description (run.yaml) beside this analysis.</p>")
    html = (f"<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>{escape(title)}</title>"
            f"<style>{_STYLE}</style></head><body><h1>{escape(title)}</h1>"
            f"<p>Kind: {_fmt(summary.get('kind'))}; outcome: <strong>{_fmt(summary.get('mode'))}</strong>.</p>"
            f"<h2>Summary</h2>{_summary_table(summary)}{_extras(summary)}<h2>Plots</h2>{figures or '<p>No plots.</p>'}"
            f"{run_section}</body></html>\n")
    path = out_dir / REPORT_NAME
    path.write_text(html, encoding="utf-8")
    return path
