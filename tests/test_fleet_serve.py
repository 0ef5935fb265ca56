"""`fleet serve` on the Drake sim with the real GP2 servers over Fast DDS (issue 9).

A test client submits goals to the serve session's action servers while the robots run. Each test
has its own ROS domain, runs the sim at 5x and asserts robot behaviour on sim time (stamps of the
sim's ground truth and of the servers' commands) and the one-goal-at-a-time rule on the servers'
own action status topics.
"""

import json
import os
import signal
import time
from functools import partial
from pathlib import Path
from typing import Any

import pytest
from action_msgs.msg import GoalStatus
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy

from devkit.testing.fleet_system_probe import (
    Watch,
    assert_stops,
    fleet,
    kill_left,
    log_tail,
    wait_for,
)
from devkit.testing.fleet_system_probe import robots_mission as _mission
from devkit.testing.spin import spin_until
from fleet.core.mission import load_mission
from fleet.core.tasklog import read_log
from fleet.outputs import bag
from fleet.ros.bringup import Bringup
from fleet.ros.serve import ANY_ROBOT_ACTION, REQUEST_QUEUE_DEPTH, robot_action
from group_gp2_interfaces.action import NavigateToGoal

RTF = 5.0
#: Goal states in which a server runs (or is about to run, or is stopping) a goal.
_RUNNING = (GoalStatus.STATUS_ACCEPTED, GoalStatus.STATUS_EXECUTING, GoalStatus.STATUS_CANCELING)
#: Nine goals 0.6-1.6 m from three robots standing at x = 0.
NINE = [(x, y, 0.0) for x in (0.8, 1.2, 1.6) for y in (-1.0, 0.0, 1.0)]


class _Client:
    """Test client of the serve session's action servers (spun from the test's thread)."""

    def __init__(self, context: Context, actions: list[str]) -> None:
        """One action client per action name, and a subscriber of the serve status."""
        self.node = Node("serve_test_client", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.clients = {a: ActionClient(self.node, NavigateToGoal, a) for a in actions}
        self.feedback: dict[int, list[Any]] = {}
        self.status: list[DiagnosticArray] = []
        self.node.create_subscription(
            DiagnosticArray, "/fleet_serve/status", self.status.append, 10
        )

    def spin(self, predicate: Any, timeout: float) -> bool:
        """Spin until ``predicate()`` or ``timeout`` wall seconds."""
        return spin_until(self.executor, predicate, timeout)

    def ready(self, timeout: float) -> bool:
        """Wait for every action server."""
        return self.spin(lambda: all(c.server_is_ready() for c in self.clients.values()), timeout)

    def send(self, action: str, goals: list[tuple[float, float, float]], first: int = 0) -> list:
        """Send goals at once; return their accepted handles (asserts acceptance)."""
        futures = []
        for k, (x, y, h) in enumerate(goals, first):
            goal = NavigateToGoal.Goal(final_heading=h)
            goal.goal_position.x, goal.goal_position.y = x, y
            self.feedback[k] = []
            futures.append(
                self.clients[action].send_goal_async(
                    goal, feedback_callback=partial(self._on_feedback, k)
                )
            )
        assert self.spin(lambda: all(f.done() for f in futures), 30), "no goal response"
        handles = [f.result() for f in futures]
        assert all(h.accepted for h in handles)
        return handles

    def _on_feedback(self, k: int, msg: Any) -> None:
        """Record goal k's feedback."""
        self.feedback[k].append(msg.feedback)

    def results(self, handles: list, timeout: float) -> list:
        """Wait for every result."""
        futures = [h.get_result_async() for h in handles]
        assert self.spin(lambda: all(f.done() for f in futures), timeout), "results missing"
        return [f.result() for f in futures]

    def close(self) -> None:
        """Destroy the node."""
        self.executor.shutdown()
        self.node.destroy_node()


def _events(log: Path) -> list[dict]:
    """The task log's events (a torn last line is dropped)."""
    return read_log(log)[0] if log.exists() else []


def _ends(events: list[dict]) -> dict[str, list[dict]]:
    """``ended`` events per task."""
    out: dict[str, list[dict]] = {}
    for e in events:
        if e["event"] == "ended":
            out.setdefault(e["task"], []).append(e)
    return out


def _never_two_at_once(watch: Watch, ns: str) -> None:
    """No status array of the robot's server ever shows two goals running (one at a time)."""
    for _wall, sim, codes in watch.goal_status[ns]:
        assert sum(c in _RUNNING for c in codes) <= 1, (ns, sim, codes)


def _stop(proc: Any, log: Path) -> None:
    """SIGINT serve and expect its documented exit (130) within the stop bound."""
    proc.send_signal(signal.SIGINT)
    assert proc.wait(60) == 130, log_tail(log)


def test_nine_goals_at_once_share_three_robots(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """9 goals at once to /fleet/navigate_to_goal: all succeed, one goal at a time per robot.

    Every robot gets work, feedback is relayed per goal, results carry the servers' totals, and
    the status topic shows the queues and a predicted finish ahead of the sim clock.
    """
    robots = [("r1", 0.0, 0.0), ("r2", 0.0, 1.0), ("r3", 0.0, -1.0)]
    mission = _mission(tmp_path / "three.yaml", robots)
    namespaces = [f"/{n}" for n, _, _ in robots]
    watch = Watch(ros_context, namespaces)
    client = _Client(ros_context, [ANY_ROBOT_ACTION])
    log = tmp_path / "serve.log"
    out = tmp_path / "out"
    proc = fleet(["serve", str(mission), "--out", str(out), "--rtf", str(RTF), "--no-view"],
                 ros_env, log)  # fmt: skip
    try:
        assert client.ready(60), log_tail(log)
        handles = client.send(ANY_ROBOT_ACTION, NINE)
        responses = client.results(handles, 150)
        # The queues as the status showed them while the robots worked.
        assert client.spin(lambda: len(client.status) >= 2, 10)
        _stop(proc, log)
    finally:
        client.close()
        watch.close()
        if proc.poll() is None:
            proc.kill()
    for k, response in enumerate(responses):
        assert response.status == GoalStatus.STATUS_SUCCEEDED, (k, log_tail(log))
        r = response.result
        assert r.success and r.total_distance > 0.3 and r.elapsed_time > 0.0, (k, r)
        assert client.feedback[k], f"goal {k}: no feedback relayed"
        last = client.feedback[k][-1]
        assert 0.0 <= last.distance_remaining < 1.0, (k, last.distance_remaining)
    for ns in namespaces:
        _never_two_at_once(watch, ns)
        assert watch.accepted[ns], f"{ns} got no work"
    assert sum(len(watch.accepted[ns]) for ns in namespaces) == 9
    queued = []
    for msg in client.status:
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        for s in msg.status:
            values = {kv.key: kv.value for kv in s.values}
            queued.append(int(values["queue"]))
            if values["predicted_finish"] != "nan":
                assert float(values["predicted_finish"]) >= stamp, (s.name, values, stamp)
    assert max(queued) >= 1, "the status never showed a queue"
    events = _events(out / "tasks.jsonl")
    ends = _ends(events)
    accepted = [e["task"] for e in events if e["event"] == "accepted"]
    assert len(accepted) == 9 and all(len(ends[t]) == 1 for t in accepted)
    assert {ends[t][0]["outcome"] for t in accepted} == {"succeeded"}
    # The serve's bag: finished, with its status, and the nine goals succeeding on the robots'
    # action status topics.
    recorded = bag.info(out / "run.mcap")
    assert recorded.finished and recorded.counts["/fleet_serve/status"] > 0, recorded.counts
    topics = [bag.topic(ns, "navigate_to_goal/_action/status") for ns in namespaces]
    succeeded = {
        bytes(s.goal_info.goal_id.uuid)
        for m in bag.messages(out / "run.mcap", topics)
        for s in m.msg.status_list
        if s.status == GoalStatus.STATUS_SUCCEEDED
    }
    assert len(succeeded) == 9, len(succeeded)


def test_a_burst_of_goals_gets_an_answer_for_every_goal(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """A burst of 120 goals with bad ones among them: every goal answered, the bad ones rejected.

    With rclpy's default service queue (10) serve answered 10 and lost the rest without a
    response; and a goal at x = 1e7 m on a mission without a workspace was accepted, rolled out
    for minutes and made serve deaf to every later goal and to Ctrl-C (issue 22). Now every goal
    is validated (:mod:`fleet.core.requests`) and logged before its answer, and placed after it.
    ``--no-sim`` and no servers: the goals only have to be answered, logged and placed.
    """
    mission = _mission(tmp_path / "burst.yaml", [("r1", 0.0, 0.0), ("r2", 0.0, 1.0)])
    log, out = tmp_path / "serve.log", tmp_path / "out"
    proc = fleet(["serve", str(mission), "--out", str(out), "--no-sim", "--no-view"], ros_env, log)
    node = Node("serve_burst_client", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    deep = QoSProfile(depth=REQUEST_QUEUE_DEPTH, reliability=ReliabilityPolicy.RELIABLE)
    client = ActionClient(node, NavigateToGoal, ANY_ROBOT_ACTION, goal_service_qos_profile=deep)
    bad = {30: (1e7, 0.0), 31: (0.0, -1e7), 60: (float("nan"), 0.0), 90: (1e7, 1e7)}
    try:
        assert spin_until(executor, client.server_is_ready, 60), log_tail(log)
        sends = []
        for k in range(120):
            goal = NavigateToGoal.Goal(final_heading=0.0)
            goal.goal_position.x, goal.goal_position.y = bad.get(k, (1.0 + 0.01 * k, 0.5))
            sends.append(client.send_goal_async(goal))
        answered = spin_until(executor, lambda: all(f.done() for f in sends), 60)
        assert answered, f"{sum(f.done() for f in sends)}/120 goals answered\n{log_tail(log)}"
        accepted = [k for k, f in enumerate(sends) if f.result().accepted]
        assert accepted == [k for k in range(120) if k not in bad]
        # Logged (fsynced) before the answer: every accepted goal is in the log already.
        events = _events(out / "tasks.jsonl")
        ids = {bytes(sends[k].result().goal_id.uuid).hex() for k in accepted}
        assert {e["task"] for e in events if e["event"] == "accepted"} == ids

        def placed() -> int:
            """Tasks the dispatcher queued on a robot."""
            return len(
                {e["task"] for e in _events(out / "tasks.jsonl") if e["event"] == "assigned"}
            )

        assert wait_for(lambda: placed() == len(ids), 30, proc), f"{placed()}/{len(ids)} placed"
        text = log.read_text()
        assert "stops[0].x: Input should be less than or equal to 1000" in text, log_tail(log)
        assert "stops[0].y: Input should be less than or equal to 1000" in text, log_tail(log)
        assert "stops[0].x: Input should be a finite number" in text, log_tail(log)
        _stop(proc, log)
    finally:
        executor.shutdown()
        node.destroy_node()
        if proc.poll() is None:
            proc.kill()


def test_cancel_of_a_queued_and_of_a_running_goal(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Pinned to one robot: a queued goal canceled never reaches its server; a running one stops.

    The running goal comes from `fleet submit` (Ctrl-C cancels it: exit 1, robot commanded to
    zero and at rest within the sim's braking bound, on sim time). Then Ctrl-C of serve with a
    goal running: the client gets aborted, the task ends ``interrupted``, the robot gets zero.
    """
    mission = _mission(tmp_path / "one.yaml", [("r1", 0.0, 0.0)])
    watch = Watch(ros_context, ["/r1"])
    client = _Client(ros_context, [robot_action("r1")])
    log, out = tmp_path / "serve.log", tmp_path / "out"
    proc = fleet(["serve", str(mission), "--out", str(out), "--rtf", str(RTF), "--no-view"],
                 ros_env, log)  # fmt: skip
    submit_log = tmp_path / "submit.log"
    submit = None
    try:
        assert client.ready(60), log_tail(log)
        submit = fleet(["submit", "5.0", "0.0", "0.0", "--robot", "r1"], ros_env, submit_log)
        assert wait_for(lambda: watch.driving("/r1"), 60, submit), log_tail(submit_log)
        (queued,) = client.send(robot_action("r1"), [(0.0, 1.0, 0.0)])
        cancel = queued.cancel_goal_async()
        assert client.spin(cancel.done, 10)
        (response,) = client.results([queued], 10)
        assert response.status == GoalStatus.STATUS_CANCELED and not response.result.success
        assert watch.driving("/r1"), "the queued cancel disturbed the running goal"
        asked = time.time()
        submit.send_signal(signal.SIGINT)
        assert submit.wait(30) == 1, log_tail(submit_log)
        assert "Result: CANCELED" in submit_log.read_text(), log_tail(submit_log)

        assert_stops(watch, "/r1", asked)
        # Ctrl-C of serve itself: the running goal is canceled on the robot, its client aborted.
        (last,) = client.send(robot_action("r1"), [(-2.0, 0.0, 0.0)])
        assert wait_for(lambda: watch.driving("/r1"), 60, proc), log_tail(log)
        stopped = time.time()
        proc.send_signal(signal.SIGINT)
        (response,) = client.results([last], 30)
        assert response.status == GoalStatus.STATUS_ABORTED, log_tail(log)
        assert proc.wait(60) == 130, log_tail(log)
        assert any(c.wall >= stopped and c.v == 0.0 and c.w == 0.0 for c in watch.cmds["/r1"])
    finally:
        client.close()
        watch.close()
        kill_left(submit, proc)
    assert len(watch.accepted["/r1"]) == 2, "the queued goal reached the server"
    ends = _ends(_events(out / "tasks.jsonl"))
    queued_id = bytes(queued.goal_id.uuid).hex()
    assert [e["outcome"] for e in ends[queued_id]] == ["operator_canceled"]
    assert "before it was sent" in ends[queued_id][0]["message"]
    last_id = bytes(last.goal_id.uuid).hex()
    assert [e["outcome"] for e in ends[last_id]] == ["interrupted"]
    running = [t for t in ends if t not in (queued_id, last_id)]
    assert [ends[t][0]["outcome"] for t in running] == ["operator_canceled"]


def _server_pid(serve_pid: int, namespace: str) -> int | None:
    """Pid of the server host process of ``namespace`` among serve's children."""
    try:
        children = Path(f"/proc/{serve_pid}/task/{serve_pid}/children").read_text().split()
    except OSError:
        return None
    for child in map(int, children):
        try:
            cmd = Path(f"/proc/{child}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"fleet.ros.servers" in cmd and namespace.encode() in cmd:
            return child
    return None


def test_killed_server_hands_its_queued_goals_to_the_others(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """SIGKILL one robot's server process mid-queue: its queued goals move to the others.

    Each moved goal ends once, on r2 or r3: reached, or (traffic management, on by default)
    failed at once because its path crosses the spot where the dead r1 stopped, with the
    message naming r1 as a blocker that cannot move. Which goals r1's body blocks depends on
    where the kill caught it, so both outcomes are allowed, but nothing else.
    """
    robots = [("r1", 0.0, 0.0), ("r2", 0.0, 1.0), ("r3", 0.0, -1.0)]
    mission = _mission(tmp_path / "kill.yaml", robots)
    namespaces = [f"/{n}" for n, _, _ in robots]
    watch = Watch(ros_context, namespaces)
    client = _Client(ros_context, [ANY_ROBOT_ACTION])
    log, out = tmp_path / "serve.log", tmp_path / "out"
    tasks = out / "tasks.jsonl"
    proc = fleet(["serve", str(mission), "--out", str(out), "--rtf", str(RTF), "--no-view",
                  "--server-processes", "3"], ros_env, log)  # fmt: skip

    def mid_queue() -> bool:
        """r1 runs a goal (its server accepted it) and holds at least one more (by the log)."""
        holder: dict[str, str | None] = {}
        state: dict[str, str] = {}
        for e in _events(tasks):
            if e["event"] == "assigned":
                holder[e["task"]], state[e["task"]] = e["robot"], "queued"
            elif e["event"] in ("sent", "started", "ended"):
                state[e["task"]] = e["event"]
        on_r1 = [state[t] for t, r in holder.items() if r == "r1"]
        return "started" in on_r1 and "queued" in on_r1

    try:
        assert client.ready(60), log_tail(log)
        handles = client.send(ANY_ROBOT_ACTION, NINE)
        assert wait_for(mid_queue, 60, proc), (log_tail(log), _events(tasks))
        pid = _server_pid(proc.pid, "/r1")
        assert pid is not None
        os.kill(pid, signal.SIGKILL)
        responses = client.results(handles, 150)
        _stop(proc, log)
    finally:
        client.close()
        watch.close()
        if proc.poll() is None:
            proc.kill()
    events = _events(tasks)
    ends = _ends(events)
    moved = {e["task"] for e in events if e["event"] == "assigned" and e["previous"] == "r1"}
    assert moved, "nothing was moved off r1"
    blocked_by_r1 = "is blocked by r1, which cannot move (its server is lost)"
    for t in moved:
        ((end,),) = (ends[t],)
        assert end["robot"] in ("r2", "r3"), ends[t]
        assert end["outcome"] == "succeeded" or (
            end["outcome"] == "failed" and blocked_by_r1 in end["message"]
        ), ends[t]
    by_id = {bytes(h.goal_id.uuid).hex(): r for h, r in zip(handles, responses, strict=True)}
    lost = [t for t, e in ends.items() if e[0]["outcome"] == "lost"]
    assert len(lost) == 1 and ends[lost[0]][0]["robot"] == "r1", ends  # the goal r1 was running
    failed = {t for t, e in ends.items() if e[0]["outcome"] not in ("succeeded", "lost")}
    assert failed <= moved, ends  # only goals that had to pass the dead robot
    for t, r in by_id.items():
        ok = t not in lost and t not in failed
        expected = GoalStatus.STATUS_SUCCEEDED if ok else GoalStatus.STATUS_ABORTED
        assert r.status == expected, (t, r.status)
    for ns in namespaces:
        _never_two_at_once(watch, ns)


def test_sigkilled_serve_resumes_from_its_task_log(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """SIGKILL serve mid-queue, restart with --resume LOG: every accepted goal ends exactly once.

    The sim and the servers run on (the test started them; serve attaches with --no-sim), so
    the goal that was running is adopted by its goal id: it is not sent again (one whose
    acceptance the log had not recorded yet is sent again after a cancel on its server).
    """
    # Each robot gets three goals along its own lane, 2 m from the other's: the check counts the
    # goals on the servers, so no traffic side-step (an extra goal) may come and go with the
    # timing, and the robots never meet (traffic stays on, as by default).
    robots = [("r1", 0.0, -1.0), ("r2", 0.0, 1.0)]
    lanes = {name: [(x, y, 0.0) for x in (0.8, 1.2, 1.6)] for name, _, y in robots}
    mission = _mission(tmp_path / "resume.yaml", robots)
    namespaces = ["/r1", "/r2"]
    watch = Watch(ros_context, namespaces)
    client = _Client(ros_context, [robot_action(name) for name in lanes])
    out = tmp_path / "out"
    tasks = out / "tasks.jsonl"
    args = ["serve", str(mission), "--no-sim", "--use-sim-time", "--no-view"]
    first = second = None
    with Bringup(tmp_path / "bringup", env=ros_env) as bringup:
        bringup.start_sim(load_mission(mission, work_required=False), RTF)
        bringup.start_servers(namespaces)
        try:
            first = fleet([*args, "--out", str(out)], ros_env, tmp_path / "first.log")
            assert client.ready(60), log_tail(tmp_path / "first.log")
            for k, (name, goals) in enumerate(lanes.items()):
                client.send(robot_action(name), goals, first=3 * k)

            def midway() -> bool:
                """One goal ended and another one runs (accepted by its server)."""
                events = _events(tasks)
                ended = {e["task"] for e in events if e["event"] == "ended"}
                running = {e["task"] for e in events if e["event"] == "started"} - ended
                return bool(ended) and bool(running)

            assert wait_for(midway, 90, first), log_tail(tmp_path / "first.log")
            first.kill()
            first.wait(10)
            before = _events(tasks)
            ended_before = set(_ends(before))
            adopted = {e["task"] for e in before if e["event"] == "started"} - ended_before
            # Sent, acceptance not logged yet: resumed by a cancel on its server and a resend.
            resynced = {e["task"] for e in before if e["event"] == "sent"} - adopted - ended_before
            second_log = tmp_path / "second.log"
            second = fleet([*args, "--resume", str(tasks)], ros_env, second_log)
            accepted = [e["task"] for e in before if e["event"] == "accepted"]
            assert len(accepted) == 6
            assert wait_for(lambda: set(_ends(_events(tasks))) >= set(accepted), 120, second), (
                log_tail(second_log)
            )
            _stop(second, second_log)
        finally:
            client.close()
            watch.close()
            kill_left(first, second)
    events = _events(tasks)
    ends = _ends(events)
    assert all(len(ends[t]) == 1 for t in accepted), ends
    assert {ends[t][0]["outcome"] for t in accepted} == {"succeeded"}, ends
    after = events[len(before) :]
    resent = {e["task"] for e in after if e["event"] == "sent"}
    assert adopted and not adopted & resent, (adopted, resent)
    for ns in namespaces:
        _never_two_at_once(watch, ns)
    assert resynced <= resent, (resent, resynced)
    # One acceptance per task, plus one for each resynced task whose first send reached its
    # server: a send logged just before the SIGKILL may never have left the killed process.
    assert 6 <= sum(len(watch.accepted[ns]) for ns in namespaces) <= 6 + len(resynced)
    assert json.loads(tasks.read_text().splitlines()[0])["event"] == "accepted"


#: SIGKILLs of serve in :func:`test_sigkill_at_random_moments_of_a_burst_loses_no_task`: 10 per
#: run in the suite, with a fresh seed per run; ``FLEET_TEST_KILLS=50`` makes the issue's 50 (about
#: 10 s of wall time each).
KILLS = int(os.environ.get("FLEET_TEST_KILLS", "10"))
#: Goals per burst (per session), alternating between the two robots' lanes.
BURST = 6


@pytest.mark.timeout(240 + 18 * KILLS)  # 11 serve start-ups: 100-120 s at load 5 (420 s allowed)
def test_sigkill_at_random_moments_of_a_burst_loses_no_task(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """SIGKILL serve KILLS times at random moments of bursts; --resume ends every task once.

    Every session resumes the log of the previous one and gets a burst of goals; a random delay
    after the burst (0 to 1.5 s wall, often before every answer arrived) it is SIGKILLed. The
    last session resumes and runs until the log has an end for every task. Every goal a client
    saw accepted is in the log (fsynced before the answer), and every task in the log ends
    exactly once, succeeded. The sim and the servers outlive the kills (``--no-sim``).
    """
    import random

    seed = int.from_bytes(os.urandom(4), "little")
    rng = random.Random(seed)
    robots = [("r1", 0.0, -1.0), ("r2", 0.0, 1.0)]
    mission = _mission(tmp_path / "kills.yaml", robots)
    namespaces = ["/r1", "/r2"]
    client = _Client(ros_context, [robot_action(name) for name, _, _ in robots])
    out = tmp_path / "out"
    tasks = out / "tasks.jsonl"
    base = ["serve", str(mission), "--no-sim", "--use-sim-time", "--no-view"]
    seen_accepted: set[str] = set()
    proc = None
    with Bringup(tmp_path / "bringup", env=ros_env) as bringup:
        bringup.start_sim(load_mission(mission, work_required=False), RTF)
        bringup.start_servers(namespaces)
        try:
            for session in range(KILLS + 1):
                args = (
                    [*base, "--out", str(out)] if session == 0 else [*base, "--resume", str(tasks)]
                )
                log = tmp_path / f"session{session}.log"
                proc = fleet(args, ros_env, log)
                up = wait_for(lambda log=log: "fleet serve kills" in log.read_text(), 60, proc)
                assert up and client.ready(60), (seed, log_tail(log))
                if session == KILLS:
                    break
                futures = []
                for k in range(BURST):
                    name, _, y = robots[k % 2]
                    goal = NavigateToGoal.Goal(final_heading=0.0)
                    goal.goal_position.x, goal.goal_position.y = 0.4 + 0.4 * (k // 2 % 2), y
                    futures.append(client.clients[robot_action(name)].send_goal_async(goal))
                client.spin(lambda: False, rng.uniform(0.0, 1.5))
                proc.kill()
                proc.wait(10)
                client.spin(lambda: False, 0.05)  # answers already on the wire
                seen_accepted |= {
                    bytes(f.result().goal_id.uuid).hex()
                    for f in futures
                    if f.done() and f.result().accepted
                }

            def all_ended() -> bool:
                """Every task of the log has an end."""
                events = _events(tasks)
                accepted = {e["task"] for e in events if e["event"] == "accepted"}
                return accepted <= set(_ends(events))

            assert wait_for(all_ended, 240, proc), (seed, log_tail(log))
            _stop(proc, log)
        finally:
            client.close()
            if proc is not None and proc.poll() is None:
                proc.kill()
    events = _events(tasks)
    logged = [e["task"] for e in events if e["event"] == "accepted"]
    ends = _ends(events)
    print(f"seed {seed}: {len(logged)} tasks logged, {len(seen_accepted)} seen accepted")
    assert len(seen_accepted) >= BURST, f"seed {seed}: too few goals answered before the kills"
    assert seen_accepted <= set(logged), (seed, seen_accepted - set(logged))
    assert len(logged) == len(set(logged)), f"seed {seed}: a task was accepted twice"
    assert all(len(ends[t]) == 1 for t in logged), (seed, {t: ends.get(t) for t in logged})
    assert {ends[t][0]["outcome"] for t in logged} == {"succeeded"}, (seed, ends)
