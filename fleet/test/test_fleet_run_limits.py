"""`fleet run` limits that act before anything starts: capacity (ROS-free path of the CLI)."""

import subprocess
import sys
from pathlib import Path

import yaml


def test_more_robots_than_the_machine_carries_are_refused(tmp_path: Path) -> None:
    """Real time, 25 robots, --max-robots 20: exit 2 naming the numbers and the override.

    Nothing is started. The limit is what the machine carries at real time: lockstep (the
    default pacing) only runs slower, and is not refused (the benchmark runs 100 robots).
    """
    robots = [
        {"name": f"r{i}", "namespace": f"/r{i}", "start": {"x": float(i), "y": 0.0}}
        for i in range(25)
    ]
    mission = tmp_path / "big.yaml"
    mission.write_text(yaml.safe_dump({"name": "big", "robots": robots, "goals": {
        "r0": [{"x": 0.0, "y": 1.0}]}}), encoding="utf-8")  # fmt: skip
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "fleet.cli", "run", str(mission), "--out", str(out), "--no-view"]
    cmd += ["--pacing", "realtime"]
    done = subprocess.run([*cmd, "--max-robots", "20"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2, done.stdout + done.stderr
    assert "25 robots exceed this machine's capacity of 20" in done.stderr
    assert "--max-robots 25" in done.stderr
    assert not (out / "sim.log").exists() and not (out / "servers.log").exists()
