"""CLI tests that need no simulation: validate, allocate, schema, plot, cancel without a runner."""

import json
from pathlib import Path

import pytest

from fleet import cli
from fleet.mission import load_mission
from fleet.report import plan_mission, write_report

MISSIONS = Path(__file__).resolve().parents[2] / "missions"


def test_validate_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Valid files print OK (exit 0); a bad file prints file: path: message (exit 2).

    Args:
        tmp_path: Per-test folder.
        capsys: Output capture.
    """
    assert cli.main(["validate", str(MISSIONS / "gp2.yaml")]) == 0
    assert "OK (1 robot(s), 3 goal(s))" in capsys.readouterr().out
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: [{name: r1}]\ngoals: {r2: [{x: 1, y: 1}]}\n")
    assert cli.main(["validate", str(bad)]) == 2
    assert f"{bad}: goals.r2: unknown robot 'r2'" in capsys.readouterr().out


def test_run_rejects_a_bad_file_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`fleet run` on an invalid mission exits 2 without starting a process or writing a report.

    Args:
        tmp_path: Per-test folder.
        capsys: Output capture.
    """
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: []\n")
    assert cli.main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    assert "robots: List should have at least 1 item" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_allocate_schema_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`allocate` prints the pool allocation, `schema` the JSON Schema, `plot` writes a PNG.

    Args:
        tmp_path: Per-test folder.
        capsys: Output capture.
    """
    assert cli.main(["allocate", str(MISSIONS / "task_pool.yaml")]) == 0
    out = capsys.readouterr().out
    assert "exact-dp" in out and "dock_a" in out
    assert cli.main(["schema"]) == 0
    assert "robots" in json.loads(capsys.readouterr().out)["properties"]
    report, _ = plan_mission(load_mission(MISSIONS / "swap.yaml"), MISSIONS / "swap.yaml")
    write_report(report, tmp_path / "r.json")
    assert cli.main(["plot", str(tmp_path / "r.json"), "-o", str(tmp_path / "p.png")]) == 0
    assert (tmp_path / "p.png").stat().st_size > 0


def test_cancel_without_a_runner_fails_fast(
    ros_domain_id: int, capsys: pytest.CaptureFixture[str]
) -> None:
    """`fleet cancel` with no runner on the domain says so and exits 2 (bounded wait).

    Args:
        ros_domain_id: The test's domain (exported as ROS_DOMAIN_ID).
        capsys: Output capture.
    """
    assert cli.main(["cancel", "robot2", "--timeout", "1"]) == 2
    assert "/fleet_runner/cancel/robot2 not available" in capsys.readouterr().out
    assert cli.main(["cancel"]) == 2
