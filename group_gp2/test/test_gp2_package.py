"""Package layout, metadata, the team-file generator and the submission archive."""

import ast
import os
import shutil
import subprocess
import types
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest
from gp2_test_utils import PACKAGE_DIR, REPO_DIR

REQUIRED_FILES = [
    "group_gp2/__init__.py",
    "group_gp2/navigate_to_goal_server.py",
    "group_gp2/navigate_to_goal_client.py",
    "group_gp2/scripts/__init__.py",
    "group_gp2/scripts/main_navigate_to_goal_server.py",
    "group_gp2/scripts/main_navigate_to_goal_client.py",
    "launch/gp2.launch.py",
    "config/goals.yaml",
    "resource/group_gp2",
    "package.xml",
    "setup.py",
    "setup.cfg",
    "README.md",
]

#: Set in the environment of the submission's own test run: its copy of the submission tests must
#: not build and run the submission again (a CI run recursed into it five levels deep).
NESTED = "GP2_SUBMISSION_TEST_RUN"
#: The submission tests skip inside that run.
NOT_NESTED = pytest.mark.skipif(
    bool(os.environ.get(NESTED)),
    reason="this run is the submission's own test run (no submission inside it)",
)


def _devkit(name: str) -> types.ModuleType:
    """Import a module of the repository's tooling, or skip where it is not installed.

    Args:
        name: Module name inside ``devkit`` (``team``, ``submission``).

    Returns:
        The imported module; the calling test is skipped inside the GP2 zip, which has no devkit.
    """
    return pytest.importorskip(
        f"devkit.{name}",
        reason="devkit (the repository's tooling) is not importable: not part of the GP2 zip",
    )


def test_layout() -> None:
    """Every file of the course's minimum layout exists, plus a test/ folder."""
    missing = [f for f in REQUIRED_FILES if not (PACKAGE_DIR / f).exists()]
    assert not missing
    assert (PACKAGE_DIR / "test").is_dir()


def test_package_xml() -> None:
    """package.xml: ament_python, Apache-2.0, maintainers with e-mails, every rosdep key."""
    root = ET.parse(PACKAGE_DIR / "package.xml").getroot()
    assert root.get("format") == "3" and root.findtext("name") == "group_gp2"
    assert root.findtext("license") == "Apache-2.0"
    assert len(" ".join(root.findtext("description").split())) > 80
    maintainers = root.findall("maintainer")
    assert maintainers and all("@" in m.get("email", "") and m.text for m in maintainers)
    deps = {e.text for e in root.findall("exec_depend")} | {e.text for e in root.findall("depend")}
    for key in (
        "rclpy",
        "action_msgs",
        "geometry_msgs",
        "nav_msgs",
        "rcl_interfaces",
        "group_gp2_interfaces",
        "python3-scipy",
        "python3-yaml",
        "launch",
        "launch_ros",
        "ament_index_python",
    ):
        assert key in deps, key
    assert root.find("export/build_type").text == "ament_python"


def test_setup_py() -> None:
    """setup.py installs launch/ and config/, registers both executables, carries the metadata."""
    text = (PACKAGE_DIR / "setup.py").read_text()
    tree = ast.parse(text)
    call = next(
        n
        for n in ast.walk(tree)
        if isinstance(n, ast.Call) and getattr(n.func, "id", "") == "setup"
    )
    kw = {k.arg: k.value for k in call.keywords}
    assert ast.literal_eval(kw["license"]) == "Apache-2.0"
    assert len(ast.literal_eval(kw["description"])) > 40
    assert {"maintainer", "maintainer_email"} <= set(kw)
    scripts = ast.literal_eval(kw["entry_points"])["console_scripts"]
    assert sorted(s.split("=")[0].strip() for s in scripts) == [
        "navigate_to_goal_client",
        "navigate_to_goal_server",
    ]
    data = ast.dump(kw["data_files"])
    assert "launch/*.launch.py" in data and "config/*.yaml" in data
    assert "resource/" in data and "package.xml" in data
    assert "script_dir=$base/lib/group_gp2" in (PACKAGE_DIR / "setup.cfg").read_text()


def test_installed_share_and_executables() -> None:
    """After colcon build the launch file, goals.yaml and both executables are installed."""
    # This repository (install/ next to the packages) or a course workspace (ws/src/gp2/...).
    candidates = [
        REPO_DIR / "install" / "group_gp2",
        PACKAGE_DIR.parents[2] / "install" / "group_gp2",
    ]
    install = next((c for c in candidates if c.exists()), None)
    if install is None:
        pytest.skip("not built with colcon in this checkout")
    assert (install / "share/group_gp2/launch/gp2.launch.py").exists()
    assert (install / "share/group_gp2/config/goals.yaml").exists()
    for exe in ("navigate_to_goal_server", "navigate_to_goal_client"):
        assert (install / "lib/group_gp2" / exe).exists()


def test_team_generator_renders_every_file(tmp_path: Path) -> None:
    """One team.yaml fills README, both package.xml files and setup.py; checks catch problems."""
    team = _devkit("team")
    team_file = tmp_path / "team.yaml"
    team_file.write_text(
        "members:\n"
        "  - name: Ada Lovelace\n    email: ada@umd.edu\n"
        "    contributions: Wrote the server. Tested cancel on the sim.\n"
        "  - name: Alan Turing\n    email: alan@umd.edu\n"
        "    contributions: Wrote the client and its tests. Documented the launch file. Done!\n"
    )
    members = team.load_team(team_file)
    assert not team.problems(members)
    readme = team.render_readme(members)
    assert readme.startswith("# Contributions\n")
    assert "**Ada Lovelace** (ada@umd.edu): Wrote the server. Tested cancel on the sim." in readme
    assert readme.count("\n#") == 0, "only the contributions section"
    xml = team.render_package_xml((PACKAGE_DIR / "package.xml").read_text(), members)
    names = [(m.get("email"), m.text) for m in ET.fromstring(xml).findall("maintainer")]
    assert names == [("ada@umd.edu", "Ada Lovelace"), ("alan@umd.edu", "Alan Turing")]
    iface = (REPO_DIR / "group_gp2_interfaces" / "package.xml").read_text()
    assert len(ET.fromstring(team.render_package_xml(iface, members)).findall("maintainer")) == 2
    setup_text = team.render_setup_py((PACKAGE_DIR / "setup.py").read_text(), members)
    namespace: dict[str, object] = {}
    block = setup_text.split(team.PY_BEGIN)[1].split(team.PY_END)[0]
    exec(block, namespace)  # noqa: S102 - the generated block is two assignments
    assert namespace["MAINTAINER"] == "Ada Lovelace, Alan Turing"
    assert namespace["MAINTAINER_EMAIL"] == "ada@umd.edu, alan@umd.edu"

    team_file.write_text(
        "members:\n  - name: PLACEHOLDER name\n    email: x@umd.edu\n    contributions: One.\n"
    )
    found = team.problems(team.load_team(team_file))
    assert any("placeholder" in p for p in found)
    assert any("1 sentence" in p for p in found) and any("2 or 3" in p for p in found)
    team_file.write_text("members:\n  - name: A\n    email: not-an-email\n    contributions: x\n")
    with pytest.raises(ValueError, match="invalid e-mail"):
        team.load_team(team_file)


def test_generated_files_match_team_yaml() -> None:
    """README, package.xml files and setup.py in the repository are in sync with team.yaml."""
    team = _devkit("team")
    if not team.TEAM_FILE.exists():
        pytest.skip("team.yaml is not part of this checkout")
    stale = [p for p in team.check() if "out of date" in p]
    assert not stale


@NOT_NESTED
def test_submission_archive(tmp_path: Path) -> None:
    """The zip holds gp2/ with the two packages and cancel_demo.txt only, no caches."""
    submission = _devkit("submission")
    if not submission.CANCEL_DEMO.exists():
        pytest.skip("cancel_demo.txt not recorded yet")
    # A stray cache inside a package must not be shipped.
    cache = PACKAGE_DIR / "group_gp2" / "__pycache__"
    cache.mkdir(exist_ok=True)
    output = tmp_path / "group_gp2.zip"
    submission.build(output, allow_placeholders=True)
    names = zipfile.ZipFile(output).namelist()
    assert "gp2/cancel_demo.txt" in names
    assert all(n.startswith(("gp2/group_gp2/", "gp2/group_gp2_interfaces/")) or
               n == "gp2/cancel_demo.txt" for n in names)  # fmt: skip
    bad = [n for n in names if "__pycache__" in n or n.endswith(".pyc") or "egg-info" in n]
    assert not bad
    for required in REQUIRED_FILES:
        assert f"gp2/group_gp2/{required}" in names
    assert "gp2/group_gp2_interfaces/action/NavigateToGoal.action" in names
    if submission.team.problems(submission.team.load_team()):
        with pytest.raises(SystemExit, match="refusing to build group_gp2.zip"):
            submission.build(tmp_path / "refused.zip")
        assert not (tmp_path / "refused.zip").exists()


def test_period_stats_has_every_key_also_without_data() -> None:
    """period_stats has every key also with fewer than two stamps (bench_gp2 reads them all)."""
    mission = _devkit("gp2_mission.analysis")
    full = mission.period_stats([0.0, 0.05, 0.10, 0.20])
    keys = {"rate_hz", "mean_period", "p99_abs_period_error", "max_period", "count", "lost_ticks"}
    assert set(full) == keys
    assert full["count"] == 3 and abs(full["max_period"] - 0.10) < 1e-12
    assert full["lost_ticks"] == 1  # 0.10 -> 0.20 skipped the tick at 0.15
    assert abs(full["mean_period"] - 0.2 / 3) < 1e-12
    for stamps in ([], [1.0], [2.0, 2.0]):
        empty = mission.period_stats(stamps)
        assert set(empty) == set(full), stamps
        assert empty["count"] == 0 and empty["max_period"] == 0.0 and empty["rate_hz"] == 0.0
    # Several goals: the pause between two goals is not a control period.
    both = mission.segment_period_stats([[0.0, 0.05, 0.10], [5.0, 5.05]])
    assert both["count"] == 3 and abs(both["max_period"] - 0.05) < 1e-12
    assert mission.segment_period_stats([[], [1.0]]) == mission.period_stats([])


def test_fallback_fixtures_are_the_same_in_both_packages() -> None:
    """Both packages' test folders carry the same fallback conftest.py (each runs on its own)."""
    iface = REPO_DIR / "group_gp2_interfaces" / "test" / "conftest.py"
    if not iface.exists():
        pytest.skip("group_gp2_interfaces is not next to group_gp2 here")
    assert iface.read_text() == (PACKAGE_DIR / "test" / "conftest.py").read_text()


def _env_without(*prefixes: Path) -> dict[str, str]:
    """``os.environ`` without the path entries under ``prefixes`` (the repository's overlay)."""
    env = dict(os.environ)
    for key in ("PYTHONPATH", "AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "COLCON_PREFIX_PATH",
                "LD_LIBRARY_PATH", "PATH"):  # fmt: skip
        if key in env:
            kept = [
                p
                for p in env[key].split(os.pathsep)
                if p and not any(p.startswith(str(prefix)) for prefix in prefixes)
            ]
            env[key] = os.pathsep.join(kept)
    return env


@NOT_NESTED
@pytest.mark.timeout(1200)
def test_submission_builds_and_passes_its_tests_in_a_course_workspace(tmp_path: Path) -> None:
    """The zip, extracted to ``ws/src/gp2`` and colcon-built there, passes its own tests alone.

    Only the zip's files are used: the repository's build and install spaces are removed from the
    environment (the tests import the packages built in the workspace) and there is no root
    conftest.py, so the packages' own fallback fixtures must carry the ROS tests. Launch and sim
    tests may skip there; nothing may fail or error.
    """
    submission = _devkit("submission")
    if not submission.CANCEL_DEMO.exists():
        pytest.skip("cancel_demo.txt not recorded yet")
    if shutil.which("colcon") is None:
        pytest.skip("colcon is not installed")
    archive = tmp_path / "group_gp2.zip"
    submission.build(archive, allow_placeholders=True)
    ws = tmp_path / "ws"
    (ws / "src").mkdir(parents=True)
    with zipfile.ZipFile(archive) as z:
        z.extractall(ws / "src")
    gp2 = ws / "src" / "gp2"
    assert sorted(p.name for p in gp2.iterdir()) == [
        "cancel_demo.txt",
        "group_gp2",
        "group_gp2_interfaces",
    ]
    # --symlink-install puts both install/ and build/ on the paths.
    env = _env_without(REPO_DIR / "install", REPO_DIR / "build")
    env.update(PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0", **{NESTED: "1"})
    build = subprocess.run(
        ["colcon", "build", "--packages-select", "group_gp2_interfaces", "group_gp2"],
        cwd=ws, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert build.returncode == 0, build.stdout + build.stderr
    tests = [str(gp2 / "group_gp2_interfaces" / "test"), str(gp2 / "group_gp2" / "test")]
    results = ws / "results.xml"
    script = (
        "source install/local_setup.bash && "
        "python -c 'import group_gp2, group_gp2_interfaces; "
        "print(group_gp2.__file__); print(group_gp2_interfaces.__file__)' && "
        f"python -m pytest -q -p no:cacheprovider -rs --timeout=300 --junitxml={results} "
        + " ".join(tests)
    )
    run = subprocess.run(
        ["bash", "-c", script], cwd=ws, env=env, capture_output=True, text=True, timeout=1100
    )
    out = run.stdout + run.stderr
    assert run.returncode == 0, out
    first, second = out.splitlines()[:2]
    assert first.startswith(str(ws / "install")) and second.startswith(str(ws / "install")), out
    outcomes = {}
    for case in ET.parse(results).getroot().iter("testcase"):
        kinds = [child.tag for child in case if child.tag in ("failure", "error", "skipped")]
        outcomes[case.get("name")] = kinds[0] if kinds else "passed"
    assert not [n for n, o in outcomes.items() if o in ("failure", "error")], out
    # The tests that need the fallback fixtures ran (not skipped) and passed.
    for name in ("test_goal_feedback_result_round_trip", "test_ctrl_c_cancels_the_active_goal"):
        assert outcomes.get(name) == "passed", (name, out)
