"""The calibration plans' maths (Appendix B), ROS-free: spin-down decay fits and the free-speed law.

- spin-down: after the drive is cut, each spinner's speed decays as Omega(t) = Omega0 exp(-t/tau_nu)
  (linear drag, no drive, no waves); :func:`fit_decay` fits Omega0 and tau_nu (both free, as in
  the paper) to the decay's samples chosen by :func:`decay_window`;
- free speed: Omega_n(gamma) = Omega_n,ref (gamma / gamma_ref)^p, the law the simulated rig uses
  (``sim.free_speed_exponent``, ``sim.gamma_ref_g``); :func:`fit_free_speed_law` fits
  ln Omega = ln Omega_ref + p ln(gamma / gamma_ref) per spinner;
- :func:`calibration_of` pools a plan's results (rows of results.csv) into the rig's calibration:
  tau_nu over every trial and spinner (mean, standard deviation), the exponent over the spinners.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import curve_fit

DECAY_FROM_FRACTION = 0.8
"""A decay is fitted from the first sample below this fraction of the speed before the cut (the drive is
gone by then: the quick stop takes 0.02 s, the simulated rig hears of it within a message's delivery)."""

DECAY_TO_FRACTION = 0.05
"""... to the last sample above this fraction (slower, a tracker's speed is mostly noise)."""

MIN_DECAY_SAMPLES = 6
"""Fewest samples a decay fit takes (3 fps sees one or two: spin_down needs >= 30 fps)."""


@dataclass(frozen=True)
class DecayFit:
    """One spinner's spin-down: Omega0 (rad/s, at the window's first sample), tau_nu (s) and its standard
    error (s, from the fit's covariance), the samples fitted."""

    omega0_rad_s: float
    tau_nu_s: float
    tau_nu_err_s: float
    samples: int


NO_FIT = DecayFit(math.nan, math.nan, math.nan, 0)


def decay_window(t_s: np.ndarray, omega_rad_s: np.ndarray, speed_before_rad_s: float) -> np.ndarray:
    """Indices of the samples of a decay (after the cut) to fit: from the first below
    :data:`DECAY_FROM_FRACTION` of the speed before the cut to the last above :data:`DECAY_TO_FRACTION`."""
    speed = np.abs(np.asarray(omega_rad_s, dtype=float))
    below = np.nonzero(speed < DECAY_FROM_FRACTION * abs(speed_before_rad_s))[0]
    if below.size == 0:
        return np.zeros(0, dtype=int)
    keep = np.arange(below[0], speed.size)
    return keep[speed[keep] > DECAY_TO_FRACTION * abs(speed_before_rad_s)]


def fit_decay(t_s: np.ndarray, omega_rad_s: np.ndarray) -> DecayFit:
    """Least-squares fit of Omega(t) = Omega0 exp(-(t - t_0)/tau_nu) to a decay's samples (|speed|).

    NO_FIT with fewer than :data:`MIN_DECAY_SAMPLES` samples or a fit that fails.
    """
    t = np.asarray(t_s, dtype=float)
    w = np.abs(np.asarray(omega_rad_s, dtype=float))
    ok = np.isfinite(t) & np.isfinite(w) & (w > 0)
    t, w = t[ok], w[ok]
    if t.size < MIN_DECAY_SAMPLES or t[-1] <= t[0]:
        return NO_FIT
    t = t - t[0]
    slope, intercept = np.polyfit(t, np.log(w), 1)  # the log-linear fit starts the least-squares one
    if not slope < 0:
        return NO_FIT
    try:
        (omega0, tau), cov = curve_fit(lambda x, a, b: a * np.exp(-x / b), t, w, p0=(math.exp(intercept), -1 / slope))
    except (RuntimeError, ValueError):
        return NO_FIT
    err = float(np.sqrt(cov[1, 1])) if np.isfinite(cov[1, 1]) else math.nan
    return DecayFit(float(omega0), float(tau), err, int(t.size))


@dataclass(frozen=True)
class FreeSpeedLaw:
    """One spinner's free-speed law Omega(gamma) = omega_ref (gamma / gamma_ref)^exponent, with standard errors."""

    gamma_ref_g: float
    omega_ref_rad_s: float
    exponent: float
    exponent_err: float
    points: int


def fit_free_speed_law(gamma_g: Iterable[float], omega_rad_s: Iterable[float], gamma_ref_g: float) -> FreeSpeedLaw:
    """Fit ln|Omega| = ln Omega_ref + p ln(gamma / gamma_ref) (least squares); ValueError with fewer than two
    distinct accelerations."""
    g = np.asarray(list(gamma_g), dtype=float)
    w = np.abs(np.asarray(list(omega_rad_s), dtype=float))
    ok = np.isfinite(g) & np.isfinite(w) & (g > 0) & (w > 0)
    g, w = g[ok], w[ok]
    if np.unique(g).size < 2:
        raise ValueError(f"a free-speed law needs speeds at two accelerations or more, got {np.unique(g).tolist()}")
    x, y = np.log(g / gamma_ref_g), np.log(w)
    (p, c), cov = np.polyfit(x, y, 1, cov=True) if g.size > 2 else (np.polyfit(x, y, 1), np.full((2, 2), np.nan))
    return FreeSpeedLaw(float(gamma_ref_g), float(math.exp(c)), float(p), float(math.sqrt(cov[0, 0])), int(g.size))


def _floats(rows: list[Mapping[str, Any]], key: str) -> np.ndarray:
    return np.array([float(r[key]) if r.get(key) not in (None, "") else math.nan for r in rows], dtype=float)


def calibration_of(rows: Iterable[Mapping[str, Any]], gamma_ref_g: float) -> dict[str, Any]:
    """The rig's calibration from a plan's results (rows of results.csv, values as read from it).

    ``spin_down`` (when the plan has spin_down steps): tau_nu_s (mean over every trial and spinner),
    tau_nu_std_s (their standard deviation), trials, per spinner the trials' tau_nu and Omega0;
    ``free_speed`` (with free_speed steps): per spinner the fitted law, and the exponent (the
    spinners' mean) with its standard error. ``sim``: the keys the simulated rig takes from it.
    """
    rows = list(rows)
    out: dict[str, Any] = {}
    sim: dict[str, float] = {}
    decays = [r for r in rows if r.get("measure") == "spin_down"]
    if decays:
        taus = np.column_stack([_floats(decays, "tau_nu_1_s"), _floats(decays, "tau_nu_2_s")])
        good = taus[np.isfinite(taus)]
        if good.size == 0:
            raise ValueError("no spin-down trial gave a decay fit")
        out["spin_down"] = {
            "tau_nu_s": float(np.mean(good)),
            "tau_nu_std_s": float(np.std(good, ddof=1)) if good.size > 1 else math.nan,
            "trials": len(decays), "fits": int(good.size),
            "spinners": [{"tau_nu_s": taus[:, k].tolist(), "omega0_rad_s": _floats(decays, f"omega0_{k + 1}_rad_s")
                          .tolist(), "gamma_g": _floats(decays, "gamma_g").tolist()} for k in range(2)]}
        sim["tau_nu_s"] = out["spin_down"]["tau_nu_s"]
    speeds = [r for r in rows if r.get("measure") == "free_speed"]
    if speeds:
        gammas = _floats(speeds, "gamma_g")
        laws = [fit_free_speed_law(gammas, _floats(speeds, f"mean_speed_{k + 1}_rad_s"), gamma_ref_g) for k in range(2)]
        exponents = np.array([law.exponent for law in laws])
        errs = np.array([law.exponent_err for law in laws])
        out["free_speed"] = {
            "gamma_ref_g": float(gamma_ref_g), "exponent": float(np.mean(exponents)),
            "exponent_err": float(np.sqrt(np.sum(errs**2)) / len(errs)) if np.all(np.isfinite(errs)) else math.nan,
            "spinners": [{"omega_ref_rad_s": law.omega_ref_rad_s, "exponent": law.exponent,
                          "exponent_err": law.exponent_err, "points": law.points} for law in laws],
            "gamma_g": gammas.tolist(),
            "speeds_rad_s": [_floats(speeds, f"mean_speed_{k + 1}_rad_s").tolist() for k in range(2)]}
        sim.update(free_speed_exponent=out["free_speed"]["exponent"], gamma_ref_g=float(gamma_ref_g))
    if sim:
        out["sim"] = sim
    return out


def write_rig_calibration(rig_file: Path, sim: Mapping[str, float]) -> None:
    """Set the ``sim`` keys of rig description ``rig_file`` (e.g. tau_nu_s) to the measured values, keeping the
    file's other keys, order and comments (ruamel's round trip)."""
    from ruamel.yaml import YAML

    yaml = YAML()
    path = Path(rig_file)
    doc = yaml.load(path.read_text())
    if doc.get("sim") is None:
        doc["sim"] = {}
    for key, value in sim.items():
        doc["sim"][key] = round(float(value), 6)
    with open(path, "w") as fh:
        yaml.dump(doc, fh)


def write_plan_calibration(results_csv: Path, gamma_ref_g: float, out_yaml: Path,
                           rig_file: Path | None = None) -> dict[str, Any] | None:
    """Pool a finished plan's calibration steps (:func:`calibration_of`) into ``out_yaml`` and, when the plan's
    run names a rig description, into that rig's ``sim`` section; None (nothing written) without such steps."""
    import csv

    import yaml

    with open(results_csv, newline="") as fh:
        calibration = calibration_of(csv.DictReader(fh), gamma_ref_g)
    if not calibration:
        return None
    record = {**calibration, "rig_file": str(rig_file) if rig_file else None}
    Path(out_yaml).write_text(yaml.safe_dump(record, sort_keys=False))
    if rig_file is not None:
        write_rig_calibration(rig_file, calibration["sim"])
    return calibration
