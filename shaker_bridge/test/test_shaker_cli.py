import argparse
import csv

import pytest
from shaker_bridge.cli import ShakerVerb, parse_injection
from spinner_common.verbs import CliError

REQUIRED = ["t_s", "state", "gamma_set_g", "gamma_meas_g", "gamma_true_g", "drive", "fault"]


def _run(tmp_path, *extra):
    p = argparse.ArgumentParser()
    verb = ShakerVerb()
    verb.add_arguments(p)
    out = tmp_path / "log.csv"
    args = p.parse_args(["--backend", "sim", "--f-hz", "90", "--gamma-g", "1.0", "--duration-s", "2.5",
                         "--ramp-g-s", "1.0", "--out", str(out), *extra])
    assert verb.main(args) == 0
    with open(out) as fh:
        return list(csv.DictReader(fh))


def test_verb_writes_one_row_per_update_with_required_columns_and_plot(tmp_path, capsys):
    rows = _run(tmp_path, "--seed", "3", "--plot", str(tmp_path / "log.png"))
    assert list(rows[0])[: len(REQUIRED)] == REQUIRED
    assert len(rows) == 50 and float(rows[1]["t_s"]) - float(rows[0]["t_s"]) == pytest.approx(0.05)
    assert rows[0]["state"] == "RAMPING" and rows[-1]["state"] == "HOLDING"
    assert float(rows[-1]["gamma_true_g"]) == pytest.approx(1.0, rel=2e-3)
    assert (tmp_path / "log.png").stat().st_size > 1000
    assert "final state HOLDING" in capsys.readouterr().out


def test_verb_injection_faults_and_is_logged(tmp_path):
    rows = _run(tmp_path, "--inject", "accel_loss@2.0")
    assert rows[-1]["state"] == "FAULT" and rows[-1]["fault"] == "ACCEL_LOSS"
    assert float(rows[-1]["drive"]) == 0.0


def test_bad_injection_and_refused_set_point_are_clear_errors(tmp_path):
    with pytest.raises(CliError, match="NAME@SECONDS"):
        parse_injection("accel_loss")
    with pytest.raises(CliError, match="unknown sim hook"):
        _run(tmp_path, "--inject", "meteor@1")
    p = argparse.ArgumentParser()
    ShakerVerb().add_arguments(p)
    args = p.parse_args(["--f-hz", "70", "--gamma-g", "1.5", "--duration-s", "1", "--out", str(tmp_path / "x.csv")])
    with pytest.raises(CliError, match="ceiling"):
        ShakerVerb().main(args)


def test_nidaqmx_backend_without_driver_is_a_clear_cli_error(tmp_path):
    p = argparse.ArgumentParser()
    ShakerVerb().add_arguments(p)
    args = p.parse_args(["--backend", "nidaqmx", "--f-hz", "90", "--gamma-g", "1.0", "--duration-s", "1",
                         "--out", str(tmp_path / "x.csv")])
    with pytest.raises(CliError, match="NI-DAQmx driver not found"):
        ShakerVerb().main(args)
