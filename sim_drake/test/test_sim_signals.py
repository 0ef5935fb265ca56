"""Ctrl-C and SIGTERM end ``drake_sim`` cleanly: exit status 0 and no traceback, wherever they land.

The sim runs as a subprocess (as ``ros2 run`` / ``ros2 launch`` starts it) with a probe subscribed
to its topics, so it steps, publishes odometry, ground truth and TF, and takes commands when the
signal arrives. A Ctrl-C in the terminal of ``ros2 launch`` reaches the sim twice: once from the
terminal (the whole process group) and once forwarded by launch a moment later; the SIGINT case
does the same. Each case signals several runs at different moments of the loop, because the
failures this guards against (rclpy's handler shutting the context down mid-loop, the second
``KeyboardInterrupt`` landing in the clean-up) are races.
"""

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rclpy.context import Context

from devkit.testing.sim_drake_probe import Probe

RUNS = 3
"""Signalled runs per signal; the delays below spread the signal over the loop's phases."""


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_ends_the_sim_cleanly(
    signum: int, ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """SIGINT (twice) / SIGTERM while the sim steps and publishes: exit 0, no traceback, in 10 s."""
    probe = Probe(ros_context, [""])
    try:
        for run in range(RUNS):
            log = tmp_path / f"sim{run}.log"
            cmd = [sys.executable, "-m", "sim_drake.node", "--ros-args"]
            cmd += ["-p", "real_time_factor:=5.0"]
            with log.open("w") as out:
                proc = subprocess.Popen(cmd, env=ros_env, stdout=out, stderr=subprocess.STDOUT)
            try:
                probe.odom[""].clear()
                probe.truth[""].clear()
                probe.wait_ready(wall_timeout=30.0)
                probe.publish("", 0.3, 0.2, None)  # moving, so commands are being applied
                until = time.monotonic() + 0.2 + 0.137 * run  # another phase of the loop each run
                probe.spin_until(lambda until=until: time.monotonic() >= until, 5.0)
                proc.send_signal(signum)
                if signum == signal.SIGINT:
                    # Launch forwards it within milliseconds: during the loop's exit, the
                    # clean-up, or the interpreter's teardown.
                    time.sleep((0.005, 0.03, 0.1)[run])
                    proc.send_signal(signum)
                code = proc.wait(timeout=10.0)
            finally:
                if proc.poll() is None:
                    proc.kill()
                    proc.wait()
            text = log.read_text()
            assert code == 0, f"run {run}: exit status {code}\n{text}"
            assert "Traceback" not in text and "Error" not in text, f"run {run}:\n{text}"
            assert "Drake sim ready" in text
    finally:
        probe.close()
