"""``fleet schema``: print or write the mission JSON Schema."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from fleet.commands.common import EXIT_OK
from fleet.core.mission import json_schema


def cmd_schema(args: argparse.Namespace) -> int:
    """``fleet schema``: print or write the mission JSON Schema.

    Args:
        args: ``output``: the file to write, or None for stdout.

    Returns:
        ``EXIT_OK``.
    """
    text = json.dumps(json_schema(), indent=2) + "\n"
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return EXIT_OK


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``fleet schema``.

    Args:
        sub: The ``fleet`` subparsers (:func:`fleet.cli.main`'s tree).
    """
    p = sub.add_parser("schema", help="print the mission JSON Schema")
    p.add_argument("-o", "--output")
    p.set_defaults(func=cmd_schema)
