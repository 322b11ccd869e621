"""Every pair of an N-spinner record, and the three-fold Kuramoto order parameter, ROS-free.

A record of N spinners holds N (N - 1) / 2 pairs i < j; each is selected, stitched and
analysed by the pair analysis itself (:func:`.states.pair_from_states`, :func:`.pair.analyze_pair`:
phi = theta_j - theta_i, its one-revolution trailing mean, mode and mean phase). The order
parameter of the three-fold spinners is

    R(t) = | (1/N) sum_j exp(3 i theta_j(t)) |,

1 when every angle agrees modulo 2 pi/3 (all pairs in-phase), 0 for angles spread evenly over
the period; it needs no unwrapping (exp(3 i theta) is blind to the 2 pi/3 branch). Its mean is
taken over the frames that hold every spinner, none LOST, all finite (the whole record: a run
records its hold). The live monitor (:mod:`spinner_lab.live.sync_monitor`) calls the same
:func:`order_parameter` per frame. Units: s, rad, rad/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from spinner_common.status import SpinnerStatus

from .pair import TrackingError, _num, analyze_pair, tracking_error
from .states import StateSample, pair_from_states

NEIGHBOUR_TOLERANCE = 1.05
"""Pairs whose centres are at most this times the smallest centre distance apart are nearest neighbours (bonds)."""


def order_parameter(theta_rad: np.ndarray) -> np.ndarray:
    """R = |mean_j exp(3 i theta_j)| over the last axis (angles of N spinners, rad); (..., N) -> (...)."""
    theta = np.asarray(theta_rad, dtype=float)
    if theta.shape[-1] < 1:
        raise ValueError("the order parameter needs at least one spinner")
    return np.abs(np.mean(np.exp(3j * theta), axis=-1))


def frame_angles(sample: StateSample, ids: tuple[int, ...]) -> np.ndarray | None:
    """The angles (N,) of ``ids`` at one frame, or None if one is missing, LOST or not finite."""
    out = []
    for i in ids:
        s = sample.spinners.get(i)
        if s is None or s[2] == SpinnerStatus.LOST or not math.isfinite(s[0]):
            return None
        out.append(s[0])
    return np.array(out)


@dataclass(frozen=True)
class SpinnerPair:
    """One pair i < j of a record: phi = theta_j - theta_i, the pair analysis' mode and mean phase."""

    spinner_ids: tuple[int, int]
    mode: str
    mean_phase_rad: float
    drift_rate_rad_s: float
    distance_mm: float | None = None
    nearest_neighbour: bool | None = None

    def summary(self) -> dict[str, Any]:
        out = {"spinner_ids": list(self.spinner_ids), "mode": self.mode,
               "mean_phase_rad": _num(self.mean_phase_rad), "drift_rate_rad_s": _num(self.drift_rate_rad_s)}
        if self.distance_mm is not None:
            out.update(distance_mm=float(self.distance_mm), nearest_neighbour=bool(self.nearest_neighbour))
        return out


@dataclass(frozen=True)
class NetworkResult:
    """All pairs of a record and its order parameter.

    ``spinner_ids`` (N,) ascending; ``pairs`` one per i < j in (i, j) order (a pair with too few
    usable frames is left out, with a warning); ``t_s`` / ``order_parameter`` (T,) R(t) over the
    frames holding all spinners (t from the first of them); ``order_parameter_mean`` its mean
    (NaN with fewer than one such frame). With the centres known, ``positions_mm`` {id: (x, y)}
    and each pair's distance and whether it is a nearest-neighbour bond; with ground truth,
    ``tracking`` the tracker-vs-truth error of every spinner (columns in ``spinner_ids`` order).
    """

    spinner_ids: tuple[int, ...]
    pairs: tuple[SpinnerPair, ...]
    t_s: np.ndarray
    order_parameter: np.ndarray
    order_parameter_mean: float
    positions_mm: dict[int, tuple[float, float]] | None = None
    tracking: TrackingError | None = None

    @property
    def bonds(self) -> tuple[SpinnerPair, ...]:
        """The nearest-neighbour pairs (none when the centres are unknown)."""
        return tuple(p for p in self.pairs if p.nearest_neighbour)

    def summary(self) -> dict[str, Any]:
        """The ``summary.yaml`` keys ``spinner_pairs`` and ``order_parameter`` (then ``bond_modes``, the
        nearest-neighbour pairs per mode, and ``spinner_tracking_error``, when known)."""
        out: dict[str, Any] = {"spinner_pairs": [p.summary() for p in self.pairs],
                               "order_parameter": _num(self.order_parameter_mean)}
        if self.positions_mm is not None:
            modes = [b.mode for b in self.bonds]
            out["bond_modes"] = {m: modes.count(m) for m in dict.fromkeys(modes)}
        if self.tracking is not None:
            out["spinner_tracking_error"] = {"spinner_ids": list(self.spinner_ids), **self.tracking.summary()}
        return out


def _all_usable(states: list[StateSample], ids: tuple[int, ...]) -> dict[int, np.ndarray]:
    """{stamp: angles (N,)} of the frames holding every id usable (a repeated stamp: the last frame)."""
    rows = {}
    for s in states:
        theta = frame_angles(s, ids)
        if theta is not None:
            rows[s.stamp_ns] = theta
    return rows


def _with_positions(pairs: list[SpinnerPair], positions: dict[int, tuple[float, float]]) -> list[SpinnerPair]:
    dist = {p.spinner_ids: math.dist(positions[p.spinner_ids[0]], positions[p.spinner_ids[1]]) for p in pairs}
    if not dist:
        return pairs
    nearest = min(dist.values())
    return [SpinnerPair(p.spinner_ids, p.mode, p.mean_phase_rad, p.drift_rate_rad_s, dist[p.spinner_ids],
                        dist[p.spinner_ids] <= NEIGHBOUR_TOLERANCE * nearest) for p in pairs]


def analyze_network(states: list[StateSample], free_speed_rad_s: float | None, label: str,
                    warnings: list[str], truth: list[StateSample] | None = None,
                    positions_mm: dict[int, tuple[float, float]] | None = None) -> NetworkResult:
    """Every pair and the order parameter of ``states`` (all the ids they hold; at least two).

    ``truth``: ground-truth frames (the tracking error of every spinner at the stamps both hold);
    ``positions_mm``: the centres by id (pair distances and nearest-neighbour bonds; ignored,
    with a warning, unless it holds every id).
    """
    ids = tuple(sorted({i for s in states for i in s.spinners}))
    if len(ids) < 2:
        raise ValueError(f"{label}: the states hold {len(ids)} spinner id(s); pairs need two")
    pairs = []
    for a in range(len(ids)):
        for b in range(a + 1, len(ids)):
            scratch: list[str] = []
            try:
                series, _, _ = pair_from_states(states, free_speed_rad_s, label, scratch, (ids[a], ids[b]))
            except ValueError as exc:
                warnings.append(f"{label}: pair {ids[a]}-{ids[b]} not analysed: {exc}")
                continue
            r = analyze_pair(series)
            pairs.append(SpinnerPair((ids[a], ids[b]), r.mode, r.mean_phase_rad, r.drift_rate_rad_s))
    rows = _all_usable(states, ids)
    stamps = np.array(sorted(rows), dtype=np.int64)
    r_t = order_parameter(np.array([rows[k] for k in stamps]).reshape(-1, len(ids)))
    t_s = (stamps - stamps[0]) / 1e9 if stamps.size else np.zeros(0)
    mean = float(np.mean(r_t)) if r_t.size else math.nan
    tracking = None
    if truth:
        true = _all_usable(truth, ids)
        common = [k for k in stamps if int(k) in true]
        if common:
            tracking = tracking_error((np.array(common) - stamps[0]) / 1e9, np.array([rows[k] for k in common]),
                                      np.array([true[int(k)] for k in common]))
        else:
            warnings.append(f"{label}: no frame of every spinner shares its stamp with the ground truth")
    if positions_mm is not None and not set(ids) <= set(positions_mm):
        warnings.append(f"{label}: the run's spinners {sorted(positions_mm)} do not cover the ids {list(ids)}; "
                        "no bond map")
        positions_mm = None
    if positions_mm is not None:
        pairs = _with_positions(pairs, positions_mm)
    return NetworkResult(ids, tuple(pairs), t_s, r_t, mean, positions_mm, tracking)
