"""sim_drake.domain: the one ROS domain lock shared by the tests, the scripts and the benchmarks."""

import os
import re
from pathlib import Path

import pytest

from sim_drake import domain

REPO_DIR = Path(__file__).resolve().parents[2]


def test_held_ids_are_never_handed_out_twice(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Every id is reserved once while held; when all are held a clear error; released ids return.

    The lock folder is ``tmp_path``, so the machine's real locks are untouched.
    """
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    held = [domain.reserve_domain_id() for _ in range(domain.MAX_DOMAIN_ID)]
    try:
        ids = sorted(d for d, _ in held)
        assert ids == list(range(1, domain.MAX_DOMAIN_ID + 1))
        with pytest.raises(RuntimeError, match="no free ROS_DOMAIN_ID between 1 and 232"):
            domain.reserve_domain_id()
        freed_id, freed_fd = held.pop(17)
        os.close(freed_fd)
        with domain.reserved_domain_id() as again:
            assert again == freed_id
        held.append(domain.reserve_domain_id())
        assert held[-1][0] == freed_id  # released by the with block
    finally:
        for _, fd in held:
            os.close(fd)
    assert (tmp_path / "gp2_ros_domain_locks" / "1.lock").exists()


def test_a_process_takes_fresh_ids_before_reusing_its_own(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A released id is not handed out again by this process while it has never-used ones.

    A node a test forgets to destroy keeps its participant in that domain's graph until it is
    garbage-collected; a later test of the same process must not land in that graph.
    """
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(domain, "_used", set())
    seen = []
    for _ in range(domain.MAX_DOMAIN_ID):
        with domain.reserved_domain_id() as domain_id:
            seen.append(domain_id)
    assert sorted(seen) == list(range(1, domain.MAX_DOMAIN_ID + 1))
    with domain.reserved_domain_id() as again:  # all used once: reuse rather than fail
        assert 1 <= again <= domain.MAX_DOMAIN_ID


def test_scripts_and_benchmarks_use_the_same_lock() -> None:
    """Every script / benchmark that picks a domain reserves it here; none imports conftest."""
    files = sorted((REPO_DIR / "scripts").glob("*.py")) + sorted(
        (REPO_DIR / "benchmarks").glob("*.py")
    )
    if not files:
        pytest.skip("no scripts/ or benchmarks/ in this checkout")
    pickers = {
        "gp2_demo.py",
        "gp2_cancel_demo.py",
        "bench_gp2.py",
        "bench_fleet.py",
        "bench_sim.py",
    }
    for path in files:
        text = path.read_text(encoding="utf-8")
        assert "from conftest" not in text and "import conftest" not in text, path.name
        assert not re.search(r"getpid\(\)\s*%", text), f"{path.name} derives a domain from its pid"
        if path.name in pickers:
            assert "from sim_drake.domain import reserve_domain_id" in text, path.name
            assert "reserve_domain_id()" in text, path.name
    conftest = (REPO_DIR / "conftest.py").read_text(encoding="utf-8")
    assert "from sim_drake.domain import reserve_domain_id" in conftest


def test_ids_another_process_reserved_recently_come_last(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """An id whose lock file was touched within RECENT is handed out only when nothing else is.

    Another process (this one's ``_used`` is empty) reserved ids 1-231 a moment ago and released
    them; id 232 was reserved long ago: it comes first, the recent ones after it.
    """
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.setattr(domain, "_used", set())
    folder = tmp_path / "gp2_ros_domain_locks"
    folder.mkdir()
    for i in range(1, domain.MAX_DOMAIN_ID + 1):
        (folder / f"{i}.lock").touch()
    old = 1_000_000.0  # 1970: long before RECENT
    os.utime(folder / "232.lock", (old, old))
    first, fd = domain.reserve_domain_id()
    os.close(fd)
    assert first == 232
    assert (folder / "232.lock").stat().st_mtime > old  # the reservation touched it
    second, fd = domain.reserve_domain_id()
    os.close(fd)
    assert second != 232  # this process's own id comes last of all
