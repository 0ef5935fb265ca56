"""The navigate_to_goal_client executable against scripted action servers over real DDS.

The client runs as a subprocess (exactly as ``ros2 run`` would start it) with a parameters file;
the servers are small real rclpy action servers in the test process that succeed, abort, reject
or vanish on purpose.
"""

import signal
import subprocess
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
import rclpy
from gp2_test_utils import GOALS_FILE, python_module_cmd, start_process, stop_process
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.action.server import ServerGoalHandle
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.task import Future

from group_gp2_interfaces.action import NavigateToGoal

CLIENT_MODULE = "group_gp2.scripts.main_navigate_to_goal_client"


class ScriptedServer:
    """A NavigateToGoal server whose behaviour per goal is chosen by the test."""

    def __init__(
        self, context: Context, mode: str, duration: float = 0.3, response_delay: float = 0.0
    ) -> None:
        """Create the node and the action server.

        Args:
            context: The test's rclpy context.
            mode: ``"succeed"``, ``"abort"``, ``"reject"`` or ``"hang"`` (runs until canceled).
            duration: Seconds each goal takes before it finishes.
            response_delay: Seconds between a goal request's arrival and the server's answer.
        """
        self.mode = mode
        self.duration = duration
        self.response_delay = response_delay
        self.node = rclpy.create_node("scripted_server", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.goals: list[tuple[float, float, float]] = []
        self.cancels = 0
        self.events: list[tuple[str, float]] = []
        self.outcomes: list[str] = []
        self.responses = 0
        self._pending: list[tuple[float, Future, ServerGoalHandle | None]] = []
        self.server = ActionServer(
            self.node,
            NavigateToGoal,
            "navigate_to_goal",
            execute_callback=self._execute,
            goal_callback=self._on_goal,
            cancel_callback=self._on_cancel,
        )
        # Its own group: a delayed goal callback keeps the action server's group busy while it
        # awaits, and this timer is what answers it.
        self.node.create_timer(0.05, self._tick, callback_group=MutuallyExclusiveCallbackGroup())

    def _on_cancel(self, handle: ServerGoalHandle) -> CancelResponse:
        """Count and accept a cancel request."""
        self.cancels += 1
        return CancelResponse.ACCEPT

    async def _on_goal(self, goal: NavigateToGoal.Goal) -> GoalResponse:
        """Record the goal, wait ``response_delay`` (without blocking), then accept or reject it."""
        self.goals.append((goal.goal_position.x, goal.goal_position.y, goal.final_heading))
        self.events.append(("goal", time.monotonic()))
        if self.response_delay > 0.0:
            answer = Future()
            self._pending.append((time.monotonic() + self.response_delay, answer, None))
            await answer
        self.responses += 1
        return GoalResponse.REJECT if self.mode == "reject" else GoalResponse.ACCEPT

    def _tick(self) -> None:
        """Answer delayed goal requests and complete goals whose time is up or were canceled."""
        now = time.monotonic()
        for entry in list(self._pending):
            due, fut, handle = entry
            if handle is not None and handle.is_cancel_requested:
                self._pending.remove(entry)
                fut.set_result(False)
            elif now >= due and (handle is None or self.mode != "hang"):
                self._pending.remove(entry)
                fut.set_result(True)

    async def _execute(self, handle: ServerGoalHandle) -> NavigateToGoal.Result:
        """Publish one feedback, wait, then succeed or abort."""
        fb = NavigateToGoal.Feedback(distance_remaining=1.0)
        fb.current_pose.orientation.w = 1.0
        handle.publish_feedback(fb)
        fut = Future()
        self._pending.append((time.monotonic() + self.duration, fut, handle))
        finished = await fut
        self.events.append(("result", time.monotonic()))
        if not finished:
            handle.canceled()
            self.outcomes.append("canceled")
            return NavigateToGoal.Result(success=False, total_distance=0.2, elapsed_time=0.1)
        self.outcomes.append(self.mode)
        if self.mode == "succeed":
            handle.succeed()
            return NavigateToGoal.Result(success=True, total_distance=1.5, elapsed_time=0.3)
        handle.abort()
        return NavigateToGoal.Result(success=False, total_distance=0.5, elapsed_time=0.1)

    def spin_while(self, condition: Callable[[], bool], timeout: float) -> None:
        """Spin while ``condition()`` holds, at most ``timeout`` seconds."""
        deadline = time.monotonic() + timeout
        while condition() and time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.02)

    def close(self) -> None:
        """Destroy the server and its node."""
        self.server.destroy()
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown()


def _run_client(
    env: dict[str, str], log: Path, params_file: Path | None, *extra: str
) -> subprocess.Popen:
    """Start the client executable."""
    ros_args = [*(["--params-file", str(params_file)] if params_file else []), *extra]
    return start_process(python_module_cmd(CLIENT_MODULE, *ros_args), env, log)


@contextmanager
def _client_against(
    ros_context: Context, ros_env: dict[str, str], log: Path, mode: str, response_delay: float = 0.0
) -> Iterator[tuple[ScriptedServer, subprocess.Popen]]:
    """Run the client with GOALS_FILE against a scripted server; stop both on the way out.

    Args:
        ros_context: The test's rclpy context (the server's).
        ros_env: Environment for the client process on the test's domain.
        log: Where the client's output goes.
        mode: The scripted server's behaviour (see :class:`ScriptedServer`).
        response_delay: Seconds the server takes to answer each goal request.

    Yields:
        The server and the client process; the client's exit status is in ``returncode``
        afterwards.
    """
    server = ScriptedServer(ros_context, mode, response_delay=response_delay)
    proc = _run_client(ros_env, log, GOALS_FILE)
    try:
        yield server, proc
    finally:
        stop_process(proc)
        server.close()


def _mission_against(
    ros_context: Context, ros_env: dict[str, str], log: Path, mode: str
) -> tuple[int, str, int]:
    """Run the client against a scripted server until the client exits.

    Args:
        ros_context: The test's rclpy context (the server's).
        ros_env: Environment for the client process on the test's domain.
        log: Where the client's output goes.
        mode: The scripted server's behaviour.

    Returns:
        The client's exit status, its log and how many goals the server received.
    """
    with _client_against(ros_context, ros_env, log, mode) as (server, proc):
        server.spin_while(lambda: proc.poll() is None, 30.0)
    return proc.returncode, log.read_text(), len(server.goals)


def test_sequential_mission_waits_for_the_server(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """The client waits (logging), then sends goal i+1 only after result i; exit status 0."""
    log = tmp_path / "client.log"
    proc = _run_client(ros_env, log, GOALS_FILE)
    try:
        # No server yet: the client keeps waiting, one log line per attempt (awaited, not slept:
        # a loaded machine may take seconds to start the client).
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and proc.poll() is None:
            if log.exists() and log.read_text().count("Waiting for action server...") >= 2:
                break
            time.sleep(0.05)
        server = ScriptedServer(ros_context, "succeed")
        server.spin_while(lambda: proc.poll() is None, 30.0)
        server.close()
    finally:
        code = stop_process(proc)
    text = log.read_text()
    assert code == 0, text
    assert text.count("Waiting for action server...") >= 2
    assert (
        "Loaded 3 goals: [(5.00, 0.00, 0.00), (-2.50, 4.33, 2.09), (-2.50, -4.33, -2.09)]" in text
    )
    assert server.goals == [
        (5.0, 0.0, 0.0),
        (-2.5, 4.330127, 2.0943951),
        (-2.5, -4.330127, -2.0943951),
    ]
    kinds = [k for k, _ in server.events]
    assert kinds == ["goal", "result"] * 3, "goals must be strictly sequential"
    for i in (1, 2, 3):
        assert f"--- Sending goal {i}/3" in text
        assert f"Goal {i}/3 succeeded. total_distance=1.50, elapsed_time=0.30s" in text
    assert "Feedback: pose=(0.00, 0.00, yaw=0.00) remaining=1.00" in text
    assert "Mission complete. All 3 goals reached." in text
    assert text.count("total_distance=1.50, elapsed_time=0.30s") >= 6  # results + summary


@pytest.mark.parametrize(
    ("mode", "error"),
    [
        ("abort", "Goal 1/3 failed (status ABORTED, success=False)"),
        ("reject", "Goal 1/3 was rejected by the server"),
    ],
    ids=["failed", "rejected"],
)
def test_failed_or_rejected_goal_aborts_the_mission(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path, mode: str, error: str
) -> None:
    """success=false or a rejection on goal 1: error logged, goals 2 and 3 never sent, status 1."""
    code, text, goals_sent = _mission_against(ros_context, ros_env, tmp_path / "client.log", mode)
    assert code == 1, text
    assert goals_sent == 1
    assert "[ERROR]" in text and error in text
    assert "2 remaining goal(s) not sent" in text
    assert "Mission complete" not in text


def test_server_vanishing_mid_goal_aborts(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """When the server goes away during a goal the client reports it and exits 1, no hang."""
    server = ScriptedServer(ros_context, "hang")
    log = tmp_path / "client.log"
    proc = _run_client(ros_env, log, GOALS_FILE, "-p", "server_lost_timeout:=1.0")
    try:
        server.spin_while(lambda: "Goal accepted." not in log.read_text(), 20.0)
        server.spin_while(lambda: True, 0.5)
        server.close()
        gone = time.monotonic()
        proc.wait(15.0)
        waited = time.monotonic() - gone
    finally:
        code = stop_process(proc)
    text = log.read_text()
    assert code == 1, text
    assert "Action server disappeared during goal 1/3" in text
    assert waited < 10.0


def test_missing_and_mistyped_goals_are_errors(ros_env: dict[str, str], tmp_path: Path) -> None:
    """Missing keys and an integer where a double belongs: error naming them and the file."""
    bad = tmp_path / "bad_goals.yaml"
    bad.write_text(
        "/**:\n  ros__parameters:\n"
        "    goal1: {x: 5.0, y: 0.0, final_heading: 0.0}\n"
        "    goal3: {x: 2, y: -4.33}\n"
    )
    log = tmp_path / "client.log"
    proc = _run_client(ros_env, log, bad)
    code = proc.wait(30.0)
    text = log.read_text()
    assert code == 2, text
    assert "[ERROR]" in text and str(bad) in text
    assert "missing: goal2.x, goal2.y, goal2.final_heading, goal3.final_heading" in text
    assert "goal3.x (not a double" in text
    assert "No goal will be sent" in text and "Waiting for action server" not in text

    log2 = tmp_path / "client2.log"
    code = _run_client(ros_env, log2, None).wait(30.0)
    text = log2.read_text()
    assert code == 2 and "none was given with --params-file" in text
    assert "missing: goal1.x" in text


def test_bounded_server_wait(ros_env: dict[str, str], tmp_path: Path) -> None:
    """With server_wait_timeout the client gives up with an error and exit status 3."""
    log = tmp_path / "client.log"
    proc = _run_client(ros_env, log, GOALS_FILE, "-p", "server_wait_timeout:=2.0")
    code = proc.wait(30.0)
    text = log.read_text()
    assert code == 3, text
    assert text.count("Waiting for action server...") >= 2 and "No goal sent" in text


def test_ctrl_c_cancels_the_active_goal(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Ctrl-C on the client cancels the goal in flight and exits with status 130."""
    log = tmp_path / "client.log"
    with _client_against(ros_context, ros_env, log, "hang") as (server, proc):
        server.spin_while(lambda: "Goal accepted." not in log.read_text(), 20.0)
        proc.send_signal(signal.SIGINT)
        server.spin_while(lambda: proc.poll() is None, 10.0)
    text = log.read_text()
    assert proc.returncode == 130, text
    assert server.cancels == 1 and "Canceling goal 1/3" in text


def test_ctrl_c_before_the_goal_is_accepted_cancels_it(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """Ctrl-C between sending a goal and its acceptance: the goal is canceled once accepted.

    The server answers goal requests 2 s after they arrive; the client is interrupted as soon as
    the request is there, so the interrupt lands while the response is in flight.
    """
    log = tmp_path / "client.log"
    with _client_against(ros_context, ros_env, log, "hang", response_delay=2.0) as (server, proc):
        server.spin_while(lambda: not server.goals, 20.0)
        assert server.goals, log.read_text()
        proc.send_signal(signal.SIGINT)
        server.spin_while(lambda: proc.poll() is None, 15.0)
        server.spin_while(lambda: not server.outcomes, 2.0)
    text = log.read_text()
    assert proc.returncode == 130, text
    assert "Goal 1/3 was sent but not answered yet" in text, "the interrupt missed the window"
    assert server.responses == 1 and "Goal accepted." in text, text
    assert server.cancels == 1 and "Canceling goal 1/3" in text
    assert server.outcomes == ["canceled"], "the accepted goal kept running on the server"
    assert len(server.goals) == 1


def test_ctrl_c_waits_a_bounded_time_for_an_unanswered_goal(
    ros_context: Context, ros_env: dict[str, str], tmp_path: Path
) -> None:
    """A server that never answers the goal request does not keep the interrupted client alive."""
    from group_gp2.scripts.main_navigate_to_goal_client import STOP_WAIT_SEC

    log = tmp_path / "client.log"
    with _client_against(ros_context, ros_env, log, "hang", response_delay=120.0) as (server, proc):
        server.spin_while(lambda: not server.goals, 20.0)
        proc.send_signal(signal.SIGINT)
        interrupted = time.monotonic()
        server.spin_while(lambda: proc.poll() is None, STOP_WAIT_SEC + 10.0)
        waited = time.monotonic() - interrupted
    text = log.read_text()
    assert proc.returncode == 130, text
    assert (
        f"No reply from the server within {STOP_WAIT_SEC:g} s (its answer to the goal request)"
        in text
    )
    assert waited >= STOP_WAIT_SEC - 0.5
    assert waited < STOP_WAIT_SEC + 10.0
