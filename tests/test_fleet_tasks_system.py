"""Tasks with stops, priority and deadline through `fleet serve` on the Drake sim (issue 22).

A test client sends ``fleet_interfaces/DispatchTask`` goals to ``/fleet/dispatch_task`` while the
real GP2 servers drive the simulated robots over Fast DDS. Each test has its own ROS domain, runs
the sim at 5x and asserts robot behaviour on sim time (the sim's ground truth, the servers'
commands and acceptance stamps), the order of goals on the servers, and the task log.
"""

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from action_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from devkit.testing import fleet_system_probe as probe
from devkit.testing.fleet_system_probe import Watch, fleet, log_tail, wait_for
from devkit.testing.fleet_system_probe import robots_mission as _mission
from devkit.testing.spin import spin_until
from fleet.core.mission import load_mission
from fleet.core.tasklog import read_log
from fleet.ros.bringup import Bringup
from fleet.ros.serve import DISPATCH_ACTION
from fleet_interfaces.action import DispatchTask
from fleet_interfaces.msg import Stop

RTF = 5.0


class _TaskClient:
    """Test client of /fleet/dispatch_task (spun from the test's thread)."""

    def __init__(self, context: Context) -> None:
        """One action client and the feedback of every goal sent."""
        self.node = Node("tasks_test_client", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.client = ActionClient(self.node, DispatchTask, DISPATCH_ACTION)
        self.feedback: dict[str, list[Any]] = {}
        self.status: list[DiagnosticArray] = []
        self.node.create_subscription(
            DiagnosticArray, "/fleet_serve/status", self.status.append, 10
        )

    def spin(self, predicate: Any, timeout: float) -> bool:
        """Spin until ``predicate()`` or ``timeout`` wall seconds."""
        return spin_until(self.executor, predicate, timeout)

    def send(
        self, name: str, stops: list[tuple[float, float, float]], accept: bool = True, **fields: Any
    ) -> Any:
        """Send one task; return its handle (asserts its acceptance, or rejection)."""
        goal = DispatchTask.Goal(stops=[Stop(x=x, y=y, final_heading=h) for x, y, h in stops],
                                 **fields)  # fmt: skip
        self.feedback[name] = []
        future = self.client.send_goal_async(
            goal, feedback_callback=lambda msg: self.feedback[name].append(msg.feedback)
        )
        assert self.spin(future.done, 30), "no goal response"
        handle = future.result()
        assert handle.accepted == accept, name
        return handle

    def result(self, handle: Any, timeout: float) -> Any:
        """Wait for a task's result."""
        future = handle.get_result_async()
        assert self.spin(future.done, timeout), "result missing"
        return future.result()

    def close(self) -> None:
        """Destroy the node."""
        self.executor.shutdown()
        self.node.destroy_node()


@dataclass
class _Session:
    """A running `fleet serve` with its watch and test client."""

    proc: Any
    log: Path
    tasks: Path
    watch: Watch
    client: "_TaskClient"

    def stop(self) -> None:
        """SIGINT serve and expect its documented exit (130)."""
        self.proc.send_signal(2)
        assert self.proc.wait(60) == 130, log_tail(self.log)


@contextmanager
def _serve(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path, robots: list
) -> Iterator[_Session]:
    """`fleet serve` of a robots-only mission, once its DispatchTask server is up; torn down."""
    mission = _mission(tmp_path / "tasks.yaml", robots)
    log, out = tmp_path / "serve.log", tmp_path / "out"
    proc = fleet(["serve", str(mission), "--out", str(out), "--rtf", str(RTF), "--no-view"],
                 ros_env, log)  # fmt: skip
    watch = Watch(ros_context, [f"/{name}" for name, *_ in robots])
    client = _TaskClient(ros_context)
    try:
        assert client.spin(client.client.server_is_ready, 60), log_tail(log)
        yield _Session(proc, log, out / "tasks.jsonl", watch, client)
    finally:
        client.close()
        watch.close()
        if proc.poll() is None:
            proc.kill()


def _events(path: Path, task: str, kind: str) -> list[dict]:
    """The task log's events of one kind for one task."""
    return [e for e in read_log(path)[0] if e["task"] == task and e["event"] == kind]


def _status_value(client: _TaskClient, robot: str, key: str) -> str | None:
    """The last serve status value ``key`` of ``fleet/<robot>``, None before one arrived."""
    for array in reversed(client.status):
        for status in array.status:
            if status.name == f"fleet/{robot}":
                return next((v.value for v in status.values if v.key == key), None)
    return None


def _id(handle: Any) -> str:
    """A goal handle's id as the task id (hex)."""
    return bytes(handle.goal_id.uuid).hex()


def test_multi_stop_task_canceled_in_the_middle(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Three stops, a cancel while the second runs: stop 0 listed, robot stopped, stop 2 dropped.

    First, bad tasks (no stops, an unknown robot, a deadline before the start) are rejected and
    the serve log names the field.

    The first stop's goal succeeds and the second is sent to the same robot; the cancel ends the
    second on the robot (zero command, at rest within the braking bound on sim time) and the third
    never reaches the server.
    """
    with _serve(ros_env, ros_context, tmp_path, [("r1", 0.0, 0.0)]) as run:
        client, watch, log, tasks = run.client, run.watch, run.log, run.tasks
        # bad input: rejected, the serve log names the field
        client.send("none", [], accept=False)
        client.send("who", [(1.0, 0.0, 0.0)], accept=False, robot="r9")
        client.send("late", [(1.0, 0.0, 0.0)], accept=False, earliest_start=9.0, deadline=5.0)
        assert wait_for(lambda: all(f in log.read_text() for f in (
            "stops: List should have at least 1 item", "robot: unknown robot 'r9'",
            "deadline: 5 s is before earliest_start 9 s")), 10), log_tail(log)  # fmt: skip
        handle = client.send("t", [(1.5, 0.0, 0.0), (4.0, 0.0, 0.0), (4.0, 2.0, 1.5)])

        def on_second_stop() -> bool:
            """The second stop runs and the robot drives."""
            return any(f.stop_index == 1 and f.state == "running" for f in client.feedback["t"])

        assert client.spin(lambda: on_second_stop() and watch.driving("/r1"), 90), log_tail(log)
        asked = time.time()
        cancel = handle.cancel_goal_async()
        assert client.spin(cancel.done, 10)
        response = client.result(handle, 30)
        assert response.status == GoalStatus.STATUS_CANCELED, log_tail(log)
        r = response.result
        assert (r.success, r.outcome, r.robot) == (False, "operator_canceled", "r1")
        assert len(r.stop_distance) == 1 and len(r.stop_elapsed) == 1
        assert 1.2 < r.stop_distance[0] < 1.8 and r.stop_elapsed[0] > 0.0
        probe.assert_stops(watch, "/r1", asked)
        assert wait_for(lambda: _events(tasks, _id(handle), "ended"), 10)
        time.sleep(2.0)  # a third goal would be sent within this
        assert len(watch.accepted["/r1"]) == 2, "the dropped stop reached the server"
        assert [e["stop"] for e in _events(tasks, _id(handle), "stop")] == [0]
        (end,) = _events(tasks, _id(handle), "ended")
        assert (end["outcome"], end["stop"], len(end["stop_distance"])) == ("operator_canceled",
                                                                            1, 1)  # fmt: skip
        run.stop()


def test_priority_overtakes_the_queue_not_the_running_goal(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """A later priority-5 task runs right after the running one, before earlier queued ones.

    The running task has two stops (4 m straight, about 8 s of sim time): the queued tasks
    arrive while its first stop runs, and the priority does not cut in between its stops either.
    A priority-9 task held by its earliest start lets the others run meanwhile and is not sent
    before that sim time.
    """
    with _serve(ros_env, ros_context, tmp_path, [("r1", 0.0, 0.0)]) as run:
        client, watch, log, tasks = run.client, run.watch, run.log, run.tasks
        first = client.send("first", [(2.5, 0.0, 0.0), (4.0, 0.0, 0.0)], robot="r1")
        assert client.spin(lambda: bool(client.feedback["first"]), 60), log_tail(log)
        start = watch.sim_time + 12.0
        held = client.send("held", [(2.0, 0.0, 0.0)], robot="r1", priority=9,
                           earliest_start=start)  # fmt: skip
        later = [client.send("b", [(3.0, 1.0, 0.0)]), client.send("c", [(4.0, 1.0, 0.0)]),
                 client.send("urgent", [(3.0, -1.0, 0.0)], robot="r1", priority=5)]  # fmt: skip
        for h in [first, *later, held]:
            assert client.result(h, 120).status == GoalStatus.STATUS_SUCCEEDED, log_tail(log)
        run.stop()
    sends = [e for e in read_log(tasks)[0] if e["event"] == "sent"]
    others = [e["task"] for e in sends if e["task"] != _id(held)]
    assert others == [_id(h) for h in (first, first, later[2], later[0], later[1])]
    (sent_held,) = [e for e in sends if e["task"] == _id(held)]
    assert sent_held["started_ros"] >= start, (sent_held, start)
    assert len(watch.accepted["/r1"]) == 6  # each stop and task one goal on the robot's server


def test_a_deadline_the_robot_cannot_make_is_reported_at_risk(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Feedback ``at_risk``: true for a deadline the drive cannot make, false for a generous one.

    The tight deadline is 1 s (sim) after the submission of a 3 m drive; ``eta`` is the predicted
    finish on the sim clock, later than that deadline while at risk, within the loose one.
    """
    with _serve(ros_env, ros_context, tmp_path, [("r1", 0.0, 0.0), ("r2", 0.0, 2.0)]) as run:
        client, watch, log, tasks = run.client, run.watch, run.log, run.tasks
        assert client.spin(lambda: watch.sim_time > 0.0, 30)
        now = watch.sim_time
        tight = client.send("tight", [(3.0, 0.0, 0.0)], robot="r1", deadline=now + 1.0)
        loose = client.send("loose", [(3.0, 2.0, 0.0)], robot="r2", deadline=now + 600.0)
        assert client.spin(lambda: _status_value(client, "r1", "at_risk") == "1", 30)
        for h in (tight, loose):
            assert client.result(h, 120).status == GoalStatus.STATUS_SUCCEEDED, log_tail(log)
        # fleet submit's DispatchTask path: one stop back, pinned, with a priority
        out = tmp_path / "submit.log"
        submit = fleet(["submit", "--stop", "0.0", "2.0", "0.0", "--robot", "r2", "--priority",
                        "1"], ros_env, out)  # fmt: skip
        assert submit.wait(120) == 0, log_tail(out)
        assert "Result: SUCCEEDED" in out.read_text() and "1/1 stops reached" in out.read_text()
        run.stop()
    fb_tight, fb_loose = client.feedback["tight"], client.feedback["loose"]
    assert fb_tight and fb_loose, log_tail(log)
    assert all(f.at_risk and f.eta > now + 1.0 and f.robot == "r1" for f in fb_tight)
    assert not any(f.at_risk for f in fb_loose)
    assert all(now < f.eta <= now + 600.0 and f.robot == "r2" for f in fb_loose)
    (accepted,) = _events(tasks, _id(tight), "accepted")
    assert accepted["deadline"] == now + 1.0


def test_sigkilled_between_stops_resumes_at_the_next_stop(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """SIGKILL serve as the first of three stops is reached; --resume goes on at the second.

    The sim and the server run on (the test starts them; serve attaches with --no-sim). The
    restarted session runs the remaining stops on the same robot (adopting, resyncing or sending
    the second stop's goal, whichever the log allows); the first stop is never driven again and
    the task ends once, succeeded, at its last stop.
    """
    mission = _mission(tmp_path / "resume.yaml", [("r1", 0.0, 0.0)])
    watch = Watch(ros_context, ["/r1"])
    client = _TaskClient(ros_context)
    out = tmp_path / "out"
    tasks = out / "tasks.jsonl"
    args = ["serve", str(mission), "--no-sim", "--use-sim-time", "--no-view"]
    first = second = None
    stops = [(1.0, 0.0, 0.0), (2.0, 0.0, 0.0), (2.0, 1.0, 1.5)]
    with Bringup(tmp_path / "bringup", env=ros_env) as bringup:
        bringup.start_sim(load_mission(mission, work_required=False), RTF)
        bringup.start_servers(["/r1"])
        try:
            first = fleet([*args, "--out", str(out)], ros_env, tmp_path / "first.log")
            assert client.spin(client.client.server_is_ready, 60), log_tail(tmp_path / "first.log")
            task = _id(client.send("t", stops))
            assert wait_for(lambda: _events(tasks, task, "stop"), 90, first)
            first.kill()
            first.wait(10)
            reached = len(watch.accepted["/r1"])  # stop 0's goal, maybe stop 1's already
            second_log = tmp_path / "second.log"
            second = fleet([*args, "--resume", str(tasks)], ros_env, second_log)
            assert wait_for(lambda: _events(tasks, task, "ended"), 120, second), (
                log_tail(second_log)
            )
            time.sleep(1.0)  # the robot at rest; any stray goal would show on the server
            second.send_signal(2)
            assert second.wait(60) == 130, log_tail(second_log)
        finally:
            client.close()
            watch.close()
            probe.kill_left(first, second)
    (end,) = _events(tasks, task, "ended")
    assert (end["outcome"], end["robot"], end["stop"]) == ("succeeded", "r1", 2), end
    assert [e["stop"] for e in _events(tasks, task, "stop")] == [0, 1]
    # stop 0, stop 1 (once, or twice when its send was logged but not its acceptance), stop 2
    assert reached in (1, 2) and 3 <= len(watch.accepted["/r1"]) <= 4, watch.accepted["/r1"]
    rest = watch.truth["/r1"][-1]
    assert abs(rest.x - 2.0) < 0.2 and abs(rest.y - 1.0) < 0.2, rest
