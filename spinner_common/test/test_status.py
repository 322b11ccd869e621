"""The ROS-free status codes equal the message constants they name."""


from spinner_common.status import ShakerControlState, SpinnerStatus


def test_spinner_status_matches_message_constants():
    from spinner_interfaces.msg import SpinnerState

    for s in SpinnerStatus:
        assert getattr(SpinnerState, f"STATUS_{s.name}") == s.value


def test_shaker_state_matches_message_constants():
    from spinner_interfaces.msg import ShakerState

    for s in ShakerControlState:
        assert getattr(ShakerState, f"STATE_{s.name}") == s.value
