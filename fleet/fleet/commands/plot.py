"""``fleet plot REPORT|BAG``: (re)draw the path plot of a report or a bag."""

from __future__ import annotations

import argparse
import sys

from fleet.commands.common import EXIT_INVALID, EXIT_OK, one_line


def cmd_plot(args: argparse.Namespace) -> int:
    """``fleet plot REPORT|BAG``: (re)draw the path plot of a report or a bag (``run.mcap``).

    Args:
        args: ``report`` (a report JSON, drawn with the ``run.mcap`` next to it, or a bag) and
            ``output`` (PNG path; default next to the input).

    Returns:
        The exit status: 2 when the input cannot be read or the plot not written.
    """
    from fleet.outputs.plot import plot_target

    try:
        print(plot_target(args.report, args.output))
    except (OSError, ValueError) as exc:  # missing, not JSON, not a report (pydantic), no PNG
        what = "bag" if str(args.report).endswith(".mcap") else "report"
        print(f"fleet plot: cannot read {what} {args.report}: {one_line(exc)}", file=sys.stderr)
        return EXIT_INVALID
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet plot``.

    Args:
        sub: The ``fleet`` subparsers (:func:`fleet.cli.main`'s tree).
    """
    p = sub.add_parser("plot", help="draw a report's or a bag's (run.mcap) paths")
    p.add_argument("report")
    p.add_argument("-o", "--output")
    p.set_defaults(func=cmd_plot)
