"""Draw the fleet's live view of a real run into a PNG (the README's screenshot of the live view).

There is no Foxglove app here: the script runs ``fleet run MISSION --foxglove=0`` on the Drake
sim, takes one ``/fleet/markers`` MarkerArray from its Foxglove WebSocket server mid-run and draws
it top-down with matplotlib (``devkit.live_snapshot``); the run is then stopped.

Usage::

    python scripts/live_snapshot.py [missions/triangle_3robots.yaml] [-o docs/live_view.png]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from devkit import live_snapshot
from devkit.gp2_mission.harness import isolated_env
from devkit.repo import REPO_DIR


def main() -> int:
    """Capture and draw.

    Returns:
        0 when the PNG was written, 1 when no frame was captured.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = REPO_DIR / "missions" / "triangle_3robots.yaml"
    parser.add_argument("mission", nargs="?", default=str(default))
    parser.add_argument("-o", "--output", default=str(REPO_DIR / "docs/live_view.png"))
    parser.add_argument("--goal", type=int, default=2, help="goal every robot drives (1-based)")
    args = parser.parse_args()
    from sim_drake.domain import reserve_domain_id

    domain_id, lock_fd = reserve_domain_id()
    try:
        shot = live_snapshot.capture(
            Path(args.mission), REPO_DIR / "out" / "live_snapshot", isolated_env(domain_id),
            goal=args.goal,
        )  # fmt: skip
    except RuntimeError as exc:
        print(f"live_snapshot: {exc}", file=sys.stderr)
        return 1
    finally:
        os.close(lock_fd)
    states = ", ".join(f"{r['name']} {r['state']} goal {r['goal']}/{r['goals']}"
                       for r in shot.status["robots"])  # fmt: skip
    title = (f"{Path(args.mission).name}: /fleet/markers at {shot.wall_s:.0f} s wall "
             f"({states})\n{live_snapshot.ASSETS_NOTE}")  # fmt: skip
    path = live_snapshot.draw(shot.markers, Path(args.output), title)
    print(f"wrote {path} ({path.stat().st_size} bytes, {len(shot.markers.markers)} markers)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
