"""``spinner-lab`` verbs of the model: simulate, force-profile, sweep, torque-map, wavefield.

Parameters start from the paper's reference values (``params.SimParams``), then a
YAML file (``--config``: the model's own layout, or a ``spinner-lab run`` description,
whose spinners, drive and duration are used), then ``--set key=value`` overrides (dotted
keys, e.g. ``drive.frequency_hz=70`` or ``spinners.1.theta0_rad=0.9``), then the
dedicated options of each verb. Bad input raises ``CliError`` with one clear line.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np
from spinner_common.verbs import CliError, Verb

from . import params as P
from .run_section import is_run_description, model_config


def _floats(text: str, name: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise CliError(f"{name} must be a comma-separated list of numbers, got {text!r}") from None
    if not values:
        raise CliError(f"{name} is empty")
    if not all(math.isfinite(v) for v in values):
        raise CliError(f"{name} must hold finite numbers, got {text!r}")
    return values
def _place_pair(args: argparse.Namespace, spinners: list[dict]) -> None:
    """Apply ``--d-mm`` (a pair placed symmetrically on x, mm) and ``--theta0`` (rad, one per spinner)."""
    n = len(spinners)
    if args.d_mm is not None:
        if n != 2:
            raise CliError(f"--d-mm places a pair, but the configuration has {n} spinners")
        if not (math.isfinite(args.d_mm) and args.d_mm > 0.0):
            raise CliError(f"--d-mm must be > 0, got {args.d_mm!r}")
        spinners[0]["position_mm"] = [-args.d_mm / 2.0, 0.0]
        spinners[1]["position_mm"] = [args.d_mm / 2.0, 0.0]
    if args.theta0 is not None:
        theta0 = _floats(args.theta0, "--theta0")
        if len(theta0) != n:
            raise CliError(f"--theta0 needs {n} values (one per spinner), got {len(theta0)}")
        for spinner, value in zip(spinners, theta0, strict=True):
            spinner["theta0_rad"] = value




def _add_config_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="model YAML (layout of spinner_sim.params.from_dict) or a "
                        "spinner-lab run description (its spinners, drive and duration_s)")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override one parameter by dotted key, e.g. drive.frequency_hz=70 (repeatable)")


def _config_dict(args: argparse.Namespace) -> dict[str, Any]:
    """Validated parameters from the defaults, --config, then --set, as a full nested dict."""
    raw: dict[str, Any] = {}
    if args.config is not None:
        if not args.config.is_file():
            raise CliError(f"--config {args.config}: no such file")
        try:
            raw = P.read_yaml_dict(args.config)
        except (OSError, ValueError) as exc:
            raise CliError(str(exc)) from None
        if is_run_description(raw):
            try:
                raw = model_config(raw)
            except ValueError as exc:
                raise CliError(f"--config {args.config} (a run description): {exc}") from None
    try:
        return P.from_dict(P.apply_overrides(raw, args.overrides)).to_dict()
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _params(data: dict[str, Any]) -> P.SimParams:
    try:
        return P.from_dict(data)
    except ValueError as exc:
        raise CliError(str(exc)) from None


def _per_spinner(values: list[float], n: int, name: str) -> list[float]:
    if len(values) == 1:
        return values * n
    if len(values) != n:
        raise CliError(f"{name} needs 1 or {n} values (one per spinner), got {len(values)}")
    return values


def _add_torque_options(parser: argparse.ArgumentParser, default: str) -> None:
    parser.add_argument("--method-torques", choices=P.TORQUE_METHODS, default=default,
                        help="wave torques: direct point-pair sums (the reference) or map (periodic Fourier map "
                             f"of each fixed pair, built once; default {default})")
    parser.add_argument("--map-rel-tol", type=float, default=P.DEFAULT_MAP_REL_TOL,
                        help="error target of the torque map, relative to max|tau| (resolution chosen to meet it)")


def _range(lo: float | None, hi: float | None, n: int | None, default: float, name: str,
           n_name: str) -> list[float] | None:
    """The values of an optional --NAME-min/--NAME-max/--N_NAME axis (None: the base value only)."""
    if lo is None and hi is None and n is None:
        return None
    lo = default if lo is None else lo
    hi = lo if hi is None else hi
    n = (1 if lo == hi else 2) if n is None else n
    if n < 1:
        raise CliError(f"--{n_name} must be >= 1, got {n}")
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
        raise CliError(f"need finite --{name}-min <= --{name}-max, got {lo} and {hi}")
    return [float(v) for v in np.linspace(lo, hi, n)]


class SimulateVerb(Verb):
    """``spinner-lab simulate``: integrate the model and write the trajectory CSV."""

    help = "integrate the spinner model; CSV columns t_s, theta_k_rad..., omega_k_rad_s..."

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        _add_config_options(parser)
        parser.add_argument("--out", type=Path, required=True, help="trajectory CSV to write")
        parser.add_argument("--f-hz", "--frequency-hz", dest="f_hz", type=float, help="drive frequency, Hz")
        parser.add_argument("--gamma-g", type=float, help="peak bath acceleration, units of g")
        parser.add_argument("--d-mm", type=float, help="centre spacing of a pair on the x axis, mm")
        parser.add_argument("--theta0", help="initial angles, comma list, rad (one per spinner)")
        parser.add_argument("--omega0", help="initial speeds, rad/s (one value or one per spinner)")
        parser.add_argument("--free-speed", help="free speeds Omega_n, rad/s (one value or one per spinner)")
        parser.add_argument("--t-end-s", type=float, help="simulated span, s")
        parser.add_argument("--rtol", type=float, help="relative tolerance of solve_ivp")
        parser.add_argument("--atol", type=float, help="absolute tolerance of solve_ivp")
        parser.add_argument("--method", choices=P.METHODS, help="Dormand-Prince integrator")
        parser.add_argument("--sample-hz", type=float, help="sample the dense solution at this rate, Hz")
        parser.add_argument("--plot", type=Path, help="optional PNG of phi(t) and its trailing mean (pairs)")
        parser.add_argument("--phase-out", type=Path, help="optional CSV t_s, phi_rad, phi_smooth_rad (pairs)")
        _add_torque_options(parser, "direct")

    def main(self, args: argparse.Namespace) -> int:
        from .dynamics import SpinnerModel

        data = _config_dict(args)
        drive = data.setdefault("drive", {})
        integ = data.setdefault("integrator", {})
        for opt, section, key in (
            ("f_hz", drive, "frequency_hz"), ("gamma_g", drive, "gamma_g"), ("t_end_s", integ, "t_end_s"),
            ("rtol", integ, "rtol"), ("atol", integ, "atol"), ("method", integ, "method"),
            ("sample_hz", integ, "sample_hz"),
        ):
            if getattr(args, opt) is not None:
                section[key] = getattr(args, opt)
        spinners = data["spinners"]
        n = len(spinners)
        _place_pair(args, spinners)
        for opt, key in (("free_speed", "free_speed_rad_s"), ("omega0", "omega0_rad_s")):
            text = getattr(args, opt)
            if text is not None:
                values = _per_spinner(_floats(text, "--" + opt.replace("_", "-")), n, "--" + opt.replace("_", "-"))
                for s, v in zip(spinners, values, strict=True):
                    s[key] = v
        params = _params(data)
        try:
            result = SpinnerModel(params, torques=args.method_torques, map_rel_tol=args.map_rel_tol).simulate()
        except ValueError as exc:
            raise CliError(str(exc)) from None
        if not result.success:
            raise CliError(f"integration failed: {result.message}")
        write_trajectory_csv(result, args.out)
        if args.plot is not None or args.phase_out is not None:
            if n < 2 or params.integrator.sample_hz is None:
                raise CliError("--plot and --phase-out need two or more spinners and --sample-hz (uniform samples)")
            from .analysis import phase_series, plot_phase_series, write_phase_series_csv

            series = phase_series(result)
            if args.phase_out is not None:
                write_phase_series_csv(series, args.phase_out)
            if args.plot is not None:
                plot_phase_series(series, args.plot)
        print(f"wrote {args.out}: {len(result.t_s)} samples of {n} spinners, {result.nfev} evaluations, "
              f"{result.wall_s:.3f} s")
        return 0


def write_trajectory_csv(result: Any, path: Path) -> None:
    """Columns t_s, theta_1_rad..theta_N_rad, omega_1_rad_s..omega_N_rad_s at full double precision."""
    n = result.theta_rad.shape[1]
    header = ",".join(
        ["t_s"] + [f"theta_{k}_rad" for k in range(1, n + 1)] + [f"omega_{k}_rad_s" for k in range(1, n + 1)]
    )
    table = np.column_stack([result.t_s, result.theta_rad, result.omega_rad_s])
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.17g")


class ForceProfileVerb(Verb):
    """``spinner-lab force-profile``: the pair force between two point sources versus r."""

    help = "pair force F(r) between two point sources of the reference spinner; CSV r_mm, force_N"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        _add_config_options(parser)
        parser.add_argument("--f-hz", "--frequency-hz", dest="f_hz", type=float, required=True,
                            help="drive frequency, Hz")
        parser.add_argument("--gamma-g", type=float, required=True, help="peak bath acceleration, units of g")
        parser.add_argument("--r-mm", help="distances, comma list, mm")
        parser.add_argument("--r-min-mm", type=float, help="first distance of an evenly spaced range, mm")
        parser.add_argument("--r-max-mm", type=float, help="last distance of the range, mm")
        parser.add_argument("--n", type=int, help="number of distances in the range")
        parser.add_argument("--out", type=Path, required=True, help="CSV to write (columns r_mm, force_N)")

    def main(self, args: argparse.Namespace) -> int:
        from .analysis import force_profile_n, wavelength_mm

        ranged = (args.r_min_mm, args.r_max_mm, args.n)
        if args.r_mm is not None:
            if any(v is not None for v in ranged):
                raise CliError("give either --r-mm or --r-min-mm/--r-max-mm/--n, not both")
            r = np.array(_floats(args.r_mm, "--r-mm"))
        elif all(v is not None for v in ranged):
            if args.n < 1:
                raise CliError(f"--n must be >= 1, got {args.n}")
            if not args.r_max_mm >= args.r_min_mm:
                raise CliError(f"--r-max-mm ({args.r_max_mm}) must be >= --r-min-mm ({args.r_min_mm})")
            r = np.linspace(args.r_min_mm, args.r_max_mm, args.n)
        else:
            raise CliError("give --r-mm r1,r2,... or all of --r-min-mm, --r-max-mm and --n")
        if not np.all(np.isfinite(r) & (r > 0.0)):
            raise CliError("distances must be finite and > 0 mm")
        data = _config_dict(args)
        data.setdefault("drive", {}).update(frequency_hz=args.f_hz, gamma_g=args.gamma_g)
        params = _params(data)
        force_n = force_profile_n(params, r)
        with open(args.out, "w") as fh:
            fh.write("r_mm,force_N\n")
            for ri, fi in zip(r, force_n, strict=True):
                fh.write(f"{float(ri)!r},{float(fi)!r}\n")
        print(f"wrote {args.out}: {len(r)} distances, lambda = {wavelength_mm(params):.6g} mm")
        return 0


class SweepVerb(Verb):
    """``spinner-lab sweep``: the Fig. 5b mean-phase or Fig. 6h locking-band atlas, over d/lambda and f, gamma."""

    help = ("parameter atlases of the model (Fig. 5b mean phase, Fig. 6h locking band) over d/lambda, phi(0) or "
            "Delta Omega, f and gamma, in parallel (local cores or a Dask cluster)")

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        _add_config_options(parser)
        parser.add_argument("--kind", choices=("mean-phase", "locking-band"), required=True)
        parser.add_argument("--method", choices=("full", "phase-model"), default="full",
                            help="full: integrate the model for every point; phase-model: the states of the "
                                 "averaged phase equation (spinner-lab phase-model), same columns")
        parser.add_argument("--d-over-lambda-min", type=float, default=5.0)
        parser.add_argument("--d-over-lambda-max", type=float, default=10.0)
        parser.add_argument("--n-d", type=int, default=40, help="number of d/lambda values")
        parser.add_argument("--n-initial", type=int, default=8, help="initial phases in [0, pi/3] (mean-phase)")
        parser.add_argument("--delta-omega-min", type=float, default=-0.03, help="rad/s (locking-band)")
        parser.add_argument("--delta-omega-max", type=float, default=0.03, help="rad/s (locking-band)")
        parser.add_argument("--n-delta-omega", type=int, default=13, help="(locking-band)")
        parser.add_argument("--revolutions", type=float, help="simulated revolutions (default 6, locking-band 20)")
        parser.add_argument("--workers", type=int, help="local processes (default: all cores)")
        parser.add_argument("--scheduler", help="Dask scheduler address; run on that cluster instead")
        parser.add_argument("--out", type=Path, required=True, help="CSV to write")
        parser.add_argument("--plot", type=Path, help="PNG to write")
        parser.add_argument("--frequency-hz-min", type=float, help="first drive frequency, Hz (default: the config's)")
        parser.add_argument("--frequency-hz-max", type=float, help="last drive frequency, Hz")
        parser.add_argument("--n-frequency", type=int, help="number of drive frequencies (default 1, or 2 with a max)")
        parser.add_argument("--gamma-g-min", type=float, help="first peak acceleration, g (default: the config's)")
        parser.add_argument("--gamma-g-max", type=float, help="last peak acceleration, g")
        parser.add_argument("--n-gamma", type=int, help="number of accelerations (default 1, or 2 with a max)")
        _add_torque_options(parser, "map")

    def main(self, args: argparse.Namespace) -> int:
        from . import atlas as A

        base = _params(_config_dict(args))
        for name in ("n_d", "n_initial", "n_delta_omega"):
            if getattr(args, name) < 1:
                raise CliError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
        if args.workers is not None and args.workers < 1:
            raise CliError(f"--workers must be >= 1, got {args.workers}")
        if not 0.0 < args.d_over_lambda_min <= args.d_over_lambda_max:
            raise CliError("need 0 < --d-over-lambda-min <= --d-over-lambda-max")
        if args.revolutions is not None and not args.revolutions > 0.0:
            raise CliError(f"--revolutions must be > 0, got {args.revolutions}")
        dl = np.linspace(args.d_over_lambda_min, args.d_over_lambda_max, args.n_d)
        drives = {
            "frequency_hz": _range(args.frequency_hz_min, args.frequency_hz_max, args.n_frequency,
                                   base.drive.frequency_hz, "frequency-hz", "n-frequency"),
            "gamma_g": _range(args.gamma_g_min, args.gamma_g_max, args.n_gamma, base.drive.gamma_g, "gamma-g",
                              "n-gamma"),
            "method_torques": args.method_torques,
            "map_rel_tol": args.map_rel_tol,
        }
        try:
            if args.method == "phase-model":
                rows = _phase_model_rows(args, base, dl, drives)
            elif args.kind == "mean-phase":
                rows = A.mean_phase_sweep(base, dl, args.n_initial, args.revolutions or 6.0,
                                          workers=args.workers, scheduler_address=args.scheduler, **drives)
            else:
                dw = np.linspace(args.delta_omega_min, args.delta_omega_max, args.n_delta_omega)
                rows = A.locking_band(base, dl, dw, args.revolutions or 20.0,
                                      workers=args.workers, scheduler_address=args.scheduler, **drives)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        A.write_rows_csv(rows, args.out)
        if args.plot is not None and args.kind == "mean-phase":
            A.plot_mean_phase_sweep(rows, args.plot)
        elif args.plot is not None:
            A.plot_locking_band(rows, args.plot, base)
        print(f"wrote {args.out}: {len(rows)} simulations")
        return 0


def _phase_model_rows(args: argparse.Namespace, base: P.SimParams, dl: np.ndarray, drives: dict) -> list:
    """The sweep's rows from the phase model (:mod:`.phase_model`; no integration, so no workers)."""
    from . import phase_model

    if drives.pop("method_torques") != "map":
        raise CliError("--method phase-model averages the torque map: --method-torques direct does not apply")
    if args.kind == "mean-phase":
        return phase_model.mean_phase_atlas(base, dl, np.linspace(0.0, math.pi / 3.0, args.n_initial), **drives)
    dw = np.linspace(args.delta_omega_min, args.delta_omega_max, args.n_delta_omega)
    return phase_model.locking_band_atlas(base, dl, dw, **drives)


class TorqueMapVerb(Verb):
    """``spinner-lab torque-map``: (tau_2 - tau_1)/tau_p and (tau_1 + tau_2)/tau_p versus phi."""

    help = "wave torque difference and sum versus phi at theta_1 = pi/6 (Fig. 5c, 7f-g)"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        _add_config_options(parser)
        parser.add_argument("--d-over-lambda", default="5,8", help="comma list of d/lambda (default 5,8)")
        parser.add_argument("--n-phi", type=int, default=121, help="phi samples in [0, phi max]")
        parser.add_argument("--phi-max-rad", type=float, default=math.pi / 3.0)
        parser.add_argument("--theta1-rad", type=float, default=math.pi / 6.0)
        parser.add_argument("--out", type=Path, required=True, help="CSV to write")
        parser.add_argument("--plot", type=Path, help="PNG to write")

    def main(self, args: argparse.Namespace) -> int:
        from . import analysis as A

        base = _params(_config_dict(args))
        dl = _floats(args.d_over_lambda, "--d-over-lambda")
        if any(v <= 0.0 for v in dl):
            raise CliError("--d-over-lambda values must be > 0")
        try:
            tm = A.torque_map(base, dl, args.n_phi, args.phi_max_rad, args.theta1_rad)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        A.write_torque_map_csv(tm, args.out)
        if args.plot is not None:
            A.plot_torque_map(tm, args.plot)
        print(f"wrote {args.out}: {len(dl)} x {args.n_phi} points")
        return 0


class WavefieldVerb(Verb):
    """``spinner-lab wavefield``: the bath's surface height from the spinners' point sources (Fig. 4a)."""

    help = "surface height of the bath from the model's point sources; PNG picture and NPZ arrays (um, mm)"

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        _add_config_options(parser)
        parser.add_argument("--f-hz", type=float, help="drive frequency, Hz")
        parser.add_argument("--gamma-g", type=float, help="peak bath acceleration, units of g")
        parser.add_argument("--d-mm", type=float, help="centre spacing of a pair on the x axis, mm")
        parser.add_argument("--theta0", help="spinner angles, comma list, rad (one per spinner)")
        parser.add_argument("--phase-rad", type=float, default=0.0, help="bath phase omega t of the picture, rad")
        parser.add_argument("--extent-mm", help="x_min,x_max,y_min,y_max of the grid, mm "
                            "(default: the spinners plus 10 mm all round)")
        parser.add_argument("--step-mm", type=float, default=0.1, help="grid step, mm (default 0.1)")
        parser.add_argument("--out", type=Path, required=True, help="PNG picture to write")
        parser.add_argument("--array-out", type=Path,
                            help="NPZ arrays to write (default: the picture's name with .npz): x_mm, y_mm, "
                                 "height_um, amplitude_um, phase_rad, inside_spinner, frequency_hz, gamma_g, "
                                 "wavelength_mm, decay_length_mm, capillary_wavelength_mm")

    def main(self, args: argparse.Namespace) -> int:
        from .wavefield import compute_wavefield

        data = _config_dict(args)
        drive = data.setdefault("drive", {})
        for opt, key in (("f_hz", "frequency_hz"), ("gamma_g", "gamma_g")):
            if getattr(args, opt) is not None:
                drive[key] = getattr(args, opt)
        _place_pair(args, data["spinners"])
        params = _params(data)
        if not (math.isfinite(args.step_mm) and args.step_mm > 0.0):
            raise CliError(f"--step-mm must be > 0, got {args.step_mm!r}")
        if not math.isfinite(args.phase_rad):
            raise CliError(f"--phase-rad must be finite, got {args.phase_rad!r}")
        if args.extent_mm is not None:
            extent = _floats(args.extent_mm, "--extent-mm")
            if len(extent) != 4 or not (extent[0] < extent[1] and extent[2] < extent[3]):
                raise CliError(f"--extent-mm needs x_min,x_max,y_min,y_max with min < max, got {args.extent_mm!r}")
        else:
            xy = np.array([s.position_mm for s in params.spinners])
            extent = [xy[:, 0].min() - 16.0, xy[:, 0].max() + 16.0, xy[:, 1].min() - 16.0, xy[:, 1].max() + 16.0]
        x = np.arange(extent[0], extent[1] + 0.5 * args.step_mm, args.step_mm)
        y = np.arange(extent[2], extent[3] + 0.5 * args.step_mm, args.step_mm)
        if x.size * y.size > 4_000_000:
            raise CliError(f"the grid has {x.size} x {y.size} points (over 4 million): use a larger --step-mm")
        array_out = args.array_out if args.array_out is not None else args.out.with_suffix(".npz")
        field = compute_wavefield(params, x, y)
        field.save_npz(array_out, args.phase_rad)
        field.plot(args.out, args.phase_rad)
        print(f"wrote {args.out} and {array_out}: {y.size} x {x.size} points, lambda = {field.wavelength_mm:.4g} mm, "
              f"max |h| = {1e3 * float(np.abs(field.height_mm[~field.inside_spinner]).max()):.3g} um")
        return 0
