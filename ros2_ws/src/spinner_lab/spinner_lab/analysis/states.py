"""Per-frame spinner states (a session's ``SpinnerStateArray`` messages, a long table's rows) as a pair series.

A :class:`StateSample` is one instant: every spinner's angle, speed, status and
unwrap-reset flag. :func:`pair_from_states` picks two spinners, drops LOST samples,
continues angles across unwrap resets modulo the three-fold symmetry, and says in
warnings what it did. Units: ns stamps, s, rad, rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from spinner_common.phase import SYMMETRY_PERIOD_RAD
from spinner_common.status import SpinnerStatus

from .pair import PairSeries, TrackingError, tracking_error


@dataclass(frozen=True)
class StateSample:
    """One instant: stamp (ns) and per-id (theta_rad, omega_rad_s, status, unwrap_reset), designs per id."""

    stamp_ns: int
    spinners: dict[int, tuple[float, float, int, bool]]
    designs: dict[int, str]


def _pair_ids(samples: list[StateSample], pair: tuple[int, int] | None) -> tuple[int, int]:
    """The requested ids (checked), else the two ids present in the most samples (ascending)."""
    counts: dict[int, int] = {}
    for s in samples:
        for i in s.spinners:
            counts[i] = counts.get(i, 0) + 1
    if pair is not None:
        missing = [i for i in pair if i not in counts]
        if missing:
            raise ValueError(f"pair: spinner id(s) {missing} not in the states (ids found: {sorted(counts)})")
        return pair
    if len(counts) < 2:
        raise ValueError(f"the states hold {len(counts)} spinner id(s); a pair needs two")
    best = sorted(counts, key=lambda i: (-counts[i], i))[:2]
    return (min(best), max(best))


def _by_stamp(samples: list[StateSample], ids: tuple[int, int]) -> dict[int, StateSample]:
    """Samples holding both ids, keyed (and de-duplicated) by stamp."""
    return {s.stamp_ns: s for s in samples if ids[0] in s.spinners and ids[1] in s.spinners}


def _stitch_resets(theta: np.ndarray, omega: np.ndarray, t_s: np.ndarray, reset: np.ndarray) -> int:
    """Continue each spinner's angle across unwrap resets (in place); returns how many were stitched.

    A reset restarts theta on an unknown branch; the three-fold symmetry leaves it
    known modulo 2 pi/3, so the new branch is shifted by the multiple of 2 pi/3 that
    lands nearest the prediction theta[k-1] + omega[k-1] dt.
    """
    n = 0
    for k, j in zip(*np.nonzero(reset), strict=True):
        if k == 0:
            continue
        predicted = theta[k - 1, j] + omega[k - 1, j] * (t_s[k] - t_s[k - 1])
        shift = SYMMETRY_PERIOD_RAD * np.round((predicted - theta[k, j]) / SYMMETRY_PERIOD_RAD)
        theta[k:, j] += shift
        n += 1
    return n


def pair_from_states(states: list[StateSample], free_speed: float | None, label: str, warnings: list[str],
                     pair: tuple[int, int] | None = None) -> tuple[PairSeries, np.ndarray, tuple[int, int]]:
    """The pair series of the states (LOST samples dropped), its stamps (ns) and ids.

    ``pair``: the spinner ids (phi = theta_pair[1] - theta_pair[0]); default the two
    ids present most often, in ascending order. Warnings are appended to ``warnings``.
    """
    if not states:
        raise ValueError(f"{label}: no readable states")
    ids = _pair_ids(states, pair)
    if pair is None and len({i for s in states for i in s.spinners}) > 2:
        warnings.append(f"{label}: more than two spinners; analysing ids {ids[0]} and {ids[1]}")
    rows = _by_stamp(states, ids)
    if len(rows) < 4:
        raise ValueError(f"{label}: {len(rows)} sample(s) hold both spinners {ids}; a record needs at least 4")
    stamps = np.array(sorted(rows), dtype=np.int64)
    data = np.array([[rows[s].spinners[i][:3] for i in ids] for s in stamps], dtype=float)  # (T, 2, 3)
    reset = np.array([[rows[s].spinners[i][3] for i in ids] for s in stamps], dtype=bool).reshape(-1, 2)
    status = data[:, :, 2].astype(int)
    keep = np.all(status != SpinnerStatus.LOST, axis=1)
    if not np.all(keep):
        warnings.append(f"{label}: {int(np.sum(~keep))} sample(s) with a LOST spinner dropped")
    coasting = np.any(status == SpinnerStatus.COASTING, axis=1) & keep
    if np.any(coasting):
        warnings.append(f"{label}: {int(np.sum(coasting))} sample(s) with a COASTING spinner (predicted angles) kept")
    finite = np.all(np.isfinite(data[:, :, :2]), axis=(1, 2))
    if not np.all(finite[keep]):
        warnings.append(f"{label}: {int(np.sum(keep & ~finite))} sample(s) with non-finite theta/omega dropped")
    keep &= finite
    stamps, data, reset = stamps[keep], data[keep], reset[keep]
    if stamps.size < 4:
        raise ValueError(f"{label}: {stamps.size} usable sample(s) of spinners {ids}; a record needs at least 4")
    t_s = (stamps - stamps[0]) / 1e9
    theta = data[:, :, 0].copy()
    omega = data[:, :, 1].copy()
    if not np.any(omega):
        omega = np.gradient(theta, t_s, axis=0)
        warnings.append(f"{label}: omega_rad_s is zero throughout; speeds from the angles instead")
    if np.all(theta[0] == 0.0):
        warnings.append(f"{label}: both angles are 0 at the first frame (tracker theta_reference first_frame?): "
                        f"phi is then relative to the unknown initial phase difference")
    stitched = _stitch_resets(theta, omega, t_s, reset)
    if stitched:
        warnings.append(f"{label}: {stitched} unwrap reset(s) stitched modulo 2 pi/3")
    dt = np.diff(t_s)
    gaps = int(np.sum(dt > 1.5 * np.median(dt)))
    if gaps:
        warnings.append(f"{label}: {gaps} gap(s) longer than 1.5 frame intervals (dropped frames)")
    first = rows[int(stamps[0])]
    designs = (first.designs.get(ids[0], ""), first.designs.get(ids[1], ""))
    series = PairSeries(label, t_s, theta[:, 1] - theta[:, 0], theta_rad=theta, omega_rad_s=omega,
                        free_speed_rad_s=free_speed, spinner_ids=ids, designs=designs)
    return series, stamps, ids


def truth_error(tracked: PairSeries, stamps: np.ndarray, truth: list[StateSample], ids: tuple[int, int],
                label: str, warnings: list[str]) -> TrackingError | None:
    """Tracked minus true angles at the stamps both have (None, with a warning, when none match)."""
    rows = _by_stamp(truth, ids)
    idx = [k for k, s in enumerate(stamps) if int(s) in rows]
    if not idx:
        warnings.append(f"{label}: no stamps identical to {tracked.label}; no tracking error computed")
        return None
    true = np.array([[rows[int(stamps[k])].spinners[i][0] for i in ids] for k in idx])
    return tracking_error(tracked.t_s[idx], tracked.theta_rad[idx], true)
