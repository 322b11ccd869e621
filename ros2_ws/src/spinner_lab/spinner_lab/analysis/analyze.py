"""Analysing whatever the project records or writes, into an output directory, ROS-free.

:func:`analyze_session` is what ``spinner-lab run`` and ``spinner-lab analyze`` call.
It reads a pair of angle series (:mod:`.session`, :mod:`.tables`,
:mod:`.authors_data`), analyses it (:mod:`.pair`: phi = theta_2 - theta_1, its
one-revolution trailing mean, the mean phase modulo the three-fold symmetry, the
classification) and writes ``phase.csv``, PNG plots and ``summary.yaml``
(:mod:`.outputs`). Inputs:

- a session directory of ``spinner-lab run``, a bag directory or a bare ``.mcap``;
- a ``spinner-lab simulate`` trajectory CSV;
- a long table: the ``spinner-lab track`` CSV, or the renderer's ``ground_truth.csv``;
- an authors' CSV (first row ``0..N-1``) or their DataCollection directory.

Damaged input gives what is readable, with warnings (logged and in summary.yaml);
unusable input raises ValueError with a message naming the file and the problem.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from .authors_data import SWEEPS, is_authors_csv, is_authors_data_dir, load_authors_csv, load_authors_data, read_sweep
from .network import analyze_network
from .outputs import add_recorded_shadow, write_outputs
from .pair import AnalysisResult, PairResult, PairSeries, analyze_pair
from .session import load_session
from .tables import is_long_table, load_long_table, load_trajectory_csv, read_header, read_long_table, trajectory_states


def _analyze(series: list[PairSeries], windows: list[int | None]) -> list[PairResult]:
    return [analyze_pair(s, w) for s, w in zip(series, windows, strict=True)]


def analyze_recording(path: Path, out_dir: Path, plots: bool = True,
                      pair: tuple[int, int] | None = None) -> AnalysisResult:
    """Analyse a session (directory, bag directory or .mcap) into ``out_dir``."""
    record = load_session(path, pair)
    result = write_outputs(out_dir, str(path), "session", [record.tracked], [analyze_pair(record.tracked)],
                           truth=analyze_pair(record.truth) if record.truth is not None else None,
                           tracking=record.tracking, warnings=record.warnings, plots=plots, network=record.network)
    add_recorded_shadow(out_dir, path, plots)  # summary.yaml's shadow, when the run had one
    return result


def analyze_table(path: Path, out_dir: Path, plots: bool = True, pair: tuple[int, int] | None = None) -> AnalysisResult:
    """Analyse a trajectory CSV or a long table (track CSV, ground truth) into ``out_dir``."""
    if is_long_table(read_header(path)):
        series, kind = load_long_table(path, pair), "long-table-csv"
        states = read_long_table(path)
    else:
        try:
            series, kind = load_trajectory_csv(path, pair or (1, 2)), "trajectory-csv"
        except ValueError as exc:
            raise ValueError(f"{exc}; expected a spinner-lab simulate CSV, a spinner-lab track CSV "
                             f"or an authors' data CSV") from None
        states = trajectory_states(path)
    warnings: list[str] = []
    network = analyze_network(states, series.free_speed_rad_s, path.stem, warnings)
    return write_outputs(out_dir, str(path), kind, [series], [analyze_pair(series)], plots=plots, warnings=warnings,
                         network=network)


def analyze_authors_csv(path: str | Path, out_dir: str | Path, plots: bool = True) -> AnalysisResult:
    """Analyse one authors' phase file (each row a trial, with its companions) into ``out_dir``."""
    data = load_authors_csv(path)
    return write_outputs(Path(out_dir), str(path), "authors-csv", data.series, _analyze(data.series, data.windows),
                         plots=plots)


def analyze_authors_data(data_dir: str | Path, out_dir: str | Path, plots: bool = True) -> dict[str, AnalysisResult]:
    """Every time-series data set of the DataCollection, each into ``out_dir/<name>``.

    Names: ``bistability``, ``phaselock``, ``phasedrift``, ``amplitude_death`` (those
    whose files exist); ``out_dir/summary.yaml`` lists each data set's outcome and the
    regime of every point of the distance and frequency sweeps (:func:`.authors_data.read_sweep`).
    """
    data_dir, out_dir = Path(data_dir), Path(out_dir)
    out = {name: write_outputs(out_dir / name, str(data.source), "authors-data", data.series,
                               _analyze(data.series, data.windows), plots=plots)
           for name, data in load_authors_data(data_dir).items()}
    summary = {name: {"mode": r.mode, "records": len(r.pairs),
                      "modes": sorted({p.mode for p in r.pairs}),
                      "drift_rate_rad_s": [p.drift_rate_rad_s for p in r.pairs] if name == "phasedrift" else None,
                      "bistable_means_rad": None if r.bistable is None
                      else [r.bistable.low_mean_rad, r.bistable.high_mean_rad]}
               for name, r in out.items()}
    summary = {k: {kk: vv for kk, vv in v.items() if vv is not None} for k, v in summary.items()}
    doc = {"source": str(data_dir), "data_sets": summary}
    for name, rel in SWEEPS.items():
        if (data_dir / rel).exists():
            variable, points = read_sweep(data_dir / rel)
            doc[name] = {"variable": variable,
                         "points": [{"value": p.value, "regime": p.regime, "mean_phases_rad": list(p.mean_phases_rad)}
                                    for p in points]}
    (out_dir / "summary.yaml").write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def analyze_session(path: str | Path, out_dir: str | Path, *, plots: bool = True,
                    pair: tuple[int, int] | None = None) -> AnalysisResult:
    """Analyse a recording, a table or the authors' data; write results into ``out_dir``.

    Writes ``phase.csv``, ``phase_difference.png`` (Fig. 2 style), ``speeds_and_phase.png``
    (Fig. 6 style, when per-spinner speeds exist), ``tracking_error.{csv,png}`` (with
    ground truth) and ``summary.yaml``; ``plots=False`` skips the PNGs; ``pair`` picks
    two spinner ids of a session or table (default: spinners 1 and 2 of a trajectory,
    the two ids seen most often elsewhere). For the authors' DataCollection directory
    the result of its first data set is returned; see :func:`analyze_authors_data` for
    all of them. Raises ValueError on unusable input; warnings are logged (logger
    ``spinner_lab.analysis``) and kept in the result and summary.yaml.
    """
    path, out_dir = Path(path), Path(out_dir)
    if not path.exists():
        raise ValueError(f"{path}: no such file or directory")
    if path.is_file() and path.suffix.lower() == ".csv":
        if is_authors_csv(path):
            return analyze_authors_csv(path, out_dir, plots=plots)
        return analyze_table(path, out_dir, plots=plots, pair=pair)
    if not (path / "bag").is_dir() and is_authors_data_dir(path):
        return next(iter(analyze_authors_data(path, out_dir, plots=plots).values()))
    return analyze_recording(path, out_dir, plots=plots, pair=pair)
