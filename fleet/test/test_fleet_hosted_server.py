"""Unit tests of the hosted GP2 server's pure helpers (no DDS): the throttle before the logger."""

import pytest

from fleet.ros.hosted_server import Throttle


def test_throttle_first_call_is_due_then_one_per_period() -> None:
    """The first call logs; later calls log once the period has passed since the last due call."""
    throttle = Throttle(1.0)
    calls = [100.0, 100.2, 100.99, 101.0, 101.5, 102.1, 102.2, 103.1]
    assert [throttle.due(t) for t in calls] == [True, False, False, True, False, True, False, True]
    assert throttle.last == pytest.approx(103.1)


def test_throttle_is_per_instance_and_restarts_from_the_due_call() -> None:
    """Two lines do not share a period; a long gap restarts it from the call that logged."""
    position, orientation = Throttle(5.0), Throttle(5.0)
    assert position.due(0.0) and orientation.due(3.0)
    assert not position.due(4.9) and position.due(5.0)
    assert not orientation.due(7.9) and orientation.due(8.0)
    assert position.due(60.0) and not position.due(64.0) and position.due(65.0)
