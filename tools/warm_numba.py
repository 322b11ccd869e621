"""Compile every cached numba function of ``spinner_sim`` for this CPU (a set-up step of ``make setup``).

numba compiles for the CPU it runs on (or ``NUMBA_CPU_NAME``) at the first call and keeps the
result in ``__pycache__`` beside the source, keyed by that CPU. On a fresh clone the first test or run
to touch the model paid ~60 s of compilation (measured on this 2-core machine, one compile per worker);
here it is paid once by the set-up, for the host CPU and for every target named on the command line
(``make test`` also runs the numeric tests for a generic x86-64 CPU and an AVX2 one, see
tools/run_tests.sh), in parallel processes.

    python tools/warm_numba.py [TARGET ...]     # e.g. host generic haswell (default: host)
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def warm() -> None:
    """Call each compiled path once: the table torques and right-hand side, the maps and their RK45."""
    from spinner_sim.analysis import pair_params
    from spinner_sim.dynamics import SpinnerModel
    from spinner_sim.params import SimParams

    p = pair_params(SimParams(), 28.0, (0.0, 0.3), revolutions=0.05)
    table = SpinnerModel(p)
    table.simulate()
    table.torques(table.initial_state()[None, :2])
    mapped = SpinnerModel(p, torques="map")  # builds the map: pair_torques_at, pair_many
    mapped.simulate()  # integrate_rk45
    mapped.torques(mapped.initial_state()[None, :2])
    mapped.rhs(0.0, mapped.initial_state())


def main(targets: list[str]) -> int:
    """Warm each target in its own process (all at once); the exit status of the worst."""
    if os.environ.get("SPINNER_WARM_CHILD"):
        warm()
        return 0
    started = time.monotonic()
    procs = []
    for target in targets or ["host"]:
        env = {**os.environ, "SPINNER_WARM_CHILD": "1"}
        if target != "host":
            env["NUMBA_CPU_NAME"] = target
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "spinner_common"), str(ROOT / "spinner_sim"),
                                             env.get("PYTHONPATH", "")])
        procs.append((target, subprocess.Popen([sys.executable, __file__], env=env)))
    status = 0
    for target, proc in procs:
        code = proc.wait()
        if code:
            print(f"warm_numba: compiling for {target} failed (exit {code})", file=sys.stderr)
            status = code
    print(f"warm_numba: compiled for {', '.join(t for t, _ in procs)} in {time.monotonic() - started:.0f} s")
    return status


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
