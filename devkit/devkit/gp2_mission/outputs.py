"""Files of a GP2 mission run: ``report.json`` and the plot ``gp2_mission.png`` (from the bag).

The run's data is its bag ``run.mcap`` (written by the recorder while the mission runs); the
plot is drawn from the :class:`MissionRecord` read back from it, the report from its analysis.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from devkit.gp2_mission.package_files import load_goals
from devkit.gp2_mission.records import MissionRecord


def write_outputs(record: MissionRecord, report: dict[str, Any], out_dir: Path) -> Path:
    """Write the JSON report and the PNG plot.

    Args:
        record: The run, as read from its bag.
        report: The output of :func:`~devkit.gp2_mission.analysis.analyse` (``report.json``).
        out_dir: Output folder (exists).

    Returns:
        Path of the PNG: ground-truth and odometry paths, the goals red / green / blue with their
        heading arrows.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    (out_dir / "report.json").write_text(json.dumps(report, indent=2), encoding="utf-8")
    fig, ax = plt.subplots(figsize=(8, 8))
    if record.ground_truth:
        ax.plot(
            [s[1] for s in record.ground_truth],
            [s[2] for s in record.ground_truth],
            "k-",
            lw=2.0,
            label="ground truth",
        )
    if record.odometry:
        ax.plot(
            [s[1] for s in record.odometry],
            [s[2] for s in record.odometry],
            "--",
            color="orange",
            lw=1.2,
            label="odometry/filtered",
        )
    for (gx, gy, gh), color, name in zip(
        load_goals(), ("red", "green", "blue"), ("goal1", "goal2", "goal3"), strict=False
    ):
        ax.add_patch(plt.Circle((gx, gy), 0.25, color=color, alpha=0.35))
        ax.plot(gx, gy, "o", color=color, label=name)
        ax.arrow(gx, gy, 0.8 * math.cos(gh), 0.8 * math.sin(gh), head_width=0.15, color="black")
    ax.plot(0.0, 0.0, "ks", label="start")
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("x (m, odom)")
    ax.set_ylabel("y (m, odom)")
    ax.set_title("GP2 mission on the Drake sim")
    ax.legend(loc="upper right")
    png = out_dir / "gp2_mission.png"
    fig.savefig(png, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return png
