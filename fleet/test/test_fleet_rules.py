"""Unit tests of the ROS-free runtime rules: server silence, capacity, domain conflicts, lock."""

import os
import subprocess
import sys

import pytest

from fleet.domain import free_domain, lock_domain
from fleet.rules import (
    DomainView,
    GraphNode,
    ServerSilence,
    capacity_problem,
    capacity_warning,
    domain_conflicts,
    robot_limit,
)


def _run(watch: ServerSilence, wall: float, ros: float, until: float, rtf: float) -> tuple:
    """Advance a watch in 0.1 s wall steps with no sign of life until it is lost or ``until``.

    Args:
        watch: The watch.
        wall: Start wall time.
        ros: Start ROS time.
        until: Last wall time.
        rtf: ROS seconds per wall second (0 = paused clock).

    Returns:
        ``(verdict, wall time of the verdict, probes sent)``.
    """
    probes = 0
    t = wall
    while t <= until:
        verdict, _ = watch.check(t, ros + (t - wall) * rtf)
        probes += verdict == "probe"
        if verdict == "lost":
            return verdict, t, probes
        t = round(t + 0.1, 6)
    return "ok", t, probes


def test_dead_server_is_lost_after_the_threshold_on_both_clocks() -> None:
    """A silent server under a running clock is lost 2 s (wall) after its last sign of life."""
    for rtf in (1.0, 5.0):
        watch = ServerSilence(threshold=2.0)
        watch.reset(100.0, 50.0)
        verdict, at, probes = _run(watch, 100.0, 50.0, 130.0, rtf)
        assert verdict == "lost" and at == pytest.approx(102.0, abs=0.11), (rtf, at)
        assert probes >= 2  # it was probed while feedback was overdue
    # A slow clock (RTF 0.25): lost only once 2 s of ROS time passed too, i.e. 8 s of wall time.
    watch = ServerSilence(threshold=2.0)
    watch.reset(0.0, 10.0)
    assert _run(watch, 0.0, 10.0, 60.0, 0.25)[1] == pytest.approx(8.0, abs=0.11)


def test_paused_clock_is_not_a_dead_server() -> None:
    """With ROS time stopped a silent server is lost only after the long stalled bound."""
    watch = ServerSilence(threshold=2.0, stalled_bound=30.0)
    watch.reset(0.0, 10.0)
    verdict, at, _ = _run(watch, 0.0, 10.0, 60.0, 0.0)
    assert verdict == "lost" and at == pytest.approx(30.0, abs=0.11)
    # A paused clock whose server answers the probes is never lost.
    watch = ServerSilence(threshold=2.0, stalled_bound=30.0)
    watch.reset(0.0, 10.0)
    for step in range(1, 1200):
        t = step * 0.1
        verdict, _ = watch.check(t, 10.0)
        assert verdict != "lost", t
        if verdict == "probe":
            watch.answered()  # a live server answers at once


def test_feedback_keeps_the_server_alive_and_a_starved_runner_does_not_blame_it() -> None:
    """Regular feedback never triggers probes; a 10 s gap of the runner itself counts 0.3 s."""
    watch = ServerSilence(threshold=2.0)
    watch.reset(0.0, 0.0)
    for step in range(1, 200):
        t = step * 0.1
        assert watch.check(t, t) == ("ok", "")
        if step % 5 == 0:
            watch.feedback(t)  # 2 Hz
    assert watch.check(30.0, 30.0)[0] == "ok"  # the runner stalled 10 s: counts max_step only


def test_unknown_ros_time_starts_counting_when_the_clock_appears() -> None:
    """A goal accepted before any /clock counts ROS silence from the first clock only."""
    watch = ServerSilence(threshold=2.0)
    watch.reset(0.0, 0.0)
    assert _run(watch, 0.0, 0.0, 5.0, 0.0)[0] == "ok"  # ROS time 0 all along: not lost
    verdict, _ = watch.check(5.1, 1000.0)
    assert verdict != "lost"  # the first clock is the reference, not time zero


def test_capacity_limit_and_warning() -> None:
    """Above ROBOTS_PER_CORE per core a bring-up is refused, naming the override."""
    assert robot_limit(2) == 20 and robot_limit(0) == 10
    assert capacity_problem(20, 20) is None and capacity_problem(500, 0) is None
    problem = capacity_problem(500, 20)
    assert problem and "500 robots" in problem and "--max-robots 500" in problem
    assert capacity_warning(10, 20, 1.0) is None
    assert "slower than requested" in capacity_warning(10, 20, 5.0)


def _n(name: str, answered: bool = True) -> GraphNode:
    """A graph node.

    Args:
        name: Name.
        answered: Whether it answered.

    Returns:
        The node.
    """
    return GraphNode(name, answered)


def test_domain_conflicts() -> None:
    """What conflicts depends on what the run starts; silent entities are waited for."""
    empty = DomainView()
    assert domain_conflicts(empty, own_sim=True, own_servers=True, namespaces=["/r1"]) == ([], [])
    sim = DomainView(clock_publishers=[_n("/drake_sim")], servers=[_n("/r9")])
    conflicts, _ = domain_conflicts(sim, own_sim=True, own_servers=True, namespaces=["/r1"])
    assert len(conflicts) == 2 and "/clock publisher /drake_sim" in conflicts[0]
    # `fleet runner` attaches to the sim and the servers on purpose.
    assert domain_conflicts(sim, own_sim=False, own_servers=False, namespaces=["/r9"]) == ([], [])
    # Own servers but an existing sim: only servers in the mission's namespaces conflict.
    conflicts, _ = domain_conflicts(sim, own_sim=False, own_servers=True, namespaces=["/r9"])
    assert conflicts == ["navigate_to_goal server in namespace /r9"]
    assert domain_conflicts(sim, own_sim=False, own_servers=True, namespaces=["/r1"]) == ([], [])
    runner = DomainView(runners=[_n("/fleet_runner")])
    assert domain_conflicts(runner, own_sim=False, own_servers=False, namespaces=[])[0]
    # A silent runner: waited for, unless the host's runner lock says it died.
    ghost = DomainView(runners=[_n("/fleet_runner", answered=False)])
    assert domain_conflicts(ghost, own_sim=False, own_servers=False, namespaces=[]) == (
        [],
        ["mission runner /fleet_runner"],
    )
    assert domain_conflicts(
        ghost, own_sim=False, own_servers=False, namespaces=[], runner_lock_free=True
    ) == ([], [])
    stale_sim = DomainView(clock_publishers=[_n("/drake_sim", answered=False)])
    assert domain_conflicts(stale_sim, own_sim=True, own_servers=True, namespaces=[])[1]


def test_domain_lock_is_exclusive_and_released_when_the_holder_dies(
    monkeypatch: pytest.MonkeyPatch, tmp_path: object
) -> None:
    """A second lock of a held domain fails naming the holder; a killed holder frees it."""
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    first = lock_domain(7, {"mission": "a"})
    assert first.held
    second = lock_domain(7, {"mission": "b"})
    assert not second.held and second.holder["pid"] == os.getpid()
    assert second.holder["mission"] == "a"
    assert free_domain(7, start=7) != 7
    first.release()
    code = "from fleet.domain import lock_domain; import os, time; l = lock_domain(7, {}); "
    code += "print(l.held, flush=True); time.sleep(60)"
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "TMPDIR": str(tmp_path)})  # fmt: skip
    try:
        assert child.stdout.readline().strip() == "True"
        assert not lock_domain(7, {}).held
        child.kill()
        child.wait(5)
        again = lock_domain(7, {"mission": "c"})
        assert again.held and again.previous["pid"] == child.pid
        again.release()
    finally:
        if child.poll() is None:
            child.kill()
