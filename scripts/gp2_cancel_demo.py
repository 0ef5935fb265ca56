"""Record the course's cancel demo on the Drake sim into ``cancel_demo.txt`` (``make cancel-demo``).

The scenario of the assignment: the simulator and the NavigateToGoal server run, a goal (8, 0) is
sent with ``ros2 action send_goal ... --feedback`` and Ctrl-C is pressed after a few feedback
messages. Here the CLI is ``scripts/gp2_send_goal.py`` (same output, same Ctrl-C cancel; ros2cli
is not installable on this machine) and the Ctrl-C is a real SIGINT sent after the third feedback
message. The sim runs at real time, as in the course. The file holds the server's and the client's
real, unedited output.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO_DIR = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_DIR))
OUT = REPO_DIR / "cancel_demo.txt"
GOAL = "{goal_position: {x: 8.0, y: 0.0, z: 0.0}, final_heading: 0.0}"
FEEDBACK_BEFORE_CTRL_C = 3


def main() -> int:
    """Run the scenario and write cancel_demo.txt.

    Returns:
        0 when the goal ended CANCELED and the file was written.
    """
    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain_id, lock_fd = reserve_domain_id()
    env = {
        **os.environ,
        "ROS_DOMAIN_ID": str(domain_id),
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
        "PYTHONUNBUFFERED": "1",
        "RCUTILS_COLORIZED_OUTPUT": "0",
    }
    env.pop("ROS_LOCALHOST_ONLY", None)
    py = sys.executable
    logs = {name: REPO_DIR / "out" / "cancel_demo" / f"{name}.log" for name in ("sim", "server")}
    logs["sim"].parent.mkdir(parents=True, exist_ok=True)
    server_cmd = [
        py, "-m", "group_gp2.scripts.main_navigate_to_goal_server",
        "--ros-args", "-p", "use_sim_time:=true",
    ]  # fmt: skip
    client_cmd = [
        py, str(REPO_DIR / "scripts" / "gp2_send_goal.py"), "/navigate_to_goal",
        "group_gp2_interfaces/action/NavigateToGoal", GOAL, "--feedback",
    ]  # fmt: skip
    procs = []
    try:
        for name, cmd in (
            ("sim", [py, "-m", "sim_drake.node", "--ros-args", "-p", "real_time_factor:=1.0"]),
            ("server", server_cmd),
        ):
            out = open(logs[name], "w", encoding="utf-8")  # noqa: SIM115 - owned by the process
            procs.append(subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT))
        time.sleep(3.0)
        client = subprocess.Popen(
            client_cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
        )
        client_lines: list[str] = []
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
        time.sleep(0.5)
    finally:
        for proc in reversed(procs):
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                try:
                    proc.wait(10)
                except subprocess.TimeoutExpired:
                    proc.kill()
        os.close(lock_fd)
    server_text = logs["server"].read_text(encoding="utf-8")
    client_text = "".join(client_lines)
    header = (
        "GP2 cancel demo: recorded by scripts/gp2_cancel_demo.py (make cancel-demo) on "
        + time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
        + "\n"
        "Setup: headless Drake sim of the ROSbot (sim_drake, real time, /clock), the server\n"
        "  ros2 run group_gp2 navigate_to_goal_server --ros-args -p use_sim_time:=true\n"
        "and, in a second terminal, the course's command\n"
        "  ros2 action send_goal /navigate_to_goal group_gp2_interfaces/action/NavigateToGoal \\\n"
        f'    "{GOAL}" --feedback\n'
        f"with Ctrl-C (SIGINT) after {FEEDBACK_BEFORE_CTRL_C} feedback messages. ros2cli is not\n"
        "installable on this machine, so the command is scripts/gp2_send_goal.py, which prints\n"
        "the same output and cancels on Ctrl-C the same way. Both outputs below are unedited.\n"
    )
    OUT.write_text(
        header
        + "\n===== Terminal 1: navigate_to_goal_server =====\n"
        + server_text
        + "\n===== Terminal 2: ros2 action send_goal ... --feedback (Ctrl-C after "
        + f"{FEEDBACK_BEFORE_CTRL_C} feedback messages) =====\n"
        + client_text,
        encoding="utf-8",
    )
    ok = "Goal canceled." in client_text and "Goal canceled: total_distance=" in server_text
    print(f"wrote {OUT} ({'cancel recorded' if ok else 'WARNING: no cancel recorded'})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
