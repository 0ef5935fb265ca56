"""Record the course's cancel demo on the Drake sim into ``cancel_demo.txt`` (``make cancel-demo``).

The scenario of the assignment: the simulator and the NavigateToGoal server run, a goal (8, 0) is
sent with ``ros2 action send_goal ... --feedback`` and Ctrl-C is pressed after a few feedback
messages; here the Ctrl-C is a real SIGINT sent by this script after the third feedback message.
The sim runs at real time, as in the course.

Terminal 2 runs the real ``ros2 action send_goal`` when ros2cli with ros2action is installed (a
Jazzy install, or an overlay built from the ros2cli sources), else the stand-in
``scripts/gp2_send_goal.py`` (``--cli`` chooses); the logic is ``devkit.cancel_demo``. The file's
header says which one produced the output, how the server was started, and the command's exit
status; the outputs below it are the processes' own, unedited. The stand-in is not the ROS 2 CLI:
its YAML layout differs, and on Ctrl-C it waits for the cancel response and prints ``Goal
canceled.`` and the result, whereas Jazzy's ``ros2 action send_goal`` prints ``Exception while
canceling goal: None`` and exits 1 (its context is already shut down by rclpy's SIGINT handler when
it waits for the cancel response, ros2/rclpy#1390), although its cancel request does reach the
server.

Usage::

    python scripts/gp2_cancel_demo.py [--cli auto|ros2|stand-in]
"""

from __future__ import annotations

import argparse
import os
import sys

from devkit import cancel_demo
from devkit.gp2_mission.harness import isolated_env


def main() -> int:
    """Run the scenario and write cancel_demo.txt.

    Returns:
        0 when the server canceled the goal and the file was written, 1 when no cancel was
        recorded, 2 when ``--cli ros2`` was asked for but is not installed.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--cli",
        choices=("auto", "ros2", "stand-in"),
        default="auto",
        help="terminal 2's command: the real ros2 action send_goal, the stand-in, or the real "
        "one when installed (default)",
    )
    args = parser.parse_args()
    available = cancel_demo.real_cli_available()
    real = args.cli == "ros2" or (args.cli == "auto" and available)
    if real and not available:
        print("--cli ros2: the ros2 CLI with ros2action is not installed", file=sys.stderr)
        return 2
    from sim_drake.domain import reserve_domain_id  # the same domain locks as the test suite

    domain_id, lock_fd = reserve_domain_id()
    try:
        done = cancel_demo.record(real, isolated_env(domain_id))
    finally:
        os.close(lock_fd)
    tool = "real ros2 action send_goal" if real else "stand-in scripts/gp2_send_goal.py"
    result = "goal canceled on the server" if done.canceled else "WARNING: no cancel recorded"
    print(f"wrote {done.path} ({tool}, exit status {done.client_rc}; {result})")
    return 0 if done.canceled else 1


if __name__ == "__main__":
    sys.exit(main())
