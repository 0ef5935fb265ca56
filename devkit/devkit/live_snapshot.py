"""A picture of the fleet's live view without a Foxglove app: a real run's markers, drawn top-down.

:func:`capture` runs ``fleet run MISSION --foxglove=0`` (Drake sim, GP2 servers), connects to its
Foxglove WebSocket server with the protocol client of :mod:`devkit.testing.foxglove_client`,
subscribes to ``/fleet/markers`` and ``/fleet/status`` and keeps the first MarkerArray received
once every robot drives goal ``goal`` and has covered ``fraction`` of it; then the run is stopped
(SIGINT). :func:`draw` renders that MarkerArray with matplotlib, marker by marker (CUBE footprints,
ARROW goals, SPHERE_LIST queues and reserved discs, LINE_STRIP paths, TEXT labels, CYLINDER
side-steps), in the odom frame seen from
above: a stand-in for Foxglove's 3D panel, which draws the same message.
``scripts/live_snapshot.py`` is the command line.
"""

from __future__ import annotations

import json
import math
import re
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sim_drake import processes

LEGEND = (
    "box: footprint (0.197 x 0.150 m, colour = state: green active, blue done, orange canceled, "
    "red aborted)\narrow: current goal and its heading; dots: queued goals; solid: path travelled; "
    "dotted: predicted (eta rollout); dashed: queue order; shaded discs: reserved space\n"
    "(magenta: wanted by a blocked robot); yellow disc: an inserted side-step goal"
)
ASSETS_NOTE = "markers of a real fleet run over the Foxglove WebSocket, drawn with matplotlib"


@dataclass
class Capture:
    """What :func:`capture` kept.

    Attributes:
        markers: The MarkerArray (``visualization_msgs/msg/MarkerArray``).
        status: The ``/fleet/status`` message received just before it.
        wall_s: Wall seconds from the run's start to the capture.
    """

    markers: Any
    status: dict[str, Any]
    wall_s: float


def capture(
    mission: Path,
    out: Path,
    env: dict[str, str],
    goal: int = 2,
    fraction: float = 0.5,
    rtf: float = 2.0,
    timeout: float = 240.0,
) -> Capture:
    """Run the mission with ``--foxglove=0`` and keep one MarkerArray mid-goal.

    Args:
        mission: Mission file.
        out: Output folder of the run (its log is ``out/fleet.log``).
        env: Environment (a reserved ROS domain).
        goal: 1-based goal every robot must be driving.
        fraction: Part of that goal's distance each robot must have covered (from the status'
            ``distance_remaining`` against the first value seen for the goal).
        rtf: Real-time factor of the sim.
        timeout: Wall bound (s).

    Returns:
        The capture.

    Raises:
        RuntimeError: The run ended, or the bound passed, before such a frame arrived.
    """
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray

    from devkit.testing.foxglove_client import FoxgloveClient

    out.mkdir(parents=True, exist_ok=True)
    log = out / "fleet.log"
    args = [sys.executable, "-m", "fleet.cli", "run", str(mission), "--out", str(out),
            "--rtf", str(rtf), "--no-view", "--foxglove=0", "--timeout", str(timeout)]  # fmt: skip
    began = time.monotonic()
    proc = processes.start(args, log, env)
    try:
        url = None
        while url is None:
            if proc.poll() is not None or time.monotonic() - began > 60:
                raise RuntimeError(f"no live view address in {log}")
            found = re.search(r"Foxglove live view: (ws://\S+)", log.read_text(errors="replace"))
            url = found.group(1) if found else None
            time.sleep(0.2)
        with FoxgloveClient.open(url) as client:
            client.wait(lambda: "/fleet/markers" in client.channels, 10)
            client.subscribe("/fleet/status")
            client.subscribe("/fleet/markers")
            first: dict[str, float] = {}

            def ready() -> bool:
                """Every robot drives ``goal`` and has covered ``fraction`` of it."""
                status = client.messages.get("/fleet/status")
                if not status or not client.messages.get("/fleet/markers"):
                    return False
                robots = json.loads(status[-1])["robots"]
                ok = True
                for r in robots:
                    left = r["distance_remaining"]
                    if r["goal"] != goal or r["state"] != "active" or left is None:
                        ok = False
                        continue
                    start = first.setdefault(r["name"], left)
                    ok = ok and left <= (1.0 - fraction) * start
                return ok

            if not client.wait(ready, timeout):
                raise RuntimeError(f"no frame with every robot past {fraction:.0%} of goal {goal}")
            client.messages["/fleet/markers"].clear()
            client.wait(lambda: bool(client.messages["/fleet/markers"]), 5)
            raw = client.messages["/fleet/markers"][-1]
            status = json.loads(client.messages["/fleet/status"][-1])
        return Capture(deserialize_message(raw, MarkerArray), status, time.monotonic() - began)
    finally:
        processes.stop(proc, timeout=15)


def _rgba(color: Any) -> tuple[float, float, float, float]:
    """A marker colour as a matplotlib RGBA tuple."""
    return (color.r, color.g, color.b, color.a)


def _yaw(q: Any) -> float:
    """Yaw of a (planar) marker orientation."""
    return 2.0 * math.atan2(q.z, q.w)


def draw(markers: Any, path: Path, title: str, dpi: int = 80) -> Path:
    """Draw a MarkerArray top-down (odom frame) into a PNG.

    Args:
        markers: A ``visualization_msgs/msg/MarkerArray`` (DELETEALL markers are skipped).
        path: PNG to write.
        title: Figure title.
        dpi: Resolution (the README's PNG stays small).

    Returns:
        ``path``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrow, Polygon
    from visualization_msgs.msg import Marker

    fig, ax = plt.subplots(figsize=(7.5, 6.5))
    ax.set_facecolor((0.13, 0.14, 0.17))
    order = {Marker.LINE_STRIP: 1, Marker.SPHERE_LIST: 2, Marker.ARROW: 3, Marker.CUBE: 4,
             Marker.CYLINDER: 0, Marker.TEXT_VIEW_FACING: 5}  # fmt: skip
    for m in sorted(markers.markers, key=lambda m: order.get(m.type, 9)):
        if m.action != Marker.ADD:
            continue
        p, color = m.pose.position, _rgba(m.color)
        yaw = _yaw(m.pose.orientation)
        if m.type == Marker.LINE_STRIP:
            style = {"predicted": ":", "queue": "--"}.get(m.ns, "-")
            ax.plot([q.x for q in m.points], [q.y for q in m.points], color=color,
                    lw=2.2 if style == "-" else 1.4, ls=style)  # fmt: skip
        elif m.type == Marker.SPHERE_LIST and m.ns in ("reservation", "wanted"):
            for q in m.points:  # reserved discs (flat spheres of diameter scale.x)
                ax.add_patch(plt.Circle((q.x, q.y), m.scale.x / 2, color=color, lw=0, zorder=0))
        elif m.type == Marker.SPHERE_LIST:
            ax.scatter([q.x for q in m.points], [q.y for q in m.points], s=60, color=color,
                       edgecolors="white", linewidths=0.5, zorder=3)  # fmt: skip
        elif m.type == Marker.ARROW:
            dx, dy = m.scale.x * math.cos(yaw), m.scale.x * math.sin(yaw)
            ax.add_patch(FancyArrow(p.x, p.y, dx, dy, width=m.scale.y, head_width=2 * m.scale.y
                                    + 0.05, head_length=0.12, color=color, zorder=4))  # fmt: skip
        elif m.type == Marker.CUBE:
            hx, hy = m.scale.x / 2, m.scale.y / 2
            c, s = math.cos(yaw), math.sin(yaw)
            corners = [(p.x + c * u - s * v, p.y + s * u + c * v)
                       for u, v in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]  # fmt: skip
            ax.add_patch(Polygon(corners, closed=True, color=color, ec="white", lw=0.8, zorder=5))
        elif m.type == Marker.TEXT_VIEW_FACING:
            ax.text(p.x, p.y + m.pose.position.z, m.text, color="white", fontsize=8,
                    ha="center", va="bottom", zorder=6)  # fmt: skip
        elif m.type == Marker.CYLINDER:
            ax.add_patch(plt.Circle((p.x, p.y), m.scale.x / 2, color=color, zorder=0))
    ax.set_aspect("equal")
    ax.set_xlim(-4.0, 6.5)
    ax.set_ylim(-5.5, 5.8)
    ax.grid(color=(0.3, 0.3, 0.35), lw=0.5)
    ax.set_xlabel("x [m] (odom)")
    ax.set_ylabel("y [m] (odom)")
    ax.set_title(title, fontsize=9)
    fig.text(0.5, 0.01, LEGEND, ha="center", fontsize=7.5)
    fig.tight_layout(rect=(0.0, 0.05, 1.0, 1.0))
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
