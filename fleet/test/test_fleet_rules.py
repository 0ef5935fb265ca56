"""Unit tests of the ROS-free runtime rules: server silence, capacity, domain conflicts, lock."""

import json
import os
import subprocess
import sys
import time

import pytest
from action_msgs.msg import GoalStatusArray
from rclpy.context import Context
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from fleet.core.rules import (
    DomainView,
    GraphNode,
    Liveness,
    ServerSilence,
    capacity_problem,
    capacity_warning,
    domain_conflicts,
    robot_limit,
    shared_own_names,
)
from fleet.core.states import MissionState, RobotEnd, RobotState
from fleet.ros.domain import free_domain, lock_domain, own_names_shared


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
    code = "from fleet.ros.domain import lock_domain; import os, time; l = lock_domain(7, {}); "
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


def test_state_and_model_modules_import_no_ros() -> None:
    """The state enums, the view, the mission schema and the shared robot model stay ROS-free."""
    code = (
        "import sys, fleet.core.states, fleet.core.rules, fleet.outputs.view, fleet.core.mission, "
        "fleet.core.report, sim_drake.robot_model, sim_drake.robots; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rclpy', 'rcl_interfaces')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_states_serialise_as_their_text() -> None:
    """Enum members are the strings the report, logs and status always showed."""
    assert json.dumps({"s": MissionState.TIMEOUT}) == '{"s": "timeout"}'
    assert f"{RobotState.CANCELING}|{RobotEnd.ABORTED}|{Liveness.LOST}" == "canceling|aborted|lost"


@pytest.mark.parametrize(
    ("clock", "servers", "own_sim", "own_servers", "ready", "conflicts"),
    [
        (0, {"/r1": 1}, True, True, False, []),  # own sim not visible yet
        (1, {"/r1": 0, "/r2": 1}, True, True, False, []),  # a server not visible yet
        (1, {"/r1": 1, "/r2": 1}, True, True, True, []),  # alone on every name: go
        (2, {"/r1": 1}, True, True, True, ["/clock publisher besides this run's sim (2 in all)"]),
        (
            1,
            {"/r1": 2, "": 1},
            True,
            True,
            True,
            ["navigate_to_goal server in namespace /r1 besides this run's (2 in all)"],
        ),
        (1, {"/r1": 2}, True, False, True, []),  # --no-servers: the servers are meant to be shared
        (3, {"/r1": 1}, False, True, True, []),  # --no-sim: an external sim's clock is fine
        (0, {"/r1": 0}, False, False, True, []),  # attach mode: nothing of its own to check
    ],
)
def test_shared_own_names_after_bringup(
    clock: int,
    servers: dict[str, int],
    own_sim: bool,
    own_servers: bool,
    ready: bool,
    conflicts: list[str],
) -> None:
    """After bring-up a second publisher on an own name is a conflict, once the own ones show."""
    assert shared_own_names(clock, servers, own_sim=own_sim, own_servers=own_servers) == (
        ready,
        conflicts,
    )


def test_own_names_shared_counts_the_live_graph(ros_context: Context) -> None:
    """Real publishers on /clock and on a robot's action status topic: a second one conflicts."""
    from devkit.testing.spin import wait_until

    node = Node("own_names_check", context=ros_context)
    others = [Node(f"other_{k}", context=ros_context) for k in range(2)]
    try:
        for other in others:
            other.create_publisher(Clock, "/clock", 1)
            other.create_publisher(GoalStatusArray, "/r1/navigate_to_goal/_action/status", 1)

        def check() -> tuple[bool, list[str]]:
            return own_names_shared(node, own_sim=True, own_servers=True, namespaces=["/r1"])

        assert wait_until(lambda: len(check()[1]) == 2, 10.0, lambda: time.sleep(0.05)), check()
        assert check()[0]
        others[1].destroy_node()
        assert wait_until(lambda: check() == (True, []), 10.0, lambda: time.sleep(0.05)), check()
    finally:
        for n in (node, others[0]):
            n.destroy_node()
