"""The lab notebook with its real writers: two short runs and a tiny plan started together under one root (each
indexes itself when it finishes), then `spinner-lab sessions ROOT` as a user would call it.

Claims: both runs started together and the plan (its attempt and both steps) appear; `--where "mode =
'anti-phase'" --csv` lists exactly the sessions and plan steps whose own files (analysis/summary.yaml,
results.csv, read here with yaml and csv) say anti-phase; deleting the catalogue and listing again rebuilds it
(one notice on stderr) with the same answer; `--html FILE` writes the index page, which opens in headless
chromium with one row per entry, every thumbnail decoded and the run's report link pointing at its report.html.
"""

from __future__ import annotations

import csv
import io
import json
import subprocess
from pathlib import Path

import pytest
import yaml
from chromium_page import inspect_page

pytestmark = [pytest.mark.integration, pytest.mark.slow]

PLAN = {
    "name": "tiny",
    "run": {"mode": "sim", "real_time_factor": 40.0, "drive": {"frequency_hz": 90.0, "gamma_g": 1.6, "ramp_g_s": 2.0},
            "spinners": [{"design": "main", "chirality": 1, "position_mm": [-14.0, 0.0], "free_speed_rad_s": 0.19},
                         {"design": "main", "chirality": 1, "position_mm": [14.0, 0.0], "free_speed_rad_s": 0.19}],
            "sim": {"output": "model", "follow_shaker": True, "seed": 1}, "shaker": {"sample_rate_hz": 2000.0},
            "record": {"topics": "all", "exclude": ["^/camera/image_raw$"]}},
    "defaults": {"frequency_hz": 90.0, "gamma_g": 1.6, "hold_revolutions": 0.5, "settle_tolerance_rad": 1.0,
                 "settle_timeout_s": 5.0},
    "steps": [{"label": "a", "initial_phase_rad": 0.8}, {"label": "b", "initial_phase_rad": 0.1}],
}
"""Two steps of half a revolution each (model output, 40x real time): about 15 s of wall time."""



def run_description(name: str, theta2_rad: float) -> dict:
    """A 2 s run of the model (no camera: the cheapest real run) from theta = (0, ``theta2_rad``)."""
    return {"name": name, "duration_s": 2.0, "real_time_factor": 10.0,
            "spinners": [{"design": "main", "chirality": 1, "position_mm": [-14.0, 0.0], "free_speed_rad_s": 0.19,
                          "theta0_rad": 0.0},
                         {"design": "main", "chirality": 1, "position_mm": [14.0, 0.0], "free_speed_rad_s": 0.19,
                          "theta0_rad": theta2_rad}],
            "sim": {"output": "model", "follow_shaker": True, "seed": 1}}


WHERE = "mode = 'anti-phase'"
COLUMNS = "path,kind,step,mode"


def _sessions(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["spinner-lab", "sessions", *args], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def lab(tmp_path_factory):
    """ROOT with runA, runB and plan/, all three started at the same moment."""
    root = tmp_path_factory.mktemp("lab")
    config = tmp_path_factory.mktemp("config")
    (config / "run_a.yaml").write_text(yaml.safe_dump(run_description("near_anti_phase", 0.8)))
    (config / "run_b.yaml").write_text(yaml.safe_dump(run_description("near_in_phase", 0.05)))
    (config / "plan.yaml").write_text(yaml.safe_dump(PLAN))
    commands = [["run", str(config / "run_a.yaml"), "--out", str(root / "runA")],
                ["run", str(config / "run_b.yaml"), "--out", str(root / "runB")],
                ["plan", str(config / "plan.yaml"), "--out", str(root / "plan")]]
    procs = [subprocess.Popen(["spinner-lab", *c], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for c in commands]
    try:
        done = [(p.returncode, *p.communicate(timeout=300)) for p in procs]
        done = [(p.returncode, out, err) for p, (_, out, err) in zip(procs, done, strict=True)]
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait()
    for code, _out, err in done:
        assert code == 0, err[-3000:]
    return root


def _expected(root: Path) -> set[tuple[str, str, str, str]]:
    """(path, kind, step, mode) of every session and step whose own files say anti-phase."""
    out = set()
    for run in ("runA", "runB"):
        mode = yaml.safe_load((root / run / "analysis" / "summary.yaml").read_text())["mode"]
        if mode == "anti-phase":
            out.add((run, "run", "", mode))
    with open(root / "plan" / "results.csv", newline="") as fh:
        out |= {("plan", "plan step", r["label"], r["mode"]) for r in csv.DictReader(fh) if r["mode"] == "anti-phase"}
    return out


def _rows(text: str) -> list[tuple[str, ...]]:
    reader = csv.reader(io.StringIO(text))
    assert next(reader) == COLUMNS.split(",")
    return [tuple(r) for r in reader]


def test_every_writer_indexed_itself_and_where_lists_exactly_the_anti_phase_ones(lab):
    assert (lab / "catalogue.sqlite").is_file()  # made by the writers, not by a listing
    listed = _sessions(str(lab), "--csv", "--columns", COLUMNS)
    assert listed.returncode == 0 and listed.stderr == "", listed.stderr  # a rebuild would have said so
    entries = _rows(listed.stdout)
    assert {(p, k, s) for p, k, s, _ in entries} == {("runA", "run", ""), ("runB", "run", ""),
                                                     ("plan/attempt_1", "plan attempt", ""),
                                                     ("plan", "plan step", "a"), ("plan", "plan step", "b")}
    states = json.loads(_sessions(str(lab), "--json", "--columns", "path,step,state").stdout)
    assert {r["state"] for r in states} == {"complete"}, states  # the plan's end updated its attempt
    expected = _expected(lab)
    assert expected, "none of the sessions is anti-phase: the query would be untested"
    chosen = _sessions(str(lab), "--where", WHERE, "--csv", "--columns", COLUMNS)
    assert chosen.returncode == 0, chosen.stderr
    got = _rows(chosen.stdout)
    assert len(got) == len(set(got)) and set(got) == expected, (got, expected)


def test_deleting_the_catalogue_and_listing_again_rebuilds_it_with_the_same_answer(lab):
    before = _sessions(str(lab), "--where", WHERE, "--csv", "--columns", COLUMNS)
    for name in ("catalogue.sqlite", "catalogue.sqlite-wal", "catalogue.sqlite-shm"):
        (lab / name).unlink(missing_ok=True)
    again = _sessions(str(lab), "--where", WHERE, "--csv", "--columns", COLUMNS)
    assert again.returncode == 0 and again.stdout == before.stdout, again.stderr
    assert (lab / "catalogue.sqlite").is_file()
    assert len(again.stderr.strip().splitlines()) == 1 and "built" in again.stderr, again.stderr


PAGE_STATE = ("document.readyState === 'complete' ? JSON.stringify({"
              "images: Array.from(document.images).map(i => [i.complete, i.naturalWidth]),"
              "rows: Array.from(document.querySelectorAll('table.sessions tr')).map(r => r.innerText),"
              "links: Array.from(document.querySelectorAll('a.report')).map(a => a.href)}) : ''")


def test_the_index_page_opens_in_chromium_with_a_thumbnail_per_recording_and_the_report_links(lab, tmp_path):
    page = lab / "index.html"
    made = _sessions(str(lab), "--html", str(page))
    assert made.returncode == 0 and made.stdout.strip().splitlines()[-1] == str(page), made.stderr
    seen = inspect_page(page, PAGE_STATE, tmp_path / "profile")
    assert len(seen["rows"]) == 1 + 5  # the header and the five entries
    # a phi(t) thumbnail for both runs, the attempt and both steps (from the attempt's recording), each decoded
    assert len(seen["images"]) == 5 and all(done and width > 0 for done, width in seen["images"]), seen["images"]
    reports = sorted(Path(link.removeprefix("file://")) for link in seen["links"])
    assert reports == [lab / "runA" / "analysis" / "report.html", lab / "runB" / "analysis" / "report.html"]
    assert all(r.is_file() for r in reports)
