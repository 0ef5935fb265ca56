r"""Stand-in for ``ros2 action send_goal <name> <type> <goal> --feedback`` (no ros2cli installed).

The command line of ``devkit.send_goal``: it is not the ROS 2 CLI and prints its own YAML layout;
on Ctrl-C it cancels the goal and waits for the answer (the module docstring of
``devkit.send_goal`` lists how that differs from Jazzy's CLI). Run by ``scripts/gp2_cancel_demo.py``
when ros2cli is not installed.

Usage::

    python scripts/gp2_send_goal.py /navigate_to_goal group_gp2_interfaces/action/NavigateToGoal \\
        "{goal_position: {x: 8.0, y: 0.0, z: 0.0}, final_heading: 0.0}" --feedback
"""

from __future__ import annotations

import argparse
import sys

from devkit.send_goal import send_goal


def main() -> int:
    """Parse the ``ros2 action send_goal``-like arguments and send the goal.

    Returns:
        Exit status of :func:`devkit.send_goal.send_goal`; 2 for an action type other than
        ``NavigateToGoal``.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("action_name")
    parser.add_argument("action_type")
    parser.add_argument("goal")
    parser.add_argument("-f", "--feedback", action="store_true")
    args = parser.parse_args()
    if args.action_type.split("/")[-1] != "NavigateToGoal":
        print(f"only NavigateToGoal is supported, not {args.action_type}", file=sys.stderr)
        return 2
    return send_goal(args.action_name, args.goal, args.feedback)


if __name__ == "__main__":
    sys.exit(main())
