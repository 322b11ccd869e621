"""``spinner-lab phase-model``: a pair's coupling function H(phi), its locked states and its locking band.

Parameters as for the other model verbs (:mod:`.cli`: the reference values, ``--config``,
``--set``), then ``--f-hz``, ``--gamma-g`` and ``--d-mm``. Writes ``phi_rad, h_rad_s`` over one
period (2 pi/3) and prints the states at ``--delta-omega`` (default 0), the band and, outside
it, the drift rate.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
from spinner_common.verbs import CliError, Verb

from . import params as P
from .cli import _add_config_options, _config_dict, _params


class PhaseModelVerb(Verb):
    """``spinner-lab phase-model``: H(phi) of dphi/dt = Delta Omega + H(phi) for one (f, gamma, d)."""

    help = ("coupling function H(phi) of the pair's phase equation dphi/dt = Delta Omega + H(phi), averaged from "
            "the torque map; CSV phi_rad, h_rad_s; prints the locked states and the locking band")

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        from .phase_model import DEFAULT_ORDER

        _add_config_options(parser)
        parser.add_argument("--f-hz", "--frequency-hz", dest="f_hz", type=float, help="drive frequency, Hz")
        parser.add_argument("--gamma-g", type=float, help="peak bath acceleration, units of g")
        parser.add_argument("--d-mm", type=float, help="centre spacing of the pair, mm (default: the config's pair)")
        parser.add_argument("--delta-omega", type=float, default=0.0,
                            help="Delta Omega = Omega_2 - Omega_1, rad/s, of the printed states (default 0)")
        parser.add_argument("--order", type=int, choices=(1, 2), default=DEFAULT_ORDER,
                            help="averaging order: 1 the torques' means, 2 with the in-revolution oscillation "
                                 f"(default {DEFAULT_ORDER}; docs/phase-model.md)")
        parser.add_argument("--n-phi", type=int, default=241, help="phi samples over one period [0, 2 pi/3)")
        parser.add_argument("--map-rel-tol", type=float, default=P.DEFAULT_MAP_REL_TOL,
                            help="error target of the torque map, relative to max|tau|")
        parser.add_argument("--out", type=Path, required=True, help="CSV to write (columns phi_rad, h_rad_s)")
        parser.add_argument("--plot", type=Path, help="PNG of H(phi) with its states and the band")

    def main(self, args: argparse.Namespace) -> int:
        from .phase_model import PERIOD_RAD, pair_phase_model, plot_h, write_h_csv

        data = _config_dict(args)
        drive = data.setdefault("drive", {})
        for opt, key in (("f_hz", "frequency_hz"), ("gamma_g", "gamma_g")):
            if getattr(args, opt) is not None:
                drive[key] = getattr(args, opt)
        base = _params(data)
        if base.n != 2 and args.d_mm is None:
            raise CliError(f"the configuration has {base.n} spinners: give --d-mm for the pair")
        d_mm = args.d_mm
        if d_mm is None:
            d_mm = float(np.hypot(*np.subtract(base.spinners[1].position_mm, base.spinners[0].position_mm)))
        if not (math.isfinite(d_mm) and d_mm > 0.0):
            raise CliError(f"--d-mm must be > 0, got {args.d_mm!r}")
        if not math.isfinite(args.delta_omega):
            raise CliError(f"--delta-omega must be finite, got {args.delta_omega!r}")
        if args.n_phi < 2:
            raise CliError(f"--n-phi must be >= 2, got {args.n_phi}")
        try:
            pm = pair_phase_model(base, d_mm, args.order, args.map_rel_tol)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        phi = PERIOD_RAD * np.arange(args.n_phi) / args.n_phi
        write_h_csv(pm, phi, args.out)
        f, g = base.drive.frequency_hz, base.drive.gamma_g
        title = f"H(φ), order {args.order}: f = {f:g} Hz, γ/g = {g:g}, d = {d_mm:g} mm"
        if args.plot is not None:
            plot_h(pm, args.plot, title)
        lo, hi = pm.band
        print(f"wrote {args.out}: {args.n_phi} samples of H (order {args.order}) at f = {f:g} Hz, "
              f"gamma = {g:g} g, d = {d_mm:g} mm; max|H| = {max(-lo, hi):.6g} rad/s")
        print(f"locked states at Delta Omega = {args.delta_omega:g} rad/s:")
        states = pm.states(args.delta_omega)
        for s in states:
            print(f"  phi = {s.phi_rad:.6f} rad (folded {s.mean_phase_rad:.6f}, {s.mode}), "
                  f"H'(phi) = {s.slope_per_s:+.6g} 1/s, {'stable' if s.stable else 'unstable'}")
        if not states:
            print(f"  none: phi drifts at {float(pm.drift_rates_rad_s(args.delta_omega)[0]):+.6g} rad/s")
        print(f"locking band: Delta Omega in [{lo:+.6g}, {hi:+.6g}] rad/s (width {hi - lo:.6g} rad/s)")
        return 0


class LatticeAtlasVerb(Verb):
    """``spinner-lab lattice-atlas``: the phase model of lattices over N and d/lambda (local cores or Dask)."""

    help = ("order parameter and nearest-neighbour bond modes of spinner lattices from the phase model, over N and "
            "d/lambda; CSV, one row per lattice (local cores or a Dask cluster)")

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        from .lattice import KINDS
        from .phase_model import DEFAULT_ORDER

        _add_config_options(parser)
        parser.add_argument("--lattice-kind", choices=KINDS, default="hexagonal")
        parser.add_argument("--n", default="7,19,37", help="lattice sizes, comma list (2..100)")
        parser.add_argument("--d-over-lambda-min", type=float, default=5.0)
        parser.add_argument("--d-over-lambda-max", type=float, default=10.0)
        parser.add_argument("--n-d", type=int, default=21, help="number of d/lambda values")
        parser.add_argument("--revolutions", type=float, default=20.0, help="simulated revolutions of the phase model")
        parser.add_argument("--spread-rad-s", type=float, default=0.0, help="free-speed spread (normal sigma), rad/s")
        parser.add_argument("--seeds", type=int, default=1, help="random starts (and speed draws) per point")
        parser.add_argument("--order", type=int, choices=(1, 2), default=DEFAULT_ORDER,
                            help="pair averaging order (2 is used pairwise: three-body terms left out; default "
                                 f"{DEFAULT_ORDER})")
        parser.add_argument("--workers", type=int, help="local processes (default: all cores)")
        parser.add_argument("--scheduler", help="Dask scheduler address; run on that cluster instead")
        parser.add_argument("--out", type=Path, required=True, help="CSV to write")

    def main(self, args: argparse.Namespace) -> int:
        from .atlas import write_rows_csv
        from .lattice_phase import lattice_atlas

        base = _params(_config_dict(args))
        try:
            n_values = [int(v) for v in args.n.split(",") if v.strip()]
        except ValueError:
            raise CliError(f"--n must be a comma list of integers, got {args.n!r}") from None
        if args.n_d < 1 or args.seeds < 1:
            raise CliError("--n-d and --seeds must be >= 1")
        if not 0.0 < args.d_over_lambda_min <= args.d_over_lambda_max:
            raise CliError("need 0 < --d-over-lambda-min <= --d-over-lambda-max")
        if args.workers is not None and args.workers < 1:
            raise CliError(f"--workers must be >= 1, got {args.workers}")
        dl = np.linspace(args.d_over_lambda_min, args.d_over_lambda_max, args.n_d)
        try:
            rows = lattice_atlas(base, args.lattice_kind, n_values, dl, revolutions=args.revolutions,
                                 spread_rad_s=args.spread_rad_s, seeds=range(args.seeds), order=args.order,
                                 workers=args.workers, scheduler_address=args.scheduler)
        except ValueError as exc:
            raise CliError(str(exc)) from None
        write_rows_csv(rows, args.out)
        print(f"wrote {args.out}: {len(rows)} lattices")
        return 0
