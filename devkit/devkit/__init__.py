"""Developer tooling of this repository (not part of the GP2 submission, not a runtime dependency).

Subpackages and modules are imported normally by ``scripts/``, ``benchmarks/`` and the tests; no
``sys.path`` manipulation is needed once the workspace is built and sourced.
"""
