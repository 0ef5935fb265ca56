"""The ``fleet`` subcommands, one module each; :mod:`fleet.cli` builds the argparse tree from them.

Each command module has ``add_parser(sub)`` (its subparser: arguments, flags, help) and its
``cmd_*(args) -> int`` (what it does; the exit status): a new flag of ``fleet X`` goes into
``fleet/commands/X.py`` only (``run.py`` has ``run`` and ``runner``). Shared: :mod:`.common` (exit
statuses, output, mission loading, signals), :mod:`.options` (argument types, the options ``run``
and ``serve`` share), :mod:`.session` (what ``run`` and ``serve`` share: children, domain check,
live view). ``print()`` is allowed here (pyproject.toml), as in ``cli.py``.
"""
