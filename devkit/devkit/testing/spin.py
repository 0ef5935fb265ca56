"""Bounded waits of the tests: spin an executor or poll until a condition holds.

Every wait of a test is bounded by a wall-clock timeout and returns the final value of its
condition, so the caller asserts on it with its own message.
"""

import time
from collections.abc import Callable

from rclpy.executors import Executor


def wait_until(
    predicate: Callable[[], bool],
    timeout: float,
    step: Callable[[], None],
    give_up: Callable[[], bool] = lambda: False,
) -> bool:
    """Call ``step()`` until ``predicate()`` holds, ``timeout`` passes or ``give_up()`` holds.

    Args:
        predicate: The condition, checked before every step.
        timeout: Wall seconds before the wait ends.
        step: One bounded unit of waiting (an executor's ``spin_once``, a short sleep).
        give_up: Ends the wait early, e.g. once the process the test waits on has exited.

    Returns:
        ``predicate()`` when the wait ends.
    """
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if give_up():
            return predicate()
        step()
    return predicate()


def spin_until(
    executor: Executor, predicate: Callable[[], bool], timeout: float, period: float = 0.05
) -> bool:
    """Spin ``executor`` until ``predicate()`` holds or ``timeout`` wall seconds pass.

    Args:
        executor: The executor whose nodes' callbacks the condition depends on.
        predicate: The condition.
        timeout: Wall seconds before the wait ends.
        period: Longest wait for one callback (s).

    Returns:
        ``predicate()`` when the wait ends.
    """
    return wait_until(predicate, timeout, lambda: executor.spin_once(timeout_sec=period))
