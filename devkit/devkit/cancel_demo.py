"""The course's cancel demo on the Drake sim, recorded into ``cancel_demo.txt`` (make cancel-demo).

The scenario of the assignment: the simulator and the NavigateToGoal server run, a goal (8, 0) is
sent with ``ros2 action send_goal ... --feedback`` and Ctrl-C is pressed after a few feedback
messages; here the Ctrl-C is a real SIGINT sent to terminal 2's command after the third feedback
message. The sim runs at real time, as in the course.

Terminal 2 runs the real ``ros2 action send_goal`` when ros2cli with ros2action is installed, else
the stand-in ``scripts/gp2_send_goal.py`` (:mod:`devkit.send_goal`). The file's header says which
one produced the output, how the server was started, and the command's exit status; the outputs
below it are the processes' own, unedited. ``scripts/gp2_cancel_demo.py`` is the command line.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from devkit.repo import REPO_DIR
from sim_drake import processes

OUT = REPO_DIR / "cancel_demo.txt"
LOG_DIR = REPO_DIR / "out" / "cancel_demo"
ACTION = ("/navigate_to_goal", "group_gp2_interfaces/action/NavigateToGoal")
GOAL = "{goal_position: {x: 8.0, y: 0.0, z: 0.0}, final_heading: 0.0}"
FEEDBACK_BEFORE_CTRL_C = 3
SERVER_MODULE = "group_gp2.scripts.main_navigate_to_goal_server"


def real_cli_available() -> bool:
    """Tell whether the real ``ros2 action`` verb is installed.

    Returns:
        True when the ``ros2`` executable and the ``ros2action`` package are both there.
    """
    return shutil.which("ros2") is not None and importlib.util.find_spec("ros2action") is not None


def _version(dist: str) -> str:
    """Installed version of the distribution ``dist``, or ``"unknown version"``."""
    try:
        return importlib.metadata.version(dist)
    except importlib.metadata.PackageNotFoundError:
        return "unknown version"


def header(real: bool, client_rc: int | None, canceled_on_server: bool) -> str:
    """The truthful description of how ``cancel_demo.txt`` was made (its first lines).

    Args:
        real: Whether terminal 2 ran the real ``ros2 action send_goal``.
        client_rc: Exit status of terminal 2's command (None: killed after the time limit).
        canceled_on_server: Whether the server logged the goal as canceled.

    Returns:
        The header text.
    """
    stamp = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    course_cmd = f'  ros2 action send_goal {ACTION[0]} {ACTION[1]} \\\n    "{GOAL}" --feedback\n'
    lines = [
        f"GP2 cancel demo: recorded by scripts/gp2_cancel_demo.py (make cancel-demo) on {stamp}",
        "Setup: headless Drake sim of the ROSbot (sim_drake, real time, /clock). Terminal 1: the",
        "server, started by the script as",
        f"  python -m {SERVER_MODULE} --ros-args -p use_sim_time:=true",
        "(the module that `ros2 run group_gp2 navigate_to_goal_server` runs).",
    ]
    if real:
        lines += [
            "Terminal 2: the course's command, run with the real ROS 2 Jazzy CLI (ros2cli "
            f"{_version('ros2cli')},",
            f"ros2action {_version('ros2action')}, built from the Jazzy sources into an overlay):",
            course_cmd.rstrip("\n"),
            f"Ctrl-C (SIGINT sent by the script) after {FEEDBACK_BEFORE_CTRL_C} feedback messages.",
            "Jazzy's ros2 action send_goal then prints 'Canceling goal...' and 'Exception while",
            "canceling goal: None' and exits 1: rclpy's SIGINT handler has already shut its",
            "context down when it waits for the cancel response (ros2/rclpy#1390). Its cancel",
            "request is sent all the same; terminal 1 shows what the server did with it.",
        ]
    else:
        lines += [
            "Terminal 2: NOT the ROS 2 CLI ("
            + (
                "chosen with --cli stand-in"
                if real_cli_available()
                else "ros2cli was not installed where this was recorded"
            )
            + ") but the stand-in",
            "scripts/gp2_send_goal.py, run as",
            f"  python scripts/gp2_send_goal.py {ACTION[0]} {ACTION[1]} \\",
            f'    "{GOAL}" --feedback',
            "in place of the course's command",
            course_cmd.rstrip("\n"),
            f"Ctrl-C (SIGINT sent by the script) after {FEEDBACK_BEFORE_CTRL_C} feedback messages.",
            "The stand-in's YAML layout is its own, and on Ctrl-C it waits for the cancel response",
            "and prints 'Goal canceled.' and the result; Jazzy's ros2 action send_goal instead",
            "prints 'Exception while canceling goal: None' and exits 1 (ros2/rclpy#1390).",
        ]
    status = "killed after the time limit" if client_rc is None else str(client_rc)
    lines += [
        f"Exit status of the terminal 2 command: {status}. The server "
        + ("logged the goal as canceled." if canceled_on_server else "did NOT log a cancel."),
        "Both outputs below are unedited (server: its log; terminal 2: stdout and stderr).",
    ]
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class CancelDemo:
    """What one recording of the cancel demo produced.

    Attributes:
        path: The file written (``cancel_demo.txt``).
        real: Whether terminal 2 ran the real ``ros2 action send_goal``.
        client_rc: Exit status of terminal 2's command (None: killed after the time limit).
        canceled: Whether the server logged the goal as canceled.
    """

    path: Path
    real: bool
    client_rc: int | None
    canceled: bool


def record(real: bool, env: dict[str, str], out: Path = OUT) -> CancelDemo:
    """Run the scenario and write the file.

    Args:
        real: Run the real ``ros2 action send_goal`` as terminal 2 (the caller checked
            :func:`real_cli_available`), else the stand-in ``scripts/gp2_send_goal.py``.
        env: Environment of every process, on a ROS domain the caller reserved (e.g.
            ``devkit.gp2_mission.harness.isolated_env``).
        out: The file to write; the sim's and server's logs go to :data:`LOG_DIR`.

    Returns:
        What was recorded.
    """
    env = {**env, "PYTHONUNBUFFERED": "1", "RCUTILS_COLORIZED_OUTPUT": "0"}
    py = sys.executable
    logs = {name: LOG_DIR / f"{name}.log" for name in ("sim", "server")}
    server_cmd = [py, "-m", SERVER_MODULE, "--ros-args", "-p", "use_sim_time:=true"]
    if real:
        client_cmd = ["ros2", "action", "send_goal", *ACTION, GOAL, "--feedback"]
    else:
        client_cmd = [py, str(REPO_DIR / "scripts" / "gp2_send_goal.py"), *ACTION, GOAL]
        client_cmd.append("--feedback")
    procs: list[subprocess.Popen] = []
    client_rc: int | None = None
    client_lines: list[str] = []
    try:
        for name, cmd in (
            ("sim", [py, "-m", "sim_drake.node", "--ros-args", "-p", "real_time_factor:=1.0"]),
            ("server", server_cmd),
        ):
            procs.append(processes.start(cmd, logs[name], env))
        time.sleep(3.0)
        # Terminal 2: read line by line through a pipe, in its own group so that stop() reaches it.
        client = subprocess.Popen(
            client_cmd,
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        procs.append(client)
        feedback = 0
        deadline = time.monotonic() + 90.0
        interrupted = False
        for line in client.stdout:
            client_lines.append(line)
            if line.startswith("Feedback:"):
                feedback += 1
            if feedback >= FEEDBACK_BEFORE_CTRL_C and not interrupted and line.strip() == "":
                client.send_signal(signal.SIGINT)  # the user's Ctrl-C
                interrupted = True
            if time.monotonic() > deadline:
                client.kill()
                break
        client.wait(10)
        client_rc = None if time.monotonic() > deadline else client.returncode
        time.sleep(1.0)  # the server finishes the cancel before it is stopped
    finally:
        for proc in reversed(procs):
            processes.stop(proc, timeout=10.0)
        if procs and procs[-1].stdout is not None:
            procs[-1].stdout.close()
    server_text = logs["server"].read_text(encoding="utf-8")
    client_text = "".join(client_lines)
    canceled = "Goal canceled: total_distance=" in server_text
    command = " ".join(client_cmd[:3] if real else ["python", "scripts/gp2_send_goal.py"])
    out.write_text(
        header(real, client_rc, canceled)
        + "\n===== Terminal 1: navigate_to_goal_server =====\n"
        + server_text
        + f"\n===== Terminal 2: {command} ... --feedback (Ctrl-C after "
        + f"{FEEDBACK_BEFORE_CTRL_C} feedback messages) =====\n"
        + client_text,
        encoding="utf-8",
    )
    return CancelDemo(out, real, client_rc, canceled)
