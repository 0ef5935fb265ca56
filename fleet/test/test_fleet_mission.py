"""Mission schema tests: shipped missions, JSON Schema, and a table of malformed files."""

import json
import math
from pathlib import Path

import pytest
import yaml

from fleet.mission import FailurePolicy, MissionError, json_schema, load_mission

MISSIONS = Path(__file__).resolve().parents[2] / "missions"

GOOD = {
    "robots": [
        {"name": "r1", "namespace": "/r1", "start": {"x": 0.0, "y": 0.0, "yaw": 0.0}},
        {"name": "r2", "namespace": "/r2", "start": {"x": 1.0, "y": 0.0}},
    ],
    "goals": {"r1": [{"x": 1.0, "y": 2.0, "final_heading": 0.5}], "r2": [{"x": 3, "y": 4}]},
}


def _mutate(change: dict) -> dict:
    """Return a deep copy of GOOD with top-level keys replaced (None deletes a key).

    Args:
        change: Keys to set; a None value removes the key.

    Returns:
        The new mission document.
    """
    doc = json.loads(json.dumps(GOOD))
    for key, value in change.items():
        if value is None:
            doc.pop(key, None)
        else:
            doc[key] = value
    return doc


def _robots(*entries: dict) -> list[dict]:
    """Robots list helper.

    Args:
        *entries: Robot entries.

    Returns:
        The list.
    """
    return list(entries)


R1 = {"name": "r1", "namespace": "/r1"}
R2 = {"name": "r2", "namespace": "/r2", "start": {"x": 2.0, "y": 0.0}}
ONE_GOAL = {"r1": [{"x": 1.0, "y": 1.0}]}

# (case id, file text or document, expected "<field path>: <message>" fragment)
MALFORMED: list[tuple[str, object, str]] = [
    ("empty_file", "", "(root): mission file is empty"),
    ("root_is_list", "- a\n- b\n", "(root): expected a mapping, got list"),
    ("yaml_syntax", "robots: [\n  {name: r1\n", "YAML syntax error"),
    ("missing_robots", _mutate({"robots": None}), "robots: Field required"),
    (
        "robots_not_list",
        _mutate({"robots": {"name": "r1"}}),
        "robots: Input should be a valid list",
    ),
    ("empty_robots", _mutate({"robots": []}), "robots: List should have at least 1 item"),
    (
        "duplicate_names",
        _mutate({"robots": _robots(R1, {**R2, "name": "r1"})}),
        "robots[1].name: duplicate robot name 'r1' (also robots[0])",
    ),
    (
        "duplicate_namespaces",
        _mutate({"robots": _robots(R1, {**R2, "namespace": "r1/"}), "goals": ONE_GOAL}),
        "robots[1].namespace: duplicate namespace '/r1' (also robots[0])",
    ),
    (
        "two_root_namespaces",
        _mutate({"robots": _robots({"name": "r1"}, {**R2, "namespace": ""}), "goals": ONE_GOAL}),
        "robots[1].namespace: duplicate namespace '/'",
    ),
    (
        "invalid_namespace",
        _mutate({"robots": _robots({**R1, "namespace": "/1bad"}), "goals": ONE_GOAL}),
        "robots[0].namespace: invalid ROS namespace '/1bad'",
    ),
    (
        "invalid_robot_name",
        _mutate({"robots": _robots({**R1, "name": "robot-1"})}),
        "robots[0].name: String should match pattern",
    ),
    (
        "nan_goal",
        "robots: [{name: r1}]\ngoals: {r1: [{x: .nan, y: 0}]}\n",
        "goals.r1[0].x: Input should be a finite number",
    ),
    (
        "inf_start",
        "robots: [{name: r1, start: {x: 0, y: .inf}}]\ngoals: {r1: [{x: 1, y: 0}]}\n",
        "robots[0].start.y: Input should be a finite number",
    ),
    (
        "string_coordinate",
        _mutate({"goals": {"r1": [{"x": "5.0", "y": 0.0}]}}),
        "goals.r1[0].x: Input should be a valid number",
    ),
    (
        "bool_heading",
        _mutate({"goals": {"r1": [{"x": 5.0, "y": 0.0, "final_heading": True}]}}),
        "goals.r1[0].final_heading: Input should be a valid number",
    ),
    (
        "missing_y",
        _mutate({"goals": {"r1": [{"x": 5.0}]}}),
        "goals.r1[0].y: Field required",
    ),
    (
        "unknown_robot",
        _mutate({"goals": {"r9": [{"x": 1.0, "y": 1.0}]}}),
        "goals.r9: unknown robot 'r9' (robots: r1, r2)",
    ),
    (
        "empty_goal_list",
        _mutate({"goals": {"r1": []}}),
        "goals.r1: List should have at least 1 item",
    ),
    (
        "goals_and_tasks",
        _mutate({"tasks": [{"name": "t1", "x": 1.0, "y": 1.0}]}),
        "(root): give either 'goals' or 'tasks', not both",
    ),
    ("no_work", _mutate({"goals": None}), "(root): no work: give either 'goals'"),
    (
        "typo_field",
        _mutate({"goals": {"r1": [{"x": 1.0, "y": 1.0, "goal_tolerence": 0.2}]}}),
        "goals.r1[0].goal_tolerence: Extra inputs are not permitted",
    ),
    (
        "negative_tolerance",
        _mutate({"goals": {"r1": [{"x": 1.0, "y": 1.0, "goal_tolerance": -0.1}]}}),
        "goals.r1[0].goal_tolerance: Input should be greater than 0",
    ),
    (
        "zero_timeout",
        _mutate({"defaults": {"timeout": 0}}),
        "defaults.timeout: Input should be greater than 0",
    ),
    (
        "bad_policy",
        _mutate({"defaults": {"on_failure": "retry"}}),
        "defaults.on_failure: Input should be 'continue', 'abort_robot' or 'abort_mission'",
    ),
    (
        "duplicate_tasks",
        _mutate(
            {
                "goals": None,
                "tasks": [{"name": "t", "x": 1.0, "y": 1.0}, {"name": "t", "x": 2.0, "y": 1.0}],
            }
        ),
        "tasks[1].name: duplicate task name 't' (also tasks[0])",
    ),
    ("empty_tasks", _mutate({"goals": None, "tasks": []}), "tasks: List should have at least 1"),
    (
        "starts_too_close",
        _mutate({"robots": _robots(R1, {**R2, "start": {"x": 0.1, "y": 0.0}})}),
        "robots[1].start: closer than 0.25 m to the start of robots[0] 'r1'",
    ),
]


@pytest.mark.parametrize(("case", "content", "expected"), MALFORMED, ids=[c[0] for c in MALFORMED])
def test_malformed_mission_is_rejected(
    tmp_path: Path, case: str, content: object, expected: str
) -> None:
    """Every malformed file is rejected with its file name, field path and the expected message.

    Args:
        tmp_path: Per-test folder.
        case: Case id (the file name).
        content: Raw YAML text or a document to dump.
        expected: Fragment of the expected ``<field path>: <message>`` line.
    """
    path = tmp_path / f"{case}.yaml"
    text = content if isinstance(content, str) else yaml.safe_dump(content)
    path.write_text(text, encoding="utf-8")
    with pytest.raises(MissionError) as info:
        load_mission(path)
    message = str(info.value)
    assert expected in message, message
    line = next(line for line in message.splitlines() if expected in line)
    assert line.startswith(f"{path}: "), line


def test_table_is_large_enough() -> None:
    """The issue asks for at least 15 malformed files."""
    assert len(MALFORMED) >= 15


def test_missing_file_names_the_file(tmp_path: Path) -> None:
    """A file that does not exist is an error naming it.

    Args:
        tmp_path: Per-test folder.
    """
    with pytest.raises(MissionError, match=r"nope\.yaml: \(file\): cannot read"):
        load_mission(tmp_path / "nope.yaml")


def test_all_problems_reported_at_once(tmp_path: Path) -> None:
    """Several independent problems are all listed, one line each.

    Args:
        tmp_path: Per-test folder.
    """
    doc = _mutate({"goals": {"r1": [{"x": "a", "y": math.nan}], "r2": [{"x": 1.0}]}})
    path = tmp_path / "many.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    with pytest.raises(MissionError) as info:
        load_mission(path)
    assert len(info.value.problems) == 3


def test_shipped_missions_are_valid() -> None:
    """Every file in missions/ validates; gp2.yaml is exactly the GP2 triangle in the root ns."""
    files = sorted(MISSIONS.glob("*.yaml"))
    assert {f.stem for f in files} >= {"gp2", "triangle_3robots", "swap", "task_pool"}
    for f in files:
        load_mission(f)
    gp2 = load_mission(MISSIONS / "gp2.yaml")
    assert [r.namespace for r in gp2.robots] == [""]
    goals = [(g.x, g.y, g.final_heading) for g in gp2.goals[gp2.robots[0].name]]
    assert goals == [(5.0, 0.0, 0.0), (-2.5, 4.330127, 2.0943951), (-2.5, -4.330127, -2.0943951)]
    tri = load_mission(MISSIONS / "triangle_3robots.yaml")
    assert len({(r.start.x, r.start.y) for r in tri.robots}) == 3
    assert load_mission(MISSIONS / "task_pool.yaml").tasks


def test_policy_resolution_and_namespace_normalisation(tmp_path: Path) -> None:
    """Goal policy overrides robot policy overrides the default; namespaces get one leading slash.

    Args:
        tmp_path: Per-test folder.
    """
    doc = _mutate({"defaults": {"on_failure": "abort_mission"}})
    doc["robots"][0]["namespace"] = "r1/"
    doc["robots"][1]["on_failure"] = "continue"
    doc["goals"]["r1"][0]["on_failure"] = "abort_robot"
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    mission = load_mission(path)
    assert mission.robots[0].namespace == "/r1"
    assert mission.policy_for("r1", mission.goals["r1"][0]) == FailurePolicy.ABORT_ROBOT
    assert mission.policy_for("r2", mission.goals["r2"][0]) == FailurePolicy.CONTINUE


def test_json_schema_export_is_current() -> None:
    """The shipped missions/schema.json is the schema the code exports (run `fleet schema -o`)."""
    schema = json_schema()
    assert schema["type"] == "object" and "robots" in schema["required"]
    shipped = json.loads((MISSIONS / "schema.json").read_text(encoding="utf-8"))
    assert shipped == schema
