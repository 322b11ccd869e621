"""Session analysis: the authors' data, simulate-style CSVs and recorded sessions."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from spinner_common.phase import ANTI_PHASE_RAD, classify, fold_phase, trailing_mean
from spinner_lab.analyze_cli import AnalyzeVerb
from spinner_lab.authors_data import (
    analyze_authors_csv,
    analyze_authors_data,
    bundled_data_dir,
    fit_trailing_window,
    load_non_identical,
    read_authors_csv,
    read_sweep,
)
from spinner_lab.session import QosProfile, SessionWriter, TopicInfo
from spinner_lab.session.schema import message_definition
from spinner_lab.session_analysis import analyze_session

DATA = bundled_data_dir()
REPO = Path(__file__).resolve().parents[4]
STATE_TYPE = "spinner_interfaces/msg/SpinnerStateArray"
FPS = 3.0
OMEGA = 0.19


# ----------------------------------------------------------------------------- authors' data
@pytest.fixture(scope="module")
def authors(tmp_path_factory):
    return analyze_authors_data(DATA, tmp_path_factory.mktemp("authors"), plots=False)


@pytest.mark.parametrize("raw_name, smooth_name", [
    ("Bistability/bistability_timetraj_raw.csv", "Bistability/bistability_timetraj_smooth.csv"),
    ("NonIdenticalTrials/phaselock_phase_raw.csv", "NonIdenticalTrials/phaselock_phase_smooth.csv"),
    ("NonIdenticalTrials/phaselock_ang1_raw.csv", "NonIdenticalTrials/phaselock_ang1_smooth.csv"),
    ("NonIdenticalTrials/phaselock_ang2_raw.csv", "NonIdenticalTrials/phaselock_ang2_smooth.csv"),
    # the file named ang1_smooth holds the smoothed speed of spinner 2 (see data README)
    ("NonIdenticalTrials/phasedrift_ang2_raw.csv", "NonIdenticalTrials/phasedrift_ang1_smooth.csv"),
])
def test_trailing_mean_reproduces_the_authors_smooth_series(raw_name, smooth_name):
    raw, smooth = read_authors_csv(DATA / raw_name), read_authors_csv(DATA / smooth_name)
    assert raw.shape == smooth.shape
    for r, s in zip(raw, smooth, strict=True):
        window, err = fit_trailing_window(r, s)
        assert err < 1e-12
        assert np.max(np.abs(trailing_mean(r, window) - s)) == err
        # one revolution at the speeds of these spinners (0.11 to 0.22 rad/s, paper)
        assert 0.10 <= 2 * math.pi * FPS / window <= 0.24
        # and no other short window does as well (the fit is not degenerate)
        assert np.max(np.abs(trailing_mean(r, window + 2) - s)) > 1e3 * max(err, 1e-15)


def test_non_identical_windows_are_one_revolution_at_the_measured_speed():
    for name in ("phaselock", "phasedrift"):
        pair, window = load_non_identical(DATA, name)
        if window is None:  # phasedrift: no smoothed phase; check its speed file instead
            raw = read_authors_csv(DATA / "NonIdenticalTrials/phasedrift_ang2_raw.csv")[0]
            smooth = read_authors_csv(DATA / "NonIdenticalTrials/phasedrift_ang1_smooth.csv")[0]
            window = fit_trailing_window(raw, smooth)[0]
        speed = float(np.mean(np.abs(pair.omega_rad_s)))
        assert window == pytest.approx(2 * math.pi * FPS / speed, rel=0.03)


def test_speed_files_integrate_to_the_phase_difference():
    for name in ("phaselock", "phasedrift"):
        pair, _ = load_non_identical(DATA, name)
        assert not pair.warnings
        np.testing.assert_allclose(pair.theta_rad[:, 1] - pair.theta_rad[:, 0], pair.phi_rad, atol=1e-12)


def test_bistability_trials_split_into_in_phase_and_anti_phase(authors):
    result = authors["bistability"]
    assert len(result.pairs) == 16
    modes = [p.mode for p in result.pairs]
    assert set(modes) == {"in-phase", "anti-phase"}
    assert 5 <= modes.count("in-phase") <= 11  # "roughly equal probabilities"
    assert result.bistable is not None and result.bistable.bistable
    assert result.mode == "bistable"
    groups = {tuple(sorted(i for i, m in enumerate(modes) if m == name)) for name in ("in-phase", "anti-phase")}
    assert groups == {result.bistable.low_members, result.bistable.high_members}


def test_bistability_group_means_are_the_distance_sweep_rows_at_28_mm(authors):
    sweep = np.loadtxt(DATA / "DistanceSweep/distancesweep.csv", delimiter=",", skiprows=1)
    rows = sweep[sweep[:, 2] == 28]
    assert len(rows) == 2  # two rows: classified bistable by the authors
    b = authors["bistability"].bistable
    mean_phases = np.array([p.mean_phase_rad for p in authors["bistability"].pairs])
    for mean, members in ((b.low_mean_rad, b.low_members), (b.high_mean_rad, b.high_members)):
        row = rows[np.argmin(np.abs(rows[:, 0] - mean))]
        assert mean == pytest.approx(row[0], abs=1e-12)
        assert np.std(mean_phases[list(members)]) == pytest.approx(row[1], abs=1e-12)


def test_phase_lock_pair_locks_near_anti_phase(authors):
    (p,) = authors["phaselock"].pairs
    assert p.mode == "anti-phase"
    assert 0.8 < p.mean_phase_rad < ANTI_PHASE_RAD  # "not exactly pi/3"
    assert abs(p.drift_rate_rad_s) < 0.01


def test_phase_drift_pair_drifts_at_about_0_05_rad_s(authors):
    (p,) = authors["phasedrift"].pairs
    assert p.mode == "drift"
    assert math.isnan(p.mean_phase_rad)
    assert 0.04 < p.drift_rate_rad_s < 0.07


def test_every_amplitude_death_trial_stops_near_anti_phase(authors):
    result = authors["amplitude_death"]
    assert len(result.pairs) == 7
    assert result.mode == "amplitude-death"
    for p in result.pairs:
        assert p.mode == "amplitude-death"
        assert abs(p.mean_phase_rad - ANTI_PHASE_RAD) < math.pi / 12


def test_authors_outputs_are_written(authors):
    for name, result in authors.items():
        summary = yaml.safe_load((result.files[-1]).read_text())
        assert summary["mode"] == result.mode
        assert all(f.exists() and f.stat().st_size > 0 for f in result.files), name


def test_bistability_classification_does_not_need_the_fitted_windows(tmp_path, authors):
    raw = DATA / "Bistability" / "bistability_timetraj_raw.csv"
    (tmp_path / raw.name).write_bytes(raw.read_bytes())  # no *_smooth.csv beside it: nominal 0.19 rad/s window
    alone = analyze_authors_csv(tmp_path / raw.name, tmp_path / "out", plots=False)
    assert {p.window_samples for p in alone.pairs} == {round(2 * math.pi / OMEGA * FPS)}
    assert [p.mode for p in alone.pairs] == [p.mode for p in authors["bistability"].pairs]
    assert alone.bistable.bistable


@pytest.mark.parametrize("rel, bistable", [
    ("DistanceSweep/distancesweep.csv", {28.0, 31.0, 32.0}),
    ("FrequencySweep/frequencysweep.csv", {74.0, 90.0}),
])
def test_sweep_points_with_two_groups_are_bistable_the_rest_intermediate(rel, bistable):
    _, points = read_sweep(DATA / rel)
    assert {p.value for p in points if p.regime == "bistable"} == bistable
    assert {p.regime for p in points if p.value not in bistable} == {"intermediate"}


def test_authors_summary_lists_every_data_set(authors, tmp_path):
    summary_path = authors["bistability"].files[-1].parent.parent / "summary.yaml"
    doc = yaml.safe_load(summary_path.read_text())
    assert {k: v["mode"] for k, v in doc["data_sets"].items()} == {
        "bistability": "bistable", "phaselock": "anti-phase", "phasedrift": "drift",
        "amplitude_death": "amplitude-death"}
    regimes = {p["value"]: p["regime"] for p in doc["distance_sweep"]["points"]}
    assert regimes[28.0] == "bistable"


def test_death_window_recognises_a_pair_that_stops_late_in_its_record():
    t = np.arange(0, 120, 1 / FPS)
    speed = np.where(t < 110, OMEGA, 0.002)  # stops 10 s before the end
    phi = np.full(t.size, ANTI_PHASE_RAD)
    assert classify(t, phi, speed).mode != "amplitude-death"  # the default test looks at the last half
    late = classify(t, phi, speed, death_window_s=5.0)
    assert late.mode == "amplitude-death"
    assert late.mean_speed_rad_s == pytest.approx(0.002)
    assert classify(t, phi, np.full(t.size, OMEGA), death_window_s=5.0).mode == "anti-phase"
    with pytest.raises(ValueError, match="death_window_s"):
        classify(t, phi, speed, death_window_s=0.0)


# ----------------------------------------------------------------------------- simulate-style CSV
def _write_trajectory(path: Path, t: np.ndarray, theta: np.ndarray) -> None:
    omega = np.gradient(theta, t, axis=0)
    header = "t_s,theta_1_rad,theta_2_rad,omega_1_rad_s,omega_2_rad_s"
    np.savetxt(path, np.column_stack([t, theta, omega]), delimiter=",", header=header, comments="", fmt="%.17g")


def _synthetic(kind: str) -> tuple[np.ndarray, np.ndarray]:
    """Angles (T, 2) at 3 fps over six revolutions whose phi goes where ``kind`` says."""
    t = np.arange(0, 6 * 2 * math.pi / OMEGA, 1 / FPS)
    theta_1 = OMEGA * t
    relax = np.exp(-t / 25.0)
    wobble = 0.1 * np.sin(3 * OMEGA * t)
    phi = {
        "in-phase": 0.6 * relax + wobble,
        "anti-phase": math.pi + (0.5 - math.pi) * relax + wobble,  # pi = pi/3 + 2 pi/3
        "intermediate": -math.pi / 6 + 0.3 * relax + wobble,
        "drift": -0.05 * t + wobble,
    }.get(kind)
    if kind == "amplitude-death":
        speed = OMEGA * np.clip(1 - t / 150.0, 0, None)
        theta_1 = np.cumsum(speed) / FPS
        theta = np.column_stack([theta_1, theta_1 + 0.2 + (ANTI_PHASE_RAD - 0.2) * (1 - relax)])
        return t, theta
    return t, np.column_stack([theta_1, theta_1 + phi])


@pytest.mark.parametrize("kind", ["in-phase", "anti-phase", "intermediate", "drift", "amplitude-death"])
def test_simulate_csv_is_classified(tmp_path, kind):
    t, theta = _synthetic(kind)
    csv = tmp_path / "traj.csv"
    _write_trajectory(csv, t, theta)
    result = analyze_session(csv, tmp_path / "out", plots=False)
    (p,) = result.pairs
    assert p.mode == kind
    expected_phase = {"in-phase": 0.0, "anti-phase": ANTI_PHASE_RAD, "intermediate": math.pi / 6,
                      "amplitude-death": ANTI_PHASE_RAD}
    if kind in expected_phase:
        assert p.mean_phase_rad == pytest.approx(expected_phase[kind], abs=0.05)
    else:
        assert p.drift_rate_rad_s == pytest.approx(-0.05, abs=0.005)
    table = np.genfromtxt(tmp_path / "out" / "phase.csv", delimiter=",", names=True)
    np.testing.assert_allclose(table["phi_rad"], theta[:, 1] - theta[:, 0], rtol=0, atol=1e-12)
    assert table["phi_smooth_folded_rad"][-1] == pytest.approx(fold_phase(p.phi_smooth_rad[-1]))
    assert yaml.safe_load((tmp_path / "out" / "summary.yaml").read_text())["mode"] == kind


def test_simulate_csv_smoothing_window_is_one_revolution(tmp_path):
    t, theta = _synthetic("in-phase")
    _write_trajectory(tmp_path / "traj.csv", t, theta)
    (p,) = analyze_session(tmp_path / "traj.csv", tmp_path / "out", plots=False).pairs
    assert p.window_samples == round(2 * math.pi / OMEGA * FPS)
    np.testing.assert_allclose(p.phi_smooth_rad, trailing_mean(theta[:, 1] - theta[:, 0], p.window_samples))


# ----------------------------------------------------------------------------- sessions
_STD_MSGS = {
    "std_msgs/msg/Header.msg": "builtin_interfaces/Time stamp\nstring frame_id\n",
    "builtin_interfaces/msg/Time.msg": "int32 sec\nuint32 nanosec\n",
    "geometry_msgs/msg/Point.msg": "float64 x\nfloat64 y\nfloat64 z\n",
}


@pytest.fixture(scope="module")
def state_schema(tmp_path_factory):
    """rosbag2's schema text of SpinnerStateArray, built by the session package from the project's .msg files."""
    prefix = tmp_path_factory.mktemp("prefix")
    share = prefix / "share"
    for rel, text in _STD_MSGS.items():
        (share / rel).parent.mkdir(parents=True, exist_ok=True)
        (share / rel).write_text(text)
    (share / "spinner_interfaces" / "msg").mkdir(parents=True)
    for msg in (REPO / "spinner_interfaces" / "msg").glob("SpinnerState*.msg"):
        (share / "spinner_interfaces" / "msg" / msg.name).write_text(msg.read_text())
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("AMENT_PREFIX_PATH", str(prefix))
        return message_definition(STATE_TYPE)


def _state_cdr(store, stamp_ns: int, frame: int, source: str, thetas, omegas, statuses=(0, 0),
               resets=(False, False)) -> bytes:
    t = store.types
    header = t["std_msgs/msg/Header"](
        stamp=t["builtin_interfaces/msg/Time"](sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000),
        frame_id="camera")
    spinners = [
        t["spinner_interfaces/msg/SpinnerState"](
            id=k + 1, position_mm=t["geometry_msgs/msg/Point"](x=-14.0 + 28.0 * k, y=0.0, z=0.0),
            theta_rad=float(thetas[k]), omega_rad_s=float(omegas[k]), quality=1.0, status=statuses[k],
            unwrap_reset=resets[k], design="main", chirality=1)
        for k in (0, 1)
    ]
    msg = t[STATE_TYPE](header=header, frame_index=frame, source=source, spinners=spinners)
    return bytes(store.serialize_cdr(msg, STATE_TYPE))


def _write_session(session: Path, schema: str, *, reset_at: int | None = None, lost_at: int | None = None,
                   noise_rad: float = 0.005, chunk_size_bytes: int = 768 * 1024,
                   zero_start: bool = False, garbage_at: tuple[int, ...] = ()) -> np.ndarray:
    """A `spinner-lab run`-style session of an anti-phase pair; returns the true angles (T, 2)."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(schema, STATE_TYPE))
    t, truth = _synthetic("anti-phase")
    truth = truth + np.array([0.3, 0.3 + 2 * math.pi / 3])  # the model's absolute angles (same phi mod 2 pi/3)
    omega = np.gradient(truth, t, axis=0)
    rng = np.random.default_rng(7)
    # the tracker's absolute angle (outline reference) is known modulo a third of a turn
    tracked = truth + np.array([0.0, -2 * math.pi / 3]) + rng.normal(0.0, noise_rad, truth.shape)
    if zero_start:  # theta_reference first_frame: both start at 0
        tracked -= tracked[0]
    resets = np.zeros(truth.shape, bool)
    if reset_at is not None:  # spinner 2's angle restarts a third of a turn off
        tracked[reset_at:, 1] -= 2 * math.pi / 3
        resets[reset_at, 1] = True
    session.mkdir()
    (session / "run.yaml").write_text(yaml.safe_dump({"spinners": [{"free_speed_rad_s": OMEGA}] * 2}))
    qos = (QosProfile(),)
    t0 = 1_700_000_000_000_000_000
    with SessionWriter(session / "bag", chunk_size_bytes=chunk_size_bytes) as w:
        w.add_topic(TopicInfo("/spinners/state", STATE_TYPE, qos), schema)
        w.add_topic(TopicInfo("/sim/ground_truth", STATE_TYPE, qos), schema)
        for k in range(t.size):
            stamp = t0 + round(t[k] * 1e9)
            statuses = (3, 0) if k == lost_at else (0, 0)
            if k in garbage_at:  # a message that is not a SpinnerStateArray
                w.write("/spinners/state", b"\x00\x01\x00\x00garbage", stamp + 2000, stamp)
                continue
            w.write("/sim/ground_truth", _state_cdr(store, stamp, k, "sim_ground_truth", truth[k], omega[k]),
                    stamp + 1000, stamp)
            w.write("/spinners/state", _state_cdr(store, stamp, k, "tracker", tracked[k], omega[k], statuses,
                                                  tuple(resets[k])), stamp + 2000, stamp)
    return truth


def test_session_is_analysed_end_to_end(tmp_path, state_schema):
    session = tmp_path / "session"
    truth = _write_session(session, state_schema)
    result = analyze_session(session, out_dir=session / "analysis")
    (p,) = result.pairs
    assert p.mode == "anti-phase"
    assert p.mean_phase_rad == pytest.approx(ANTI_PHASE_RAD, abs=0.05)
    assert p.n_samples == truth.shape[0]
    assert result.truth is not None and result.truth.mode == "anti-phase"
    assert result.tracking is not None
    assert result.tracking.t_s.size == truth.shape[0]
    assert all(0.003 < r < 0.008 for r in result.tracking.rms_rad)  # the 5 mrad noise put in
    assert result.tracking.branch_slips == (0, 0)
    names = {f.name for f in result.files}
    assert {"phase.csv", "phase_difference.png", "speeds_and_phase.png", "tracking_error.csv",
                    "tracking_error.png", "summary.yaml"} <= names
    assert all(f.stat().st_size > 0 for f in result.files)
    summary = yaml.safe_load((session / "analysis" / "summary.yaml").read_text())
    assert summary["mode"] == "anti-phase"
    assert summary["tracking_error"]["paired_samples"] == truth.shape[0]


@pytest.mark.parametrize("which", ["bag", "mcap"])
def test_bag_directory_and_bare_mcap_are_accepted(tmp_path, state_schema, which):
    session = tmp_path / "session"
    _write_session(session, state_schema)
    path = session / "bag" if which == "bag" else next((session / "bag").glob("*.mcap"))
    assert analyze_session(path, tmp_path / "out", plots=False).mode == "anti-phase"


def test_unwrap_reset_and_lost_sample_are_handled(tmp_path, state_schema):
    session = tmp_path / "session"
    truth = _write_session(session, state_schema, reset_at=300, lost_at=100)
    result = analyze_session(session, tmp_path / "out", plots=False)
    (p,) = result.pairs
    assert p.mode == "anti-phase"
    assert p.n_samples == truth.shape[0] - 1
    assert any("LOST" in w for w in result.warnings)
    assert any("unwrap reset" in w for w in result.warnings)
    table = np.genfromtxt(tmp_path / "out" / "phase.csv", delimiter=",", names=True)
    assert np.max(np.abs(np.diff(table["phi_rad"]))) < 0.2  # no 2 pi/3 jump left


def test_angles_zeroed_at_the_first_frame_are_warned_about(tmp_path, state_schema):
    session = tmp_path / "session"
    _write_session(session, state_schema, zero_start=True)
    result = analyze_session(session, tmp_path / "out", plots=False)
    assert any("first frame" in w for w in result.warnings)
    assert result.tracking is not None and result.tracking.rms_rad[0] < 0.01


def test_undecodable_messages_are_skipped_with_a_warning(tmp_path, state_schema):
    session = tmp_path / "session"
    truth = _write_session(session, state_schema, garbage_at=(10, 20, 30))
    result = analyze_session(session, tmp_path / "out", plots=False)
    assert result.pairs[0].n_samples == truth.shape[0] - 3
    assert any("3 message(s) could not be decoded" in w for w in result.warnings)


def test_truncated_session_gives_what_is_recoverable(tmp_path, state_schema):
    session = tmp_path / "session"
    truth = _write_session(session, state_schema, chunk_size_bytes=4096)
    (mcap,) = (session / "bag").glob("*.mcap")
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) * 6 // 10])
    (session / "bag" / "metadata.yaml").unlink()
    result = analyze_session(session, tmp_path / "out", plots=False)
    (p,) = result.pairs
    assert 0.3 * truth.shape[0] < p.n_samples < truth.shape[0]
    assert result.warnings


def test_empty_and_corrupt_input_give_clear_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match="no recording here"):
        analyze_session(tmp_path / "empty", tmp_path / "out")
    with pytest.raises(ValueError, match="no such file"):
        analyze_session(tmp_path / "missing", tmp_path / "out")
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    with pytest.raises(ValueError, match="spinners/state"):
        analyze_session(garbage, tmp_path / "out")
    empty_csv = tmp_path / "empty.csv"
    empty_csv.write_text("")
    with pytest.raises(ValueError, match=r"empty\.csv: .*empty"):
        analyze_session(empty_csv, tmp_path / "out")
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("a,b\n1,2\n3,4\n")
    with pytest.raises(ValueError, match="theta_1_rad"):
        analyze_session(wrong, tmp_path / "out")
    short = tmp_path / "short.csv"
    short.write_text("0,1,2\n0.1,0.2,0.3\n")
    with pytest.raises(ValueError, match="at least 4"):
        analyze_session(short, tmp_path / "out")


def test_session_without_state_topic_names_what_it_found(tmp_path):
    from session_fixtures import write_session

    write_session(tmp_path / "bag", n=3)
    with pytest.raises(ValueError, match=r"no spinners/state topic.*chatter"):
        analyze_session(tmp_path / "bag", tmp_path / "out")


# ----------------------------------------------------------------------------- the verb
def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    AnalyzeVerb().add_arguments(parser)
    return AnalyzeVerb().main(parser.parse_args(argv))


def test_analyze_verb_prints_classification_then_out_dir(tmp_path, capsys):
    t, theta = _synthetic("drift")
    _write_trajectory(tmp_path / "traj.csv", t, theta)
    assert _run([str(tmp_path / "traj.csv"), "--out", str(tmp_path / "out")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert "drift" in lines[0]
    assert lines[-1] == str(tmp_path / "out")
    assert (tmp_path / "out" / "phase_difference.png").stat().st_size > 0


def test_analyze_verb_pair_option_picks_the_spinners(tmp_path, capsys):
    t, in_phase = _synthetic("in-phase")
    _, drift = _synthetic("drift")
    theta = np.column_stack([in_phase, drift[:, 1]])  # spinners 1, 2 in phase; 3 drifts against 1
    omega = np.gradient(theta, t, axis=0)
    header = "t_s," + ",".join(f"theta_{k}_rad" for k in (1, 2, 3)) + "," + ",".join(
        f"omega_{k}_rad_s" for k in (1, 2, 3))
    np.savetxt(tmp_path / "three.csv", np.column_stack([t, theta, omega]), delimiter=",", header=header,
               comments="", fmt="%.17g")
    assert _run([str(tmp_path / "three.csv"), "--pair", "1,3", "--out", str(tmp_path / "a")]) == 0
    assert ": drift," in capsys.readouterr().out
    assert analyze_session(tmp_path / "three.csv", tmp_path / "b", plots=False).mode == "in-phase"
    with pytest.raises(ValueError, match="theta_4_rad"):
        analyze_session(tmp_path / "three.csv", tmp_path / "c", plots=False, pair=(1, 4))
    with pytest.raises(SystemExit):
        _run([str(tmp_path / "three.csv"), "--pair", "2,2"])


def test_analyze_verb_reads_an_authors_csv(tmp_path, capsys):
    path = DATA / "NonIdenticalTrials" / "phaselock_phase_raw.csv"
    assert _run([str(path), "--authors-data", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "anti-phase" in out and "window 130 samples" in out


def test_analyze_verb_reports_bad_input_as_cli_error(tmp_path):
    from spinner_common.verbs import CliError

    with pytest.raises(CliError, match="no such file"):
        _run([str(tmp_path / "nothing"), "--out", str(tmp_path / "out")])
    with pytest.raises(CliError, match="give a session"):
        _run([])
