import numpy as np
import pytest
from shaker_bridge.synthesis import DriveSynthesizer

FS = 10_000.0


def test_frequency_is_exact_and_phase_continuous_across_blocks():
    s = DriveSynthesizer(FS)
    f = 90.123
    blocks = [s.next_block(500, f, 1.0, 1) for _ in range(40)]
    phase = np.concatenate([b.phase_cycles for b in blocks])
    expected = (f * np.arange(phase.size) / FS) % 2.0
    d = np.abs(phase - expected)
    assert np.max(np.minimum(d, 2.0 - d)) < 1e-9
    drive = np.concatenate([b.drive_v for b in blocks])
    assert np.max(np.abs(np.diff(drive))) <= 2 * np.pi * f / FS * 1.0001


def test_frequency_switch_keeps_phase_and_waveform_continuous():
    s = DriveSynthesizer(FS)
    a = s.next_block(500, 90.0, 1.0)
    b = s.next_block(500, 110.0, 1.0)
    assert b.phase_cycles[0] == pytest.approx((a.phase_cycles[-1] + 90.0 / FS) % 2.0, abs=1e-12)
    assert abs(b.drive_v[0] - a.drive_v[-1]) <= 2 * np.pi * 110.0 / FS


def test_amplitude_changes_smoothly_per_sample():
    s = DriveSynthesizer(FS)
    s.next_block(500, 90.0, 1.0, 1)
    blk = s.next_block(500, 90.0, 2.0)
    env = blk.envelope_v
    assert env[0] > 1.0 and env[-1] == pytest.approx(2.0)
    assert np.all(np.diff(env) >= 0) and np.max(np.diff(env)) < 2 * 1.0 / 500 * 1.6
    abort = s.next_block(500, 90.0, 0.0, 200)
    assert np.all(abort.envelope_v[200:] == 0.0) and abort.envelope_v[0] > 1.9


def test_bad_arguments_are_refused():
    s = DriveSynthesizer(FS)
    with pytest.raises(ValueError, match="amplitude_v"):
        s.next_block(10, 90.0, -1.0)
    with pytest.raises(ValueError, match="f_hz"):
        s.next_block(10, 0.0, 1.0)
