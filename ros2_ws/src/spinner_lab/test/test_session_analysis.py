"""Analysis of recorded sessions and of the project's tables (simulate and track CSVs), and the verb."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from spinner_common.phase import ANTI_PHASE_RAD, fold_phase, trailing_mean
from spinner_lab.analysis.analyze import analyze_session
from spinner_lab.analysis.authors_data import (
    bundled_data_dir,
)
from spinner_lab.analyze_cli import AnalyzeVerb
from spinner_lab.run_cli import _write_session_description as write_session_description
from spinner_lab.run_config import from_dict
from spinner_lab.session import QosProfile, SessionWriter, TopicInfo
from spinner_lab.session.schema import message_definition
from spinner_sim.render import CameraModel, FrameRenderer, SceneStyle, SpinnerPose, write_frames
from spinner_tracker.cli import TrackVerb

DATA = bundled_data_dir()
REPO = Path(__file__).resolve().parents[4]
STATE_TYPE = "spinner_interfaces/msg/SpinnerStateArray"
FPS = 3.0
OMEGA = 0.19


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


def test_a_track_csv_of_rendered_frames_is_analysed_like_their_ground_truth(tmp_path, capsys):
    """Frames drawn by the model's renderer, tracked by `spinner-lab track`, analysed by `spinner-lab analyze`."""
    fps, omega = 3.0, 0.5  # faster than the real spinners: two revolutions in 80 frames
    t = np.arange(80) / fps
    phi = ANTI_PHASE_RAD + 0.5 * np.exp(-t / 8.0)  # relaxing into anti-phase
    theta = np.column_stack([omega * t, omega * t + phi])
    renderer = FrameRenderer(CameraModel(width_px=576, height_px=240, px_per_mm=12.0), SceneStyle(seed=3))
    write_frames(tmp_path / "frames", renderer, t, lambda ts: [
        SpinnerPose("main", 1, (x, 0.0), float(np.interp(ts, t, theta[:, k]))) for k, x in enumerate((-14.0, 14.0))],
        ground_truth_csv=tmp_path / "ground_truth.csv")
    (tmp_path / "frames" / "frame_000040.png").write_bytes(b"\x89PNG broken")  # one unreadable frame: COASTING
    (tmp_path / "tracker.yaml").write_text(f"initial_theta_rad: [{float(theta[0, 0])!r}, {float(theta[0, 1])!r}]\n")
    track = tmp_path / "track.csv"
    _verb(TrackVerb, [str(tmp_path / "frames"), "--fps", str(fps), "--config", str(tmp_path / "tracker.yaml"),
                      "--out", str(track)])
    capsys.readouterr()
    assert _run([str(track), "--out", str(tmp_path / "out")]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("track: anti-phase") and lines[-1] == str(tmp_path / "out")
    summary = yaml.safe_load((tmp_path / "out" / "summary.yaml").read_text())
    assert summary["kind"] == "long-table-csv" and summary["pairs"][0]["n_samples"] == t.size
    assert any("COASTING" in w for w in summary["warnings"])
    table = np.genfromtxt(tmp_path / "out" / "phase.csv", delimiter=",", names=True)
    np.testing.assert_allclose(table["phi_rad"], phi, atol=0.005)  # the tracker's angles, to 5 mrad
    truth = analyze_session(tmp_path / "ground_truth.csv", tmp_path / "truth", plots=False).pairs[0]
    assert truth.mode == "anti-phase"
    assert summary["pairs"][0]["mean_phase_rad"] == pytest.approx(truth.mean_phase_rad, abs=0.005)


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
                   zero_start: bool = False, garbage_at: tuple[int, ...] = (), kind: str = "anti-phase",
                   free_speed_rad_s: float = OMEGA) -> np.ndarray:
    """A `spinner-lab run` session (its run.yaml written by the run's own writer) of a pair locking as
    ``kind`` says; returns the true angles (T, 2)."""
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(schema, STATE_TYPE))
    t, truth = _synthetic(kind)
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
    write_session_description(session, from_dict({"spinners": [
        {"position_mm": [-14.0, 0.0], "free_speed_rad_s": free_speed_rad_s},
        {"position_mm": [14.0, 0.0], "free_speed_rad_s": free_speed_rad_s}]}))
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


def test_the_free_speed_of_the_run_description_sets_the_window_of_a_stopped_pair(tmp_path, state_schema):
    session = tmp_path / "session"
    _write_session(session, state_schema, kind="amplitude-death", free_speed_rad_s=0.3)
    (p,) = analyze_session(session, tmp_path / "out", plots=False).pairs
    assert p.mode == "amplitude-death"
    assert p.window_samples == round(2 * math.pi / 0.3 * FPS)  # one revolution at the run's free speed
    assert yaml.safe_load((tmp_path / "out" / "summary.yaml").read_text())["pairs"][0]["free_speed_rad_s"] == 0.3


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
def _verb(verb: type, argv: list[str]) -> int:
    parser = argparse.ArgumentParser()
    verb().add_arguments(parser)
    return verb().main(parser.parse_args(argv))


def _run(argv: list[str]) -> int:
    return _verb(AnalyzeVerb, argv)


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
