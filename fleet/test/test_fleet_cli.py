"""CLI tests that need no simulation: validate, allocate, schema, plot, cancel without a runner.

Bad input (mission files, arguments, the ROS environment) is checked through real ``fleet``
processes: exit status 2, one line per problem, never a traceback.
"""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from fleet import cli
from fleet.core.mission import MAX_FILE_BYTES, load_mission
from fleet.core.report import plan_mission, write_report

MISSIONS = Path(__file__).resolve().parents[2] / "missions"
#: The installed console script; ``python -m fleet.cli`` when the overlay is not on PATH.
FLEET = [shutil.which("fleet")] if shutil.which("fleet") else [sys.executable, "-m", "fleet.cli"]


def _fleet(
    args: list[str], env: dict[str, str] | None = None, cwd: Path | None = None
) -> subprocess.CompletedProcess:
    """Run ``fleet ARGS`` to completion (bounded).

    Args:
        args: Arguments after ``fleet``.
        env: Environment (default: this process's).
        cwd: Working directory.

    Returns:
        The finished process with text stdout and stderr.
    """
    return subprocess.run(
        [*FLEET, *args], env=env, cwd=cwd, capture_output=True, text=True, timeout=60, check=False
    )


def test_validate_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Valid files print OK (exit 0); a bad file prints file: path: message (exit 2)."""
    assert cli.main(["validate", str(MISSIONS / "gp2.yaml")]) == 0
    assert "OK (1 robot(s), 3 goal(s))" in capsys.readouterr().out
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: [{name: r1}]\ngoals: {r2: [{x: 1, y: 1}]}\n")
    assert cli.main(["validate", str(bad)]) == 2
    assert capsys.readouterr().err == f"{bad}: goals.r2: unknown robot 'r2' (robots: r1)\n"


def test_run_rejects_a_bad_file_before_anything_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`fleet run` on an invalid mission exits 2 without starting a process or writing a report."""
    bad = tmp_path / "bad.yaml"
    bad.write_text("robots: []\n")
    assert cli.main(["run", str(bad), "--out", str(tmp_path / "out")]) == 2
    assert "robots: List should have at least 1 item" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_allocate_schema_and_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`allocate` prints the pool allocation, `schema` the JSON Schema, `plot` writes a PNG."""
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
    """`fleet cancel` with no runner on the domain says so and exits 2 (bounded wait)."""
    assert cli.main(["cancel", "robot2", "--timeout", "1"]) == 2
    assert "/fleet_runner/cancel/robot2 not available" in capsys.readouterr().out


# (file name, content, expected problem lines as "<field path>: <message fragment>")
BAD_FILES: list[tuple[str, bytes, list[str]]] = [
    ("latin1.yaml", b"name: caf\xe9\n", ["line 1, column 10: not UTF-8 text: byte 0xe9"]),
    (
        "dup.yaml",
        b"robots: [{name: r1}]\ngoals:\n  r1: [{x: 1, y: 1}]\n  r1: [{x: 1, y: 2, y: 3}]\n",
        [
            "goals: duplicate key 'r1' at line 4 (first at line 3)",
            "goals.r1[0]: duplicate key 'y' at line 4 (first at line 4)",
        ],
    ),
    (
        "names.yaml",
        b'name: ../../x\nrobots:\n  - {name: r1, namespace: "/a\\nb"}\n'
        b"  - {name: r2, namespace: /" + b"n" * 300 + b", start: {x: 1.0e+12, y: 0}}\n"
        b"goals: {r1: [{x: 1, y: 1, final_heading: 1.0e+300}]}\n",
        [
            "name: String should match pattern",
            "robots[0].namespace: invalid ROS namespace '/a\\nb'",
            "robots[1].namespace: invalid ROS namespace '/nnnn",
            "robots[1].start.x: Input should be less than or equal to 1000",
        ],
    ),
    (
        "workspace.yaml",
        b"workspace: {x_min: -1, x_max: 1, y_min: -1, y_max: 1}\nrobots: [{name: r1}]\n"
        b"goals: {r1: [{x: 0.5, y: 0}, {x: 2.0, y: 0}]}\n",
        ["goals.r1[1]: goal 1 (2, 0) of robot 'r1' is outside the workspace"],
    ),
]


def _problem_lines(stderr: str, path: Path) -> list[str]:
    """The ``<field path>: <message>`` parts of the lines about one file.

    Args:
        stderr: The command's error output.
        path: The file.

    Returns:
        The parts after ``<path>: ``, in order.
    """
    prefix = f"{path}: "
    return [line[len(prefix) :] for line in stderr.splitlines() if line.startswith(prefix)]


def test_validate_reports_every_problem_of_every_file(tmp_path: Path) -> None:
    """``fleet validate`` on several bad files and a good one: exit 2, one line per problem."""
    paths = []
    for name, content, _ in BAD_FILES:
        (tmp_path / name).write_bytes(content)
        paths.append(tmp_path / name)
    proc = _fleet(["validate", *map(str, paths), str(MISSIONS / "gp2.yaml")])
    assert proc.returncode == 2, proc
    assert "Traceback" not in proc.stderr
    assert proc.stdout == f"{MISSIONS / 'gp2.yaml'}: OK (1 robot(s), 3 goal(s))\n"
    assert len(proc.stderr.splitlines()) == sum(len(expected) for _, _, expected in BAD_FILES)
    for path, (_, _, expected) in zip(paths, BAD_FILES, strict=True):
        lines = _problem_lines(proc.stderr, path)
        assert len(lines) == len(expected), lines
        for line, fragment in zip(lines, expected, strict=True):
            assert line.startswith(fragment), (line, fragment)


def test_oversized_file_is_refused_by_every_command(tmp_path: Path) -> None:
    """A file over the size limit: one line, exit 2, for validate, allocate and run."""
    big = tmp_path / "big.yaml"
    big.write_bytes(b"#" * (MAX_FILE_BYTES + 1))
    for command in (["validate"], ["allocate"], ["run", "--out", str(tmp_path / "out")]):
        args = [*command, str(big)] if command[0] != "run" else ["run", str(big), *command[1:]]
        proc = _fleet(args)
        assert proc.returncode == 2, proc
        assert "Traceback" not in proc.stderr
        assert _problem_lines(proc.stderr, big) == [
            f"(file): too large: {MAX_FILE_BYTES + 1:,} bytes; mission files are limited to "
            f"{MAX_FILE_BYTES:,} bytes"
        ]
    assert not (tmp_path / "out").exists()


def test_heading_normalisation_is_noted(tmp_path: Path) -> None:
    """A heading far outside (-pi, pi] is normalised on load, and ``validate`` says so."""
    path = tmp_path / "h.yaml"
    path.write_text("robots: [{name: r1}]\ngoals: {r1: [{x: 1, y: 0, final_heading: 1.0e+300}]}\n")
    proc = _fleet(["validate", str(path)])
    assert proc.returncode == 0, proc
    assert _problem_lines(proc.stderr, path) == [
        "goals.r1[0].final_heading: note: heading 1e+300 rad normalised to -0.723427 rad"
    ]


# (arguments, fragment of the argparse error line)
BAD_ARGUMENTS: list[tuple[list[str], str]] = [
    (["cancel", "robot1", "--all"], "argument --all: not allowed with argument robot"),
    (["cancel"], "one of the arguments robot --all is required"),
    (["cancel", "robot-1"], "argument robot: invalid robot name 'robot-1'"),
    (["cancel", "--all", "--runner", "bad//name"], "invalid runner node name 'bad//name'"),
    (["cancel", "--all", "--runner", "/ns/"], "invalid runner node name '/ns/'"),
    (["cancel", "--all", "--timeout", "nan"], "argument --timeout: 'nan' is not a positive"),
    (["cancel", "--all", "--timeout", "0"], "argument --timeout: '0' is not a positive"),
    (["run", "M", "--rtf", "nan"], "argument --real-time-factor/--rtf: 'nan' is not a finite"),
    (["run", "M", "--rtf", "-2"], "argument --real-time-factor/--rtf: '-2' is not a finite"),
    (["run", "M", "--rtf", "inf"], "argument --real-time-factor/--rtf: 'inf' is not a finite"),
    (["run", "M", "--pacing", "realtime", "--rtf", "0"], "--pacing realtime needs --rtf > 0"),
    (["serve", "M", "--rtf", "0"], "--pacing realtime needs --rtf > 0"),  # serve: realtime
    (["run", "M", "--pacing", "fast"], "argument --pacing: invalid choice: 'fast'"),
    (["run", "M", "--timeout", "nan"], "argument --timeout: 'nan' is not a number of seconds"),
    (["run", "M", "--timeout", "-1"], "argument --timeout: '-1' is not a number of seconds"),
    (["run", "M", "--server-timeout", "0"], "argument --server-timeout: '0' is not a positive"),
    (["runner", "M", "--feedback-timeout", "-5"], "argument --feedback-timeout: '-5' is not"),
    (["run", "M", "--server-processes", "-1"], "argument --server-processes: '-1' is not"),
    (["run", "M", "--foxglove=70000"], "argument --foxglove: '70000' is not a TCP port 0-65535"),
    (["serve", "M", "--foxglove=-1"], "argument --foxglove: '-1' is not a TCP port 0-65535"),
    (["run", "--foxglove", "M"], "is not a TCP port 0-65535"),  # PORT takes the next word
]


@pytest.mark.parametrize(
    ("args", "expected"), BAD_ARGUMENTS, ids=["_".join(a) for a, _ in BAD_ARGUMENTS]
)
def test_bad_arguments_are_usage_errors(tmp_path: Path, args: list[str], expected: str) -> None:
    """Invalid or contradicting arguments: exit 2 before anything starts, one error line.

    ``M`` in ``args`` stands for a valid mission; the working directory is ``tmp_path``, where
    nothing may be written.
    """
    args = [str(MISSIONS / "gp2.yaml") if a == "M" else a for a in args]
    proc = _fleet(args, cwd=tmp_path)
    assert proc.returncode == 2, proc
    assert "Traceback" not in proc.stderr
    errors = [line for line in proc.stderr.splitlines() if ": error: " in line]
    assert len(errors) == 1 and expected in errors[0], proc.stderr
    assert list(tmp_path.iterdir()) == []


def test_ros_environment_errors_are_one_line(ros_env: dict[str, str], tmp_path: Path) -> None:
    """A bad ROS_DOMAIN_ID or an unusable security keystore: one line, exit 2, no traceback."""
    cases = [
        ({"ROS_DOMAIN_ID": "300"}, "ROS_DOMAIN_ID='300' is not an integer from 0 to 232"),
        ({"ROS_DOMAIN_ID": "abc"}, "ROS_DOMAIN_ID='abc' is not an integer from 0 to 232"),
        (
            {
                "ROS_SECURITY_ENABLE": "true",
                "ROS_SECURITY_STRATEGY": "Enforce",
                "ROS_SECURITY_KEYSTORE": str(tmp_path / "missing"),
            },
            "cannot start ROS: failed to initialize rcl: SECURITY ERROR: directory "
            f"'{tmp_path / 'missing'}/enclaves' does not exist.",
        ),
    ]
    for extra, expected in cases:
        proc = _fleet(["cancel", "robot1", "--timeout", "1"], env={**ros_env, **extra})
        assert proc.returncode == 2, (extra, proc)
        assert "Traceback" not in proc.stderr
        lines = [line for line in proc.stderr.splitlines() if line.startswith("fleet cancel:")]
        assert lines == [f"fleet cancel: {expected}"], proc.stderr


def test_plot_of_a_bad_report_is_one_line(tmp_path: Path) -> None:
    """``fleet plot`` of a missing file or of something that is no report: one line, exit 2."""
    not_json = tmp_path / "mission.json"
    not_json.write_text("robots: []\n")
    wrong = tmp_path / "wrong.json"
    wrong.write_text('{"mission": "m"}\n')
    for report in (tmp_path / "nope.json", not_json, wrong):
        proc = _fleet(["plot", str(report)])
        assert proc.returncode == 2, proc
        assert "Traceback" not in proc.stderr
        assert proc.stderr.startswith(f"fleet plot: cannot read report {report}: ")
        assert len(proc.stderr.splitlines()) == 1, proc.stderr
    assert not any(p.suffix == ".png" for p in tmp_path.iterdir())


def test_allocate_prints_each_goals_time_bound(capsys: pytest.CaptureFixture[str]) -> None:
    """``fleet allocate`` shows the timeout every goal will run with."""
    assert cli.main(["allocate", str(MISSIONS / "gp2.yaml")]) == 0
    out = capsys.readouterr().out
    assert "rosbot [/]: (5.00, 0.00; 120 s), (-2.50, 4.33; 120 s), (-2.50, -4.33; 120 s)" in out
