"""The lockstep rules (sim_drake.lockstep) on their own, without ROS: who holds a boundary."""

import math

import pytest

from sim_drake.lockstep import Hold, Lockstep, LockstepConfig

MS = 1_000_000
PERIOD = 50 * MS


def _lockstep(n: int = 3, **kwargs: float) -> Lockstep:
    """A lockstep of ``n`` robots with a 50 ms period and a 0.5 s command timeout."""
    return Lockstep(n, LockstepConfig(period_ns=PERIOD, command_timeout_ns=500 * MS, **kwargs))


def test_first_boundary_is_held_by_every_robot_until_each_answers() -> None:
    """Before the start every robot holds; answers remove robots one by one."""
    ls = _lockstep()
    held = ls.holders(PERIOD)
    assert held == {0: Hold.START, 1: Hold.START, 2: Hold.START}
    assert ls.accept(1, PERIOD, 0.2, 0.0)
    assert ls.pending(PERIOD, held) == [0, 2]


def test_start_is_unbounded_until_the_first_answer_then_start_timeout() -> None:
    """The start waits for the first robot without a bound, then ``start_timeout`` for the rest."""
    ls = _lockstep(start_timeout=2.0)
    assert ls.deadline(Hold.START, arrived=10.0, first_answer=None) == math.inf
    assert ls.deadline(Hold.START, arrived=10.0, first_answer=30.0) == 32.0


def test_a_moving_robot_holds_until_its_command_times_out() -> None:
    """A nonzero command holds every later boundary within the command timeout."""
    ls = _lockstep(1)
    ls.started = True
    ls.accept(0, 10 * PERIOD, 0.5, 0.1)
    assert ls.holders(11 * PERIOD) == {0: Hold.COMMANDING}
    assert ls.holders(20 * PERIOD) == {0: Hold.COMMANDING}  # 0.5 s old: still within
    assert ls.holders(21 * PERIOD) == {}
    assert ls.deadline(Hold.COMMANDING, arrived=5.0, first_answer=None) == 6.0


def test_a_stopped_robot_holds_only_the_next_boundary_for_the_grace() -> None:
    """After a zero command the robot holds one boundary (the next goal's start), then is idle."""
    ls = _lockstep(1, idle_grace=0.3)
    ls.started = True
    ls.accept(0, 10 * PERIOD, 0.0, 0.0)
    assert ls.holders(11 * PERIOD) == {0: Hold.STOPPED}
    assert ls.deadline(Hold.STOPPED, arrived=5.0, first_answer=None) == pytest.approx(5.3)
    assert ls.holders(12 * PERIOD) == {}


def test_an_answered_boundary_is_not_held_and_a_robot_never_commanding_is_idle() -> None:
    """A robot that answered ``B`` is not pending; a robot without commands does not hold."""
    ls = _lockstep(2)
    ls.started = True
    ls.accept(0, 11 * PERIOD, 0.3, 0.0)
    assert ls.holders(11 * PERIOD) == {}


def test_the_first_answer_of_a_boundary_wins_over_a_later_same_stamp_command() -> None:
    """A hold-still zero stamped like the tick's command does not replace it; newer ones do."""
    ls = _lockstep(1)
    assert ls.accept(0, PERIOD, 0.4, 0.2)
    assert not ls.accept(0, PERIOD, 0.0, 0.0)
    assert not ls.accept(0, PERIOD - MS, 0.0, 0.0)
    assert not ls.zero[0]
    assert ls.accept(0, 2 * PERIOD, 0.0, 0.0)
    assert ls.zero[0]


def test_give_up_counts_misses_of_commanding_robots_only() -> None:
    """Only a commanding robot that did not answer is a miss; stopped and start holders are not."""
    ls = _lockstep(3)
    held = {0: Hold.COMMANDING, 1: Hold.STOPPED, 2: Hold.START}
    assert ls.give_up([0, 1, 2], held) == 1
    assert ls.misses.tolist() == [1, 0, 0]


def test_a_robot_that_missed_holds_nothing_until_it_answers_again() -> None:
    """A dead server costs one wait: after its miss the robot is idle until it commands again."""
    ls = _lockstep(1)
    ls.started = True
    ls.accept(0, 10 * PERIOD, 0.5, 0.0)
    held = ls.holders(11 * PERIOD)
    assert ls.give_up([0], held) == 1
    assert ls.holders(12 * PERIOD) == {}
    ls.accept(0, 12 * PERIOD, 0.5, 0.0)
    assert ls.holders(13 * PERIOD) == {0: Hold.COMMANDING}


@pytest.mark.parametrize("name", ["timeout", "idle_grace", "start_timeout"])
def test_bounds_must_be_positive_and_finite(name: str) -> None:
    """Each wall bound is checked, and the message names the sim parameter."""
    with pytest.raises(ValueError, match=f"lockstep_{name}"):
        LockstepConfig(period_ns=PERIOD, command_timeout_ns=PERIOD, **{name: 0.0})
    with pytest.raises(ValueError, match=f"lockstep_{name}"):
        LockstepConfig(period_ns=PERIOD, command_timeout_ns=PERIOD, **{name: math.inf})


def _parameters(**changes: object) -> dict[str, object]:
    """The sim node's default parameters with ``changes`` (for ``node._sim_config``)."""
    from sim_drake.node import DrakeSimNode

    defaults = DrakeSimNode._parameter_defaults()
    return {**defaults, **changes}


def test_node_parameters_of_lockstep_and_clock_publication_are_checked() -> None:
    """Out-of-range lockstep bounds and a /clock rate that skips odometry ticks are refused."""
    from sim_drake.node import _sim_config

    _sim_config(_parameters(clock_publish_rate=20.0))  # the control boundaries: valid
    with pytest.raises(ValueError, match="lockstep_timeout must be positive"):
        _sim_config(_parameters(lockstep_timeout=0.0))
    with pytest.raises(ValueError, match="clock_publish_rate must divide clock_rate"):
        _sim_config(_parameters(clock_publish_rate=10.0))  # would skip every other odometry tick
    with pytest.raises(ValueError, match="clock_publish_rate must divide clock_rate"):
        _sim_config(_parameters(clock_publish_rate=30.0))
    with pytest.raises(ValueError, match="clock_publish_rate must be >= 0"):
        _sim_config(_parameters(clock_publish_rate=-1.0))
