"""``spinner-lab analyze --shadow --authors-data``: the shadow's prediction of each authors' trial from its first
60 s, against what happened (the authors' DataCollection shipped with spinner_lab)."""

from __future__ import annotations

import argparse
import contextlib
import io
import re

import pytest
import yaml
from spinner_lab.analysis.analyze import analyze_authors_data
from spinner_lab.analysis.authors_data import bundled_data_dir
from spinner_lab.analyze_cli import AnalyzeVerb

LINE = re.compile(r"^bistability: (?P<label>\S+): predicted (?P<predicted>[a-z-]+) .* observed (?P<observed>[a-z-]+) ")


@pytest.fixture(scope="module")
def shadow_cli(tmp_path_factory):
    """The verb's printed lines and shadow.yaml (one run shared by the tests below)."""
    out = tmp_path_factory.mktemp("shadow")
    parser = argparse.ArgumentParser()
    AnalyzeVerb().add_arguments(parser)
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = AnalyzeVerb().main(parser.parse_args(["--shadow", "--authors-data", "--out", str(out)]))
    return status, buffer.getvalue().splitlines(), yaml.safe_load((out / "shadow.yaml").read_text()), out


def test_prints_predicted_and_observed_final_mode_of_the_16_bistability_trials(shadow_cli, tmp_path):
    status, lines, _, out = shadow_cli
    assert status == 0 and lines[-1] == str(out / "shadow.yaml")
    trials = [m for line in lines if (m := LINE.match(line))]
    assert len(trials) == 16
    observed = analyze_authors_data(bundled_data_dir(), tmp_path, plots=False)["bistability"]
    assert [t["observed"] for t in trials] == [p.mode for p in observed.pairs]  # the analysis' own modes
    assert {t["observed"] for t in trials} == {"in-phase", "anti-phase"}  # the bistable pair of Fig. 2d
    right = sum(t["predicted"] == t["observed"] for t in trials)
    assert f"bistability: predicted {right} of 16" in lines


def test_the_model_predicts_at_least_as_many_as_the_no_model_baseline(shadow_cli):
    _, _, doc, _ = shadow_cli
    bistability = doc["bistability"]
    assert bistability["start_s"] == 60.0 and bistability["records"] == 16
    assert bistability["predicted"] >= bistability["persistence_baseline"]
    assert all(t["starts"][0]["t0_s"] == pytest.approx(60.0, abs=0.34) for t in bistability["trials"])
    assert all(len(t["starts"]) >= 3 for t in bistability["trials"])  # 60 s and each later revolution


def test_the_fit_sees_the_drifting_pair_drift(shadow_cli):
    _, lines, doc, _ = shadow_cli
    drift = doc["phasedrift"]["trials"][0]
    assert drift["observed_mode"] == "drift" and drift["predicted_mode"] == "drift"
    speeds = drift["starts"][0]["free_speeds_rad_s"]
    assert drift["starts"][0]["fitted"] and abs(speeds[1] - speeds[0]) > 0.02  # a non-identical pair
    assert "phasedrift: predicted 1 of 1" in lines
