"""A node refuses a bad start-up configuration cleanly: a "bad configuration" line, exit code 2, no traceback."""

from __future__ import annotations

import pytest
import yaml
from rosproc import start_node

pytestmark = pytest.mark.integration


def _refused(node) -> str:
    _, err = node.communicate(timeout=60)
    assert node.returncode == 2, err
    assert "bad configuration" in err and "Traceback" not in err, err
    return err


def test_a_malformed_injection_is_a_bad_configuration():
    err = _refused(start_node("shaker_bridge", "shaker_node", "-p", "inject:=[accel_loss]"))
    assert "expected NAME@SECONDS" in err


def test_a_value_outside_the_declared_range_is_a_bad_configuration():
    err = _refused(start_node("shaker_bridge", "shaker_node", "-p", "gamma_g:=6.0"))
    assert "gamma_g = 6.0 is outside its range [0.0, 5.0]" in err


def test_a_parameter_file_naming_an_undeclared_parameter_is_a_bad_configuration(tmp_path):
    params = tmp_path / "tracker.yaml"
    params.write_text(yaml.safe_dump({"tracker": {"ros__parameters": {"input": "topic", "queue_depth": 5}}}))
    err = _refused(start_node("spinner_tracker", "tracker_node", "-r", "__node:=tracker", "--params-file", str(params)))
    assert "has no parameter(s) input" in err
