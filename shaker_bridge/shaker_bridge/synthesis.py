"""Phase-continuous drive synthesis on the DAQ sample clock.

The phase accumulator counts drive cycles, kept modulo 2 (so the f/2 term of the
estimator stays continuous) in float64; each sample advances it by exactly
``f_hz / sample_rate_hz``, so the frequency is exact (never rounded to a buffer
length). Amplitude changes follow a raised-cosine path per sample (no clicks).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DriveBlock:
    """One synthesised block: drive (V), per-sample amplitude envelope (V), drive phase (cycles, mod 2)."""

    drive_v: np.ndarray
    envelope_v: np.ndarray
    phase_cycles: np.ndarray


class DriveSynthesizer:
    """Sine generator ``u[n] = a[n] sin(2 pi phi[n])`` with phi advancing by f/fs per sample."""

    def __init__(self, sample_rate_hz: float) -> None:
        if not sample_rate_hz > 0:
            raise ValueError(f"sample_rate_hz must be > 0, got {sample_rate_hz!r}")
        self.sample_rate_hz = float(sample_rate_hz)
        self.phase_cycles = 0.0
        self.amplitude_v = 0.0

    def next_block(
        self, n: int, f_hz: float, amplitude_v: float, transition_samples: int | None = None
    ) -> DriveBlock:
        """Synthesise ``n`` samples, moving the amplitude to ``amplitude_v`` over ``transition_samples``.

        The amplitude goes smoothly (raised cosine) from its value at the end of the
        previous block to the new one within the first ``transition_samples`` samples
        (default: the whole block) and stays there. ``f_hz`` takes effect at the
        first sample; the phase carries over, so switching frequency is continuous.
        """
        if n <= 0:
            raise ValueError(f"n must be > 0, got {n!r}")
        if not f_hz > 0:
            raise ValueError(f"f_hz must be > 0, got {f_hz!r}")
        if amplitude_v < 0:
            raise ValueError(f"amplitude_v must be >= 0, got {amplitude_v!r}")
        m = n if transition_samples is None else int(np.clip(transition_samples, 1, n))
        step = f_hz / self.sample_rate_hz
        phase = self.phase_cycles + step * np.arange(n)
        self.phase_cycles = float((self.phase_cycles + step * n) % 2.0)
        phase %= 2.0
        s = np.ones(n)
        s[:m] = 0.5 - 0.5 * np.cos(np.pi * np.arange(1, m + 1) / m)
        env = self.amplitude_v + (amplitude_v - self.amplitude_v) * s
        self.amplitude_v = float(amplitude_v)
        return DriveBlock(drive_v=env * np.sin(2.0 * np.pi * phase), envelope_v=env, phase_cycles=phase)
