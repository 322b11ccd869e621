"""One resolver for session paths: a run's session directory, its bag directory or a .mcap file."""

from __future__ import annotations

import pytest
from session_fixtures import STRING, string_cdr, topic, write_session
from spinner_common.verbs import run_verb
from spinner_lab.session import SessionReader, SessionWriter
from spinner_lab.session.paths import resolve_bag
from spinner_lab.session_cli import InfoVerb, RecoverVerb


def _run_session(tmp_path):
    """The layout `spinner-lab run` writes: SESSION/run.yaml and SESSION/bag/bag_0.mcap."""
    session = tmp_path / "20260101_run"
    write_session(session / "bag", n=4)
    (session / "run.yaml").write_text("run: {}\n")
    return session


def test_session_dir_bag_dir_and_mcap_file_resolve_to_the_same_bag(tmp_path):
    session = _run_session(tmp_path)
    bag, run_yaml = session / "bag", session / "run.yaml"
    for path in (session, bag):
        where = resolve_bag(path)
        assert (where.bag, where.bag_dir, where.run_yaml) == (bag, bag, run_yaml)
    where = resolve_bag(bag / "bag_0.mcap")
    assert (where.bag, where.bag_dir, where.run_yaml) == (bag / "bag_0.mcap", bag, run_yaml)
    write_session(session / "old_bag", n=1)  # a second bag beside it: bag/ is the session's
    assert resolve_bag(session).bag == bag
    lone = tmp_path / "copy.mcap"
    lone.write_bytes((bag / "bag_0.mcap").read_bytes())
    where = resolve_bag(lone)
    assert (where.bag, where.bag_dir, where.run_yaml) == (lone, None, None)


def test_missing_and_empty_paths_are_refused_naming_what_is_expected(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"no such session directory, bag directory or \.mcap file"):
        resolve_bag(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ValueError, match=r"no recording here.*run.yaml"):
        resolve_bag(tmp_path / "empty")
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(ValueError, match="not a session"):
        resolve_bag(tmp_path / "notes.txt")


def test_info_and_recover_verbs_accept_every_form_of_a_killed_run_session(tmp_path, capsys):
    session = tmp_path / "killed_run"
    w = SessionWriter(session / "bag", custom_data={"operator": "ada"})
    w.add_topic(topic("/chatter", STRING))
    for i in range(6):
        w.write("/chatter", string_cdr(f"m{i}"), 1000 + i, 1000 + i)
    w.flush()
    w.abandon()  # killed: no footer, no metadata.yaml
    for path in (session, session / "bag", session / "bag" / "bag_0.mcap"):
        assert run_verb(InfoVerb, [str(path)]) == 0
        assert "count=6" in capsys.readouterr().out
    assert run_verb(RecoverVerb, [str(session)]) == 0  # before: "recover needs a session directory"
    out = capsys.readouterr().out
    assert "rewrote: bag_0.mcap; 6 messages in 1 topics" in out and out.strip().endswith(str(session))
    reader = SessionReader(session)
    assert reader.complete and reader.bag_metadata.custom_data["operator"] == "ada"
    assert run_verb(RecoverVerb, [str(session / "bag" / "bag_0.mcap")]) == 0
    assert "rewrote: none" in capsys.readouterr().out
