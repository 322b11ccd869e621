import csv

import pytest
from shaker_bridge.ramps import SetpointRamp
from shaker_bridge.safety import (
    DEFAULT_TABLE,
    OBSERVED_GAMMA_G,
    FaradayTable,
    SafetyCeiling,
    default_table_rows,
    mathieu_threshold_g,
)


def _run(ramp, dt, t_max):
    values = []
    for _ in range(int(t_max / dt)):
        values.append(ramp.advance(dt))
        if ramp.done:
            break
    return values


def test_default_ramp_reaches_1p6_g_from_rest_within_15_s_with_slow_final_2_percent():
    ramp = SetpointRamp()
    ramp.set_target(1.6)
    values = _run(ramp, 0.05, 30.0)
    assert ramp.done and len(values) * 0.05 <= 15.0
    steps = [b - a for a, b in zip([0.0, *values], values, strict=False)]
    late = [s for v, s in zip(values, steps, strict=True) if v > 0.98 * 1.6 + 1e-9]
    assert max(late) <= 0.1 * 0.2 * 0.05 + 1e-12


def test_lower_target_is_approached_from_below():
    ramp = SetpointRamp(rate_g_s=1.0, value_g=1.5)
    ramp.set_target(1.0)
    values = _run(ramp, 0.05, 10.0)
    assert min(values) == pytest.approx(0.98, abs=1e-9)
    assert values[-1] == 1.0 and all(v <= 1.5 for v in values)


def test_shipped_table_matches_generator_and_observed_70_hz_threshold():
    with open(DEFAULT_TABLE) as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    gen = default_table_rows()
    assert len(rows) == len(gen)
    for r, (f, _, scaled) in zip(rows, gen, strict=True):
        assert float(r["f_hz"]) == f and float(r["gamma_faraday_g"]) == pytest.approx(scaled, rel=1e-12)
    table = FaradayTable.load()
    assert table.threshold_g(70.0) == pytest.approx(OBSERVED_GAMMA_G, rel=1e-12)
    assert 0.9 < mathieu_threshold_g(70.0) < 1.3  # the raw estimate is near the observation


def test_ceiling_is_min_of_user_and_margin_times_threshold_and_refuses_with_reason():
    table = FaradayTable.load()
    c = SafetyCeiling(table, user_ceiling_g=1.5, margin=0.8)
    assert c.gamma_max_g(70.0) == pytest.approx(0.8 * 1.3)
    assert c.gamma_max_g(150.0) == 1.5
    ok, reason = c.check_setpoint(70.0, 1.2)
    assert not ok and "ceiling" in reason and "Faraday" in reason
    ok, reason = c.check_setpoint(500.0, 0.1)
    assert not ok and "outside" in reason
    with pytest.raises(ValueError, match="margin"):
        SafetyCeiling(table, margin=1.5)
