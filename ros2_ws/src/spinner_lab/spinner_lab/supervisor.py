"""Start the nodes of a run as separate processes, watch them, stop them cleanly.

ROS-free: a process is an argv plus environment. Each process's output goes to
its own log file. A process that exits on its own during the run (any exit code)
is reported by name; stopping sends SIGINT (rclpy's clean shutdown), then
SIGTERM, then SIGKILL, each after a grace period, in the reverse order of start
(so that the recorder, started first, is stopped last and sees everything).

No process outlives the supervisor: each gets SIGTERM from the kernel when the
supervisor dies, even by SIGKILL (:func:`spinner_common.lifeline.parent_death_preexec`),
and learns the supervisor's pid (``SPINNER_LAB_SUPERVISOR_PID``) to watch it itself.
The parent-death signal follows the *thread* that started the process: start them
from the thread that lives as long as the run (the main thread).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from dataclasses import dataclass, field
from pathlib import Path

from spinner_common.lifeline import SUPERVISOR_PID_ENV, parent_death_preexec


@dataclass(frozen=True)
class ProcessSpec:
    """One process of a run: a unique name, the command line, extra environment."""

    name: str
    argv: list[str]
    env: dict[str, str] = field(default_factory=dict)


@dataclass
class ProcessExit:
    """A process that ended: its name, exit code and the tail of its log."""

    name: str
    returncode: int
    log_tail: str


class Supervisor:
    """Owns the processes of one run; logs go to ``log_dir/<name>.log``."""

    def __init__(self, log_dir: Path) -> None:
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self._procs: dict[str, subprocess.Popen] = {}
        self._logs: dict[str, Path] = {}

    def start(self, spec: ProcessSpec) -> None:
        """Start one process in its own process group (so Ctrl-C reaches only the supervisor), tied to this one."""
        if spec.name in self._procs:
            raise ValueError(f"process name {spec.name!r} is used twice")
        log_path = self.log_dir / f"{spec.name}.log"
        with open(log_path, "w") as log:
            self._procs[spec.name] = subprocess.Popen(
                spec.argv,
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                env={**os.environ, **spec.env, SUPERVISOR_PID_ENV: str(os.getpid())},
                start_new_session=True,
                preexec_fn=parent_death_preexec(os.getpid()),
            )
        self._logs[spec.name] = log_path

    def names(self) -> list[str]:
        """Names of the processes started, in start order."""
        return list(self._procs)

    def exited(self) -> list[ProcessExit]:
        """Processes that have ended so far."""
        return [
            ProcessExit(name, proc.returncode, self.log_tail(name))
            for name, proc in self._procs.items()
            if proc.poll() is not None
        ]

    def log_tail(self, name: str, lines: int = 15) -> str:
        """The last lines of a process's log."""
        try:
            return "\n".join(self._logs[name].read_text(errors="replace").splitlines()[-lines:])
        except OSError:
            return ""

    def stop_all(self, grace_s: float = 8.0, drain_s: float = 0.0, sources_drained: bool = False) -> dict[str, int]:
        """Stop every process in three stages; return each one's exit code.

        First the newest (a run's source of the clock and the frames), then every process
        between the newest and the oldest together (the tracker, the shaker, the live
        nodes), last the oldest (the recorder). ``drain_s`` is waited after each stage but
        the last, so that what a stage sent just before (a last frame, its measurement)
        still reaches the stages after it. Stopping the middle stage together rather than one
        by one keeps a run's shutdown to about two drains whatever its number of nodes.
        ``sources_drained``: everything the sources sent has been received (a simulated run whose
        clock stopped and whose recorder has written it all): the first two stages are one.
        """
        names = list(self._procs)
        stages = [names[-1:], names[1:-1][::-1], names[:1]] if len(names) > 1 else [names]
        if sources_drained and len(names) > 1:
            stages = [names[1:][::-1], names[:1]]
        stages = [stage for stage in stages if stage]
        for i, stage in enumerate(stages):
            running = [self._procs[n] for n in stage if self._procs[n].poll() is None]
            self._stop(running, grace_s)
            if running and drain_s > 0 and i < len(stages) - 1:
                time.sleep(drain_s)
        return {name: proc.returncode for name, proc in self._procs.items()}

    def stop(self, name: str, grace_s: float = 8.0) -> int:
        """Stop one process (SIGINT, then SIGTERM, then SIGKILL); return its exit code."""
        proc = self._procs[name]
        self._stop([proc], grace_s)
        return proc.returncode

    @staticmethod
    def _stop(procs: list[subprocess.Popen], grace_s: float) -> None:
        """SIGINT to every process group, then SIGTERM to those left after ``grace_s``, then SIGKILL."""
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [p for p in procs if p.poll() is None]
            if not alive:
                return
            for proc in alive:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + (grace_s if sig != signal.SIGKILL else 5.0)
            while time.monotonic() < deadline and any(p.poll() is None for p in alive):
                time.sleep(0.05)
        for proc in procs:
            proc.wait()
