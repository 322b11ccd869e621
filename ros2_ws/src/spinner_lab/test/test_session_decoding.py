"""SessionReader.decoded_messages: recorded CDR decoded with the definitions the session stores."""

from __future__ import annotations

import numpy as np
import pytest
from session_fixtures import STRING, string_cdr, topic, write_session
from spinner_lab.session import QosProfile, SessionReader, SessionWriter, TopicInfo


def test_decoded_messages_are_the_messages_written(tmp_path):
    written = write_session(tmp_path / "bag", n=5)
    decoded = list(SessionReader(tmp_path / "bag").decoded_messages({"/chatter", "/accel"}))
    assert [m.message.data for m in decoded if m.topic == "/chatter"] == [f"m{i}" for i in range(5)]
    accel = [m for m in decoded if m.topic == "/accel"]
    np.testing.assert_array_equal(accel[2].message.data, np.linspace(0, 1, 16) * 2)
    assert accel[2].type == "std_msgs/msg/Float64MultiArray"
    expected = [(name, log, pub) for name, _, log, pub in written if name != "/camera/image_raw"]
    assert [(m.topic, m.log_time_ns, m.publish_time_ns) for m in decoded] == expected


def test_undecodable_messages_and_undefined_types_are_reported(tmp_path):
    with SessionWriter(tmp_path / "bag") as w:
        w.add_topic(topic("/chatter", STRING))
        w.add_topic(TopicInfo("/odd", "odd_msgs/msg/Odd", (QosProfile(),)), schema_text="")
        for k, data in enumerate((string_cdr("a"), b"\x00\x01", string_cdr("b"))):
            w.write("/chatter", data, 10 + k, 10 + k)
        w.write("/odd", b"\x00\x01\x00\x00", 20, 20)
    reader = SessionReader(tmp_path / "bag")
    assert [m.message.data for m in reader.decoded_messages()] == ["a", "b"]
    assert any("/odd" in w and "no message definition for odd_msgs/msg/Odd" in w for w in reader.warnings)
    assert "/chatter: 1 message(s) could not be decoded and were skipped" in reader.warnings
    with pytest.raises(ValueError, match="/odd: the session holds no message definition"):
        reader.decoded_messages({"/odd"})
