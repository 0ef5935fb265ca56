"""Fill the GP2 member data from ``team.yaml`` into every file that needs it (``make team``).

``team.yaml`` (repository root) is the only place the group types names, e-mails and
contributions; ``devkit.team`` renders it into ``group_gp2/README.md`` (the contributions section),
the ``<maintainer>`` tags of both package.xml files and ``MAINTAINER`` / ``MAINTAINER_EMAIL`` in
``group_gp2/setup.py``.

Usage::

    python scripts/gp2_team.py            # write the files
    python scripts/gp2_team.py --check    # exit 1 if a placeholder is left or a file is stale
"""

from __future__ import annotations

import argparse
import sys

from devkit import team
from devkit.repo import REPO_DIR


def main() -> int:
    """Write the files, or check them with ``--check``.

    Returns:
        0, or with ``--check`` 1 when something is not ready (printed to stderr).
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only check, write nothing")
    args = parser.parse_args()
    if args.check:
        found = team.check()
        for p in found:
            print(f"team.yaml: {p}", file=sys.stderr)
        return 1 if found else 0
    members = team.load_team()
    for path in team.write_rendered(members):
        print(f"wrote {path.relative_to(REPO_DIR)}")
    left = team.problems(members)
    if left:
        print(f"note: {len(left)} item(s) still to fill in team.yaml before `make submission`:")
        for p in left:
            print(f"  - {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
