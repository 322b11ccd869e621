"""The lab notebook's core on small session directories built here in the layout the writers use (`spinner-lab
run`'s run.yaml / graph.yaml / bag / analysis, a plan's plan.yaml / results.csv / events.jsonl / attempt_<n>, a
commissioning directory, a camera calibration file): the rows say what the files say, the query, the rebuild (a
deleted session disappears, a moved root works), a missing or corrupt catalogue, two writer processes at the same
moment, a bad or writing --where. The real writers are in tests/test_catalogue_sessions.py."""

from __future__ import annotations

import csv
import hashlib
import json
import shutil
import sqlite3
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
import yaml
from session_fixtures import STRING, string_cdr, topic
from shaker_bridge.commissioning_file import KIND as COMMISSIONING_KIND
from spinner_common.session_hooks import session_written
from spinner_common.verbs import run_verb
from spinner_lab import catalogue
from spinner_lab.catalogue.sessions_cli import SessionsVerb
from spinner_lab.plans.outputs import RESULT_COLUMNS
from spinner_lab.session import BagMetadata, FileInfo, SessionWriter, write_metadata_yaml
from spinner_lab.session.queued_writer import DROPPED_KEY
from spinner_lab.session_cli import RecoverVerb
from spinner_tracker.camera_calibration_file import KIND as CALIBRATION_KIND

T0_NS = 1_797_876_708_000_000_000
"""2026-12-21T18:11:48Z."""
ALL = list(catalogue.COLUMN_NAMES)


def make_run(session: Path, *, start_ns: int = T0_NS, mode: str = "anti-phase", mean_phase_rad: float = 0.81,
             frequency_hz: float = 90.0, run_mode: str = "sim", emulated: tuple[str, ...] = ("camera", "daq"),
             x2_mm: float = 14.0, dropped: int = 0, warnings: tuple[str, ...] = (), analysed: bool = True,
             recording: str = "finished") -> Path:
    """A run's session directory as `spinner-lab run` writes it (its keys; fewer of them).

    ``recording``: finished (metadata.yaml), killed (an unfinished MCAP, no metadata.yaml, the writer's lock left)."""
    session.mkdir(parents=True)
    run = {"name": session.name, "mode": run_mode, "duration_s": 2.0, "settle_s": 0.0, "real_time_factor": 5.0,
           "drive": {"frequency_hz": frequency_hz, "gamma_g": 1.6, "ramp_g_s": 0.2},
           "spinners": [{"design": "main", "chirality": 1, "position_mm": [-14.0, 0.0], "free_speed_rad_s": 0.19},
                        {"design": "main", "chirality": -1, "position_mm": [x2_mm, 0.0], "free_speed_rad_s": 0.19}],
           "rig": {"file": "/lab/rig-A.yaml", "name": "rig-A"}}
    (session / "run.yaml").write_text(yaml.safe_dump({
        "software_version": "0.1.0", "python": "3.11.7", "run": run,
        "devices": {"daq": {"backend": "sim" if run_mode == "sim" else "nidaqmx", "simulated": bool(emulated)}},
        "emulated_devices": list(emulated), "ros_graph": {"domain_id": 77, "discovery_range": "localhost"}},
        sort_keys=False))
    (session / "graph.yaml").write_text(yaml.safe_dump({"domain_id": 77, "foreign_publishers": [], "clean": True}))
    bag = session / "bag"
    if recording == "finished":
        bag.mkdir()
        (bag / "bag_0.mcap").write_bytes(b"")  # the catalogue reads metadata.yaml, not the file
        write_metadata_yaml(bag, BagMetadata(files=[FileInfo(path="bag_0.mcap", starting_time_ns=start_ns,
                                                             duration_ns=6_500_000_000, message_count=439)],
                                             custom_data={DROPPED_KEY: str(dropped)}))
    else:
        clock = [0.0]
        writer = SessionWriter(bag, flush_interval_s=0.5, clock=lambda: clock[0])
        writer.add_topic(topic("/chatter", STRING))
        for i in range(5):
            writer.write("/chatter", string_cdr(f"m{i}"), start_ns + i, start_ns + i)
        clock[0] = 1.0
        writer.maybe_flush()
        writer.abandon()  # like a SIGKILL: no summary, no metadata.yaml
        (bag / "recording.lock").write_text("a killed recorder's lock\n")
    if analysed:
        (session / "analysis").mkdir()
        pair = {"label": "spinners/state", "mode": mode, "mean_phase_rad": mean_phase_rad,
                "drift_rate_rad_s": 0.0125, "mean_speed_rad_s": 0.164, "n_samples": 7, "duration_s": 2.0}
        (session / "analysis" / "summary.yaml").write_text(yaml.safe_dump({
            "source": str(session), "kind": "session", "mode": mode, "pairs": [pair],
            "ground_truth": {**pair, "label": "sim/ground_truth"},
            "tracking_error": {"paired_samples": 7, "rms_rad": [9.4e-05, 1.1e-04], "max_abs_rad": [1.7e-04, 1.4e-04]},
            "files": ["phase.csv", "summary.yaml"], "warnings": list(warnings)}, sort_keys=False))
        (session / "analysis" / "report.html").write_text("<html></html>")
    return session


def make_plan(plan_dir: Path, steps: list[dict], attempts_start_ns: list[int]) -> Path:
    """A plan directory: plan.yaml, attempt_<n> sessions, results.csv (the real header) and events.jsonl
    (a bluesky event per step, at ``finished_s``)."""
    plan_dir.mkdir(parents=True)
    (plan_dir / "plan.yaml").write_text(yaml.safe_dump({"name": "tiny", "run": {"mode": "sim"},
                                                        "steps": [{"label": s["label"]} for s in steps]}))
    for n, start in enumerate(attempts_start_ns, 1):
        make_run(plan_dir / f"attempt_{n}", start_ns=start, analysed=False)
    with open(plan_dir / "results.csv", "w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=RESULT_COLUMNS)
        writer.writeheader()
        for i, s in enumerate(steps):
            writer.writerow({c: "nan" for c in RESULT_COLUMNS} | {
                "index": i, "label": s["label"], "frequency_hz": s.get("frequency_hz", 90.0), "gamma_g": 1.6,
                "settled": "True", "mode": s["mode"], "mean_phase_rad": s["mean_phase_rad"], "measure": "phase",
                "d_mm": 28.0, "t_start_s": 100.0, "t_end_s": 130.0, "samples": 52})
    with open(plan_dir / "events.jsonl", "w") as fh:
        fh.write(json.dumps({"name": "start", "doc": {"time": attempts_start_ns[0] * 1e-9, "uid": "u"}}) + "\n")
        for s in steps:
            doc = {"descriptor": "d", "time": s["finished_s"], "data": {"step-label": s["label"]}, "seq_num": 1}
            fh.write(json.dumps({"name": "event", "doc": doc}) + "\n")
    return plan_dir


def rows(root: Path, where: str | None = None, columns: list[str] | None = None) -> list[dict]:
    return catalogue.query(root, columns or ALL, where)


def test_a_run_row_holds_what_its_files_say(tmp_path):
    session = make_run(tmp_path / "runs" / "r1", dropped=3, warnings=("few samples", "branch slip"))
    catalogue.index_session(session)
    assert (tmp_path / "runs" / "catalogue.sqlite").is_file()  # beside the sessions, none existing above
    (row,) = rows(tmp_path / "runs")
    assert row["path"] == "r1" and row["kind"] == "run" and row["name"] == "r1" and row["state"] == "complete"
    assert row["start_time"] == "2026-12-21T18:11:48Z" and row["wall_s"] == pytest.approx(6.5)
    assert row["run_mode"] == "sim" and row["rig"] == "rig-A" and row["daq"] == "sim"
    assert (row["frequency_hz"], row["gamma_g"], row["duration_s"]) == (90.0, 1.6, 2.0)
    assert row["n_spinners"] == 2 and row["spinners"] == "main+1,main-1" and row["d_mm"] == pytest.approx(28.0)
    assert row["mode"] == "anti-phase" and row["mean_phase_rad"] == 0.81 and row["drift_rate_rad_s"] == 0.0125
    assert row["tracker_rms_rad"] == 1.1e-04 and row["tracker_max_rad"] == 1.7e-04  # the worst spinner
    assert row["dropped_messages"] == 3 and row["n_warnings"] == 2 and row["warnings"] == "few samples | branch slip"
    assert row["software_version"] == "0.1.0" and row["domain_id"] == 77 and row["graph_clean"] == 1
    assert row["report"] == "r1/analysis/report.html" and row["step"] is None


def test_run_mode_tells_hardware_from_emulated_hardware(tmp_path):
    make_run(tmp_path / "rig", run_mode="hardware", emulated=())
    make_run(tmp_path / "emu", run_mode="hardware", emulated=("daq",))
    make_run(tmp_path / "sim")
    catalogue.rebuild(tmp_path)
    assert {r["path"]: r["run_mode"] for r in rows(tmp_path)} == {"rig": "hardware", "emu": "emulated", "sim": "sim"}


def test_a_killed_run_is_incomplete_until_recover_updates_it(tmp_path, capsys):
    session = make_run(tmp_path / "crashed", recording="killed", analysed=False)
    session_written(session)  # what a writer calls: through the entry point to the catalogue
    assert [(r["path"], r["state"]) for r in rows(tmp_path)] == [("crashed", "incomplete")]
    assert run_verb(RecoverVerb, [str(session / "bag")]) == 0, capsys.readouterr().err
    (row,) = rows(tmp_path)
    assert row["state"] == "unanalysed" and row["start_time"] == "2026-12-21T18:11:48Z"  # the recovered recording


def test_plan_steps_are_rows_timed_by_their_events_and_given_to_the_attempt_then_running(tmp_path):
    t1 = T0_NS * 1e-9
    make_plan(tmp_path / "p", [
        {"label": "a", "mode": "anti-phase", "mean_phase_rad": 0.95, "finished_s": t1 + 30},
        {"label": "b", "mode": "intermediate", "mean_phase_rad": 0.27, "finished_s": t1 + 300, "frequency_hz": 85.0},
    ], [T0_NS, T0_NS + 200 * 10**9])
    session_written(tmp_path / "p" / "attempt_2")  # an attempt: its plan is indexed whole
    got = rows(tmp_path)
    assert [(r["kind"], r["path"], r["step"]) for r in got] == [
        ("plan step", "p", "b"), ("plan attempt", "p/attempt_2", None), ("plan step", "p", "a"),
        ("plan attempt", "p/attempt_1", None)]  # newest first
    b, a = got[0], got[2]
    assert (b["attempt"], a["attempt"]) == ("p/attempt_2", "p/attempt_1")
    assert b["start_time"] == "2026-12-21T18:16:48Z" and b["frequency_hz"] == 85.0 and b["mode"] == "intermediate"
    assert a["mean_phase_rad"] == 0.95 and a["settled"] == 1 and a["duration_s"] == 30.0 and a["step_index"] == 0
    assert a["run_mode"] == "sim" and a["name"] == "tiny" and json.loads(a["result_json"])["samples"] == "52"
    assert got[1]["plan"] == "p" and got[1]["mode"] is None


def test_commissioning_and_camera_calibration_rows(tmp_path):
    (tmp_path / "commissioning").mkdir()
    (tmp_path / "commissioning" / "commissioning.yaml").write_text(yaml.safe_dump({
        "kind": COMMISSIONING_KIND, "format_version": 1, "date": "2026-12-20T09:00:00+00:00",
        "daq": {"backend": "nidaqmx", "product_type": "USB-4431", "serial_num": 123},
        "settings": {"gamma_g": 0.2}}, sort_keys=False))
    (tmp_path / "commissioning" / "commissioning.png").write_bytes(b"png")
    cal = tmp_path / "camera" / "camera_calibration.yaml"
    cal.parent.mkdir()
    cal.write_text(f"# {CALIBRATION_KIND}\n" + yaml.safe_dump({
        "kind": CALIBRATION_KIND, "format_version": 1, "created_utc": "2026-12-19T10:00:00Z", "ok": False,
        "camera": {"source": "aravis", "model": "Fake"}, "spinners": [{"id": 1}, {"id": 2}],
        "checks": [{"item": "focus", "value": "2.1 px", "ok": False, "why": "edge blur above 1.5 px"},
                   {"item": "px/mm", "value": "12.0", "ok": True, "why": ""}],
        "picture": "camera_calibration.png"}, sort_keys=False))
    (tmp_path / "camera" / "camera_calibration.png").write_bytes(b"png")
    (tmp_path / "camera" / "other.yaml").write_text("kind: something else\n")
    catalogue.rebuild(tmp_path)
    by_kind = {r["kind"]: r for r in rows(tmp_path)}
    assert set(by_kind) == {"commissioning", "camera calibration"}
    c, k = by_kind["commissioning"], by_kind["camera calibration"]
    assert (c["path"], c["daq"], c["name"], c["start_time"]) == ("commissioning", "nidaqmx", "USB-4431",
                                                                 "2026-12-20T09:00:00Z")
    assert c["report"] == "commissioning/commissioning.png" and c["gamma_g"] == 0.2
    assert (k["path"], k["ok"], k["n_warnings"], k["n_spinners"]) == ("camera/camera_calibration.yaml", 0, 1, 2)
    assert k["warnings"] == "focus: edge blur above 1.5 px" and k["report"] == "camera/camera_calibration.png"


def test_where_selects_sessions_and_steps_newest_first_with_the_chosen_columns(tmp_path):
    make_run(tmp_path / "old", start_ns=T0_NS - 86_400 * 10**9)
    make_run(tmp_path / "new", start_ns=T0_NS + 3600 * 10**9)
    make_run(tmp_path / "drift", mode="drift", mean_phase_rad=float("nan"))
    make_run(tmp_path / "f80", frequency_hz=80.0)
    make_plan(tmp_path / "p", [{"label": "a", "mode": "anti-phase", "mean_phase_rad": 0.9,
                                "finished_s": T0_NS * 1e-9 + 60},
                               {"label": "b", "mode": "in-phase", "mean_phase_rad": 0.0,
                                "finished_s": T0_NS * 1e-9 + 120}], [T0_NS])
    catalogue.rebuild(tmp_path)
    got = rows(tmp_path, "frequency_hz = 90 and mode = 'anti-phase'", ["path", "step", "mode"])
    assert got == [{"path": "new", "step": None, "mode": "anti-phase"},
                   {"path": "p", "step": "a", "mode": "anti-phase"},
                   {"path": "old", "step": None, "mode": "anti-phase"}]
    assert [r["path"] for r in rows(tmp_path, "mean_phase_rad is null and kind = 'run'", ["path"])] == ["drift"]
    with pytest.raises(catalogue.QueryError, match="unknown frequency"):
        catalogue.query(tmp_path, ["path", "frequency"])


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("where", ["freq = 90", "mode = 'anti-phase", "1) ; DELETE FROM sessions; --",
                                   "path in (select name from pragma_table_info('sessions'))",
                                   "path in (select path from sessions)"])
def test_a_bad_or_writing_where_is_a_clear_error_naming_the_columns_and_changes_nothing(tmp_path, capsys, where):
    make_run(tmp_path / "r1")
    catalogue.rebuild(tmp_path)
    db = tmp_path / "catalogue.sqlite"
    con = sqlite3.connect(db)
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    con.close()
    before = _digest(db)
    code = run_verb(SessionsVerb, [str(tmp_path), "--where", where, "--csv"])
    err = capsys.readouterr()
    if where == "path in (select path from sessions)":  # a valid query: it runs (and can only read)
        assert code == 0 and err.out.count("\n") == 2, err
    else:
        assert code == 2 and "frequency_hz, gamma_g" in err.err and err.out == "", err
        assert "--where" in err.err and len(err.err.strip().splitlines()) == 1
    assert _digest(db) == before and len(rows(tmp_path)) == 1


def test_rebuild_drops_a_deleted_session_and_works_on_a_moved_root(tmp_path, capsys):
    root = tmp_path / "lab"
    for name in ("a", "b"):
        catalogue.index_session(make_run(root / "runs" / name))
    step = {"label": "s", "mode": "anti-phase", "mean_phase_rad": 0.9, "finished_s": T0_NS * 1e-9 + 60}
    catalogue.index_session(make_plan(root / "plans" / "p", [step], [T0_NS]))
    assert sorted(r["path"] for r in rows(root / "runs")) == ["a", "b"]  # each container has its own catalogue
    shutil.rmtree(root / "runs" / "b")
    assert run_verb(SessionsVerb, [str(root), "--rebuild", "--csv", "--columns", "path,kind,step"]) == 0
    out = capsys.readouterr()
    assert out.out.splitlines() == ["path,kind,step", "plans/p,plan step,s", "runs/a,run,",
                                    "plans/p/attempt_1,plan attempt,"]  # same start: by path
    assert "rebuilt" in out.err
    moved = tmp_path / "elsewhere" / "lab"
    shutil.move(root, moved)
    assert [r["path"] for r in rows(moved, columns=["path"])] == ["plans/p", "runs/a", "plans/p/attempt_1"]
    catalogue.index_session(make_run(moved / "runs" / "c", start_ns=T0_NS + 3600 * 10**9))  # every catalogue above it
    assert next(r["path"] for r in rows(moved, columns=["path"])) == "runs/c"
    # (runs/ keeps its own catalogue, not rebuilt: b is still listed there until it is)
    assert sorted(r["path"] for r in rows(moved / "runs", columns=["path"])) == ["a", "b", "c"]


def test_a_missing_or_corrupt_catalogue_is_rebuilt_with_a_one_line_notice(tmp_path, capsys):
    make_run(tmp_path / "r1")
    make_run(tmp_path / "r2")
    assert len(rows(tmp_path)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "built" in err and "2 sessions" in err
    db = tmp_path / "catalogue.sqlite"
    for side in ("-wal", "-shm"):
        Path(f"{db}{side}").unlink(missing_ok=True)
    db.write_bytes(b"this is not a database" * 100)
    assert len(rows(tmp_path)) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "damaged" in err and (tmp_path / "catalogue.sqlite.corrupt").is_file()
    db.write_bytes(b"garbage" * 100)  # a writer finding it damaged rebuilds it, its own session included
    catalogue.notify(make_run(tmp_path / "r3"))
    assert sorted(r["path"] for r in rows(tmp_path)) == ["r1", "r2", "r3"]


def test_an_indexing_failure_is_a_notice_not_an_error(tmp_path, capsys):
    (tmp_path / "catalogue.sqlite").mkdir()  # the catalogue cannot be opened at all
    session = make_run(tmp_path / "r1")
    session_written(session)  # returns: the session is not lost for its index
    err = capsys.readouterr().err
    assert "could not index" in err and "--rebuild" in err and (session / "run.yaml").is_file()


WRITER = textwrap.dedent("""
    import sys, time
    from pathlib import Path
    from spinner_lab.catalogue import index_session
    go = Path(sys.argv[1])
    Path(sys.argv[2] + ".ready").touch()
    while not go.exists():
        time.sleep(0.001)
    for session in sys.argv[2:]:
        index_session(Path(session))
""")


def test_two_writer_processes_at_the_same_moment_both_get_every_row(tmp_path):
    n = 25
    sessions = {k: [make_run(tmp_path / f"{k}{i:02d}", start_ns=T0_NS + i) for i in range(n)] for k in "ab"}
    catalogue.index_session(tmp_path / "a00")  # the catalogue exists: both processes write into it
    go = tmp_path / "go"
    procs = [subprocess.Popen([sys.executable, "-c", WRITER, str(go), *map(str, sessions[k])], stderr=subprocess.PIPE,
                              text=True) for k in "ab"]
    deadline = time.monotonic() + 60
    while not all(Path(f"{sessions[k][0]}.ready").exists() for k in "ab"):  # both imported and waiting
        assert time.monotonic() < deadline and all(p.poll() is None for p in procs), [p.poll() for p in procs]
        time.sleep(0.01)
    go.touch()
    errors = [p.communicate(timeout=120)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], errors
    assert sorted(r["path"] for r in rows(tmp_path, columns=["path"])) == sorted(p.name for k in "ab"
                                                                                  for p in sessions[k])


def test_a_path_that_is_no_session_makes_no_catalogue(tmp_path):
    (tmp_path / "bag").mkdir()  # e.g. `spinner-lab record --out bag`, then recovered
    assert catalogue.index_session(tmp_path / "bag") == []
    assert not (tmp_path / "catalogue.sqlite").exists()


def test_no_catalogue_is_kept_or_used_in_a_shared_directory(tmp_path, monkeypatch, capsys):
    """A catalogue in the system's temporary directory (here: tmp_path standing in for it) would collect every
    session below it, another user's or a test's: it is neither used nor created there."""
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    (tmp_path / "catalogue.sqlite").write_bytes(b"")  # someone's catalogue in the shared directory
    below = make_run(tmp_path / "campaign" / "runs" / "r1")
    assert catalogue.index_session(below) == [tmp_path / "campaign" / "runs" / "catalogue.sqlite"]
    assert (tmp_path / "catalogue.sqlite").stat().st_size == 0  # untouched
    directly = make_run(tmp_path / "r2")
    assert catalogue.index_session(directly) == []
    assert "not catalogued" in capsys.readouterr().err
