"""The lock of a session being written: recover refuses a live writer's session, accepts a dead one's."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import pytest
import yaml
from session_fixtures import STRING, string_cdr, topic
from spinner_common.verbs import run_verb
from spinner_lab.session import SessionWriter, format_info, recover, session_info
from spinner_lab.session.lock import DEAD, UNKNOWN, SessionLockedError, WriterLock, read_lock
from spinner_lab.session.paths import LOCK_FILENAME
from spinner_lab.session_cli import RecoverVerb


def _writing(bag):
    w = SessionWriter(bag)
    w.add_topic(topic("/chatter", STRING))
    w.write("/chatter", string_cdr("m0"), 1000, 1000)
    w.flush()
    return w


def _set_lock(bag, lock: WriterLock) -> None:
    (bag / LOCK_FILENAME).write_text(yaml.safe_dump(dataclasses.asdict(lock)))


def test_writer_holds_a_lock_naming_this_process_until_it_closes(tmp_path):
    bag = tmp_path / "s"
    w = _writing(bag)
    lock = read_lock(bag)
    assert lock.pid == os.getpid() and lock.state() == "alive"
    w.close()
    assert not (bag / LOCK_FILENAME).exists()


def test_recover_refuses_a_session_whose_writer_is_alive(tmp_path, capsys):
    bag = tmp_path / "s"
    w = _writing(bag)
    with pytest.raises(SessionLockedError, match=f"still being recorded by pid {os.getpid()}"):
        recover(bag)
    assert run_verb(RecoverVerb, [str(bag)]) == 2
    assert f"kill -INT {os.getpid()}" in capsys.readouterr().err
    assert not (bag / "metadata.yaml").exists() and list(bag.glob("*.damaged")) == []
    assert f"Recording:   now, by pid {os.getpid()}" in format_info(session_info(bag))
    w.close()
    assert "Recording:" not in format_info(session_info(bag))


def test_recover_accepts_a_dead_writers_lock_and_removes_it(tmp_path):
    bag = tmp_path / "s"
    w = _writing(bag)
    w.abandon()
    child = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    dead = dataclasses.replace(WriterLock.of_this_process(), pid=int(child.stdout))
    _set_lock(bag, dead)
    result = recover(bag)
    assert result.rewritten == ["s_0.mcap"] and result.metadata.message_count == 1
    assert any("no longer running; lock removed" in w for w in result.warnings)
    assert not (bag / LOCK_FILENAME).exists()


def test_a_reused_pid_or_another_boot_is_a_dead_writer_another_host_is_unknown():
    me = WriterLock.of_this_process()
    assert dataclasses.replace(me, start_ticks=me.start_ticks + 1).state() == DEAD  # pid reused since
    assert dataclasses.replace(me, boot_id="another-boot").state() == DEAD
    assert dataclasses.replace(me, host=me.host + "-elsewhere").state() == UNKNOWN


def test_a_lock_from_another_host_is_refused_with_what_to_do(tmp_path):
    bag = tmp_path / "s"
    w = _writing(bag)
    w.abandon()
    _set_lock(bag, dataclasses.replace(WriterLock.of_this_process(), host="rig-pc"))
    with pytest.raises(SessionLockedError, match=f"another host.*rig-pc.*delete {bag / LOCK_FILENAME}"):
        recover(bag)
