"""Mission tests: shipped files, JSON Schema, malformed files, limits, ROS names, values.

ROS name rules are checked against rclpy's own validators and against real rclpy entities; heading
normalisation and the default time bounds are pure functions tested in milliseconds.
"""

import json
import math
from pathlib import Path

import pytest
import yaml

from fleet.core import mission as mission_module
from fleet.core.mission import (
    MAX_FILE_BYTES,
    MAX_GOALS,
    MAX_ROBOTS,
    MAX_TASKS,
    MAX_YAML_NODES,
    TIMEOUT_FACTOR,
    TIMEOUT_MARGIN,
    FailurePolicy,
    MissionError,
    MissionGoal,
    default_timeout,
    json_schema,
    load_mission,
    normalize_angle,
    predicted_travel_time,
)
from fleet.core.report import plan_mission
from fleet.ros.bringup import write_robots_file
from sim_drake.robot_model import (
    RobotEntry,
    full_name_problem,
    namespace_problem,
    node_name_problem,
)
from sim_drake.robots import load_robots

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
#: The longest namespace every run-time name accepts: 247 - len("/navigate_to_goal_server/
#: set_parameters_atomically").
LONGEST_NS = "/" + "n" * 196
WORKSPACE = {"x_min": -5.0, "x_max": 5.0, "y_min": -4.0, "y_max": 4.0}


def _rejected(path: Path, content: str | dict) -> MissionError:
    """Write YAML text (or dump a document) to ``path``; return the MissionError of loading it."""
    text = content if isinstance(content, str) else yaml.safe_dump(content)
    path.write_text(text, encoding="utf-8")
    with pytest.raises(MissionError) as info:
        load_mission(path)
    return info.value


def _many(n: int, item: str) -> str:
    """A YAML flow list of ``n`` copies of ``item`` (fast to write and to parse).

    Args:
        n: Count.
        item: One YAML flow item.

    Returns:
        The list text.
    """
    return "[" + ", ".join([item] * n) + "]"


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
        "defaults.on_failure: Input should be 'continue', 'abort_robot', 'abort_mission' or "
        "'reassign'",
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
        "task_unknown_robot",
        _mutate({"goals": None, "tasks": [{"name": "t", "x": 1.0, "y": 1.0, "robot": "r9"}]}),
        "tasks[0].robot: unknown robot 'r9' (robots: r1, r2)",
    ),
    (
        "task_deadline_before_start",
        _mutate({"goals": None, "tasks": [{"name": "t", "x": 1.0, "y": 1.0,
                                           "earliest_start": 9.0, "deadline": 5.0}]}),
        "tasks[0].deadline: 5 s is before earliest_start 9 s",
    ),  # fmt: skip
    (
        "task_stop_nan",
        _mutate({"goals": None, "tasks": [{"name": "t", "x": 1.0, "y": 1.0,
                                           "stops": [{"x": 2.0, "y": float("nan")}]}]}),
        "tasks[0].stops[0].y: Input should be a finite number",
    ),  # fmt: skip
    (
        "task_priority_text",
        _mutate({"goals": None, "tasks": [{"name": "t", "x": 1.0, "y": 1.0, "priority": "high"}]}),
        "tasks[0].priority: Input should be a valid integer",
    ),
    (
        "starts_too_close",
        _mutate({"robots": _robots(R1, {**R2, "start": {"x": 0.1, "y": 0.0}})}),
        "robots[1].start: closer than 0.25 m to the start of robots[0] 'r1'",
    ),
    # --- file content (issue 8): encoding, duplicate keys, several documents, control characters
    (
        "not_utf8",
        b"name: caf\xe9\nrobots: [{name: r1}]\n",
        "line 1, column 10: not UTF-8 text: byte 0xe9",
    ),
    ("utf16", "robots: []\n".encode("utf-16"), "line 1, column 1: not UTF-8 text: byte 0xff"),
    (
        "duplicate_top_level_key",
        "robots: [{name: r1}]\ngoals: {r1: [{x: 1, y: 1}]}\nrobots: [{name: r2}]\n",
        "(root): duplicate key 'robots' at line 3 (first at line 1)",
    ),
    (
        "duplicate_goal_list",
        "robots: [{name: r1}]\ngoals:\n  r1: [{x: 1, y: 1}]\n  r1: [{x: 2, y: 2}]\n",
        "goals: duplicate key 'r1' at line 4 (first at line 3)",
    ),
    (
        "duplicate_goal_field",
        "robots: [{name: r1}]\ngoals:\n  r1:\n    - {x: 1, y: 1}\n    - {x: 1, y: 2, y: 3}\n",
        "goals.r1[1]: duplicate key 'y' at line 5 (first at line 5)",
    ),
    (
        "duplicate_start_field",
        "robots:\n  - name: r1\n    start:\n      x: 0\n      x: 1\n      y: 0\n",
        "robots[0].start: duplicate key 'x' at line 5 (first at line 4)",
    ),
    (
        "two_documents",
        "robots: [{name: r1}]\n---\nrobots: [{name: r2}]\n",
        "line 2, column 1: YAML syntax error: but found another document",
    ),
    ("nul_character", "robots: [{name: r1}]\n\x00\n", "line 2: YAML error: unacceptable character"),
    ("python_tag", "robots: !!python/object:os.system {}\n", "YAML syntax error: could not"),
    # --- names: identifiers and the ROS rules rclpy applies
    (
        "mission_name_path",
        _mutate({"name": "../../x"}),
        "name: String should match pattern '^[A-Za-z][A-Za-z0-9_]*$'",
    ),
    ("mission_name_absolute", _mutate({"name": "/tmp/x"}), "name: String should match pattern"),
    ("mission_name_empty", _mutate({"name": ""}), "name: String should match pattern"),
    ("mission_name_long", _mutate({"name": "m" * 65}), "name: String should have at most 64"),
    (
        "robot_name_300",
        _mutate(
            {
                "robots": _robots({**R1, "name": "r" * 300}),
                "goals": None,
                "tasks": [{"name": "t", "x": 1.0, "y": 1.0}],
            }
        ),
        "robots[0].name: String should have at most 64 characters",
    ),  # fmt: skip
    (
        "task_name_path",
        _mutate({"goals": None, "tasks": [{"name": "../t", "x": 1.0, "y": 1.0}]}),
        "tasks[0].name: String should match pattern",
    ),
    (
        "namespace_newline",
        _mutate({"robots": _robots({**R1, "namespace": "/r1\nx"}), "goals": ONE_GOAL}),
        "robots[0].namespace: invalid ROS namespace '/r1\\nx': must contain only letters, "
        "digits, '_' and '/' ('\\n' at index 3)",
    ),
    (
        "namespace_trailing_space",
        _mutate({"robots": _robots({**R1, "namespace": "/r1 "}), "goals": ONE_GOAL}),
        "robots[0].namespace: invalid ROS namespace '/r1 ': must contain only letters",
    ),
    (
        "namespace_double_slash",
        _mutate({"robots": _robots({**R1, "namespace": "/a//b"}), "goals": ONE_GOAL}),
        "robots[0].namespace: invalid ROS namespace '/a//b': must not contain '//'",
    ),
    (
        "namespace_300",
        _mutate({"robots": _robots({**R1, "namespace": "/" + "a" * 299}), "goals": ONE_GOAL}),
        "robots[0].namespace: invalid ROS namespace '/aaaa",
    ),
    (
        "namespace_makes_action_name_too_long",
        _mutate({"robots": _robots({**R1, "namespace": LONGEST_NS + "n"}), "goals": ONE_GOAL}),
        "the run-time name '<ns>/navigate_to_goal_server/set_parameters_atomically' is 248 "
        "characters long; ROS allows 247",
    ),
    (
        "bad_goal_key",
        'robots: [{name: r1}]\ngoals: {"a\\nb": [{x: 1, y: 1}]}\n',
        "goals['a\\nb']: unknown robot 'a\\nb' (robots: r1)",
    ),
    # --- values: absolute bounds, the workspace, absurd tolerances and timeouts
    (
        "goal_far_away",
        _mutate({"goals": {"r1": [{"x": 1.0e6, "y": 0.0}]}}),
        "goals.r1[0].x: Input should be less than or equal to 1000",
    ),
    (
        "start_far_away",
        _mutate({"robots": _robots({**R1, "start": {"x": 0.0, "y": -1.0e12}}), "goals": ONE_GOAL}),
        "robots[0].start.y: Input should be greater than or equal to -1000",
    ),
    (
        "exponent_read_as_text",
        "robots: [{name: r1}]\ngoals: {r1: [{x: 1e12, y: 0}]}\n",
        "goals.r1[0].x: Input should be a valid number (got the string '1e12': YAML 1.1 needs "
        "a decimal point and a signed exponent; write 1.0e+12)",
    ),
    (
        "unsigned_exponent_read_as_text",
        "robots: [{name: r1}]\ngoals: {r1: [{x: 1, y: -2.5E3}]}\n",
        "goals.r1[0].y: Input should be a valid number (got the string '-2.5E3': YAML 1.1 needs "
        "a decimal point and a signed exponent; write -2.5e+3)",
    ),
    (
        "quoted_number",
        "robots: [{name: r1}]\ngoals: {r1: [{x: '1.5', y: 0}]}\n",
        "goals.r1[0].x: Input should be a valid number (got the string '1.5': write numbers "
        "without quotes)",
    ),
    (
        "huge_timeout",
        _mutate({"defaults": {"timeout": 1.0e300}}),
        "defaults.timeout: Input should be less than or equal to 86400",
    ),
    (
        "huge_goal_tolerance",
        _mutate({"goals": {"r1": [{"x": 1.0, "y": 1.0, "goal_tolerance": 1.0e300}]}}),
        "goals.r1[0].goal_tolerance: Input should be less than or equal to 10",
    ),
    (
        "huge_yaw_tolerance",
        _mutate({"defaults": {"yaw_tolerance": 7.0}}),
        "defaults.yaw_tolerance: Input should be less than or equal to 3.14159",
    ),
    (
        "inf_heading",
        "robots: [{name: r1}]\ngoals: {r1: [{x: 1, y: 0, final_heading: -.inf}]}\n",
        "goals.r1[0].final_heading: Input should be a finite number",
    ),
    (
        "workspace_goal_outside",
        _mutate(
            {"workspace": WORKSPACE, "goals": {"r1": [{"x": 1.0, "y": 1.0}, {"x": 6, "y": 0}]}}
        ),
        "goals.r1[1]: goal 1 (6, 0) of robot 'r1' is outside the workspace x [-5, 5] m, "
        "y [-4, 4] m",
    ),
    (
        "workspace_start_outside",
        _mutate(
            {"workspace": WORKSPACE, "robots": _robots(R1, {**R2, "start": {"x": 0, "y": 4.5}})}
        ),
        "robots[1].start: start (0, 4.5) of robot 'r2' is outside the workspace",
    ),
    (
        "workspace_task_outside",
        _mutate(
            {
                "workspace": WORKSPACE,
                "goals": None,
                "tasks": [{"name": "dock", "x": -5.5, "y": 0.0}],
            }
        ),
        "tasks[0]: task 'dock' (-5.5, 0) is outside the workspace",
    ),  # fmt: skip
    (
        "workspace_task_stop_outside",
        _mutate(
            {
                "workspace": WORKSPACE,
                "goals": None,
                "tasks": [{"name": "dock", "x": 0.0, "y": 0.0, "stops": [{"x": 0.0, "y": 9.0}]}],
            }
        ),
        "tasks[0].stops[0]: stop 0 (0, 9) of task 'dock' is outside the workspace",
    ),  # fmt: skip
    (
        "workspace_empty",
        _mutate({"workspace": {**WORKSPACE, "x_max": -5.0}}),
        "workspace: Value error, x_min must be below x_max and y_min below y_max",
    ),
    (
        "workspace_incomplete",
        _mutate({"workspace": {"x_min": 0.0, "x_max": 1.0}}),
        "workspace.y_min: Field required",
    ),
    # --- counts: refused before the items are validated
    (
        "too_many_robots",
        "robots: " + _many(MAX_ROBOTS + 1, "{name: r}") + "\ngoals: {r: [{x: 1, y: 1}]}\n",
        f"robots: {MAX_ROBOTS + 1} robots; at most {MAX_ROBOTS} are allowed",
    ),
    (
        "too_many_goals",
        "robots: [{name: r1}, {name: r2, start: {x: 1, y: 0}}]\ngoals: {r1: "
        + _many(MAX_GOALS // 2, "{x: 1, y: 1}")
        + ", r2: "
        + _many(MAX_GOALS // 2 + 1, "{x: 1, y: 1}")
        + "}\n",
        f"goals: {MAX_GOALS + 1} goals; at most {MAX_GOALS} are allowed",
    ),  # fmt: skip
    (
        "too_many_yaml_values",
        "robots: [{name: r1}]\njunk: " + _many(MAX_YAML_NODES, "1") + "\n",
        f"(file): more than {MAX_YAML_NODES:,} YAML values; not a mission",
    ),
    (
        "too_many_tasks",
        "robots: [{name: r1}]\ntasks: " + _many(MAX_TASKS + 1, "{name: t, x: 1, y: 1}") + "\n",
        f"tasks: {MAX_TASKS + 1} tasks; at most {MAX_TASKS} are allowed",
    ),
]


@pytest.mark.parametrize(("case", "content", "expected"), MALFORMED, ids=[c[0] for c in MALFORMED])
def test_malformed_mission_is_rejected(
    tmp_path: Path, case: str, content: object, expected: str
) -> None:
    """Every malformed file is rejected with its file name, field path and the expected message.

    ``content`` is raw YAML text or a document to dump; ``expected`` is part of the
    ``<field path>: <message>`` line.
    """
    path = tmp_path / f"{case}.yaml"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        text = content if isinstance(content, str) else yaml.safe_dump(content)
        path.write_text(text, encoding="utf-8")
    with pytest.raises(MissionError) as info:
        load_mission(path)
    message = str(info.value)
    assert expected in message, message
    lines = message.splitlines()
    assert len(lines) == len(info.value.problems)  # one line per problem, whatever the values
    assert all(line.startswith(f"{path}: ") for line in lines), lines


def test_table_is_large_enough() -> None:
    """The issue asks for at least 15 malformed files."""
    assert len(MALFORMED) >= 15
    assert len({case for case, _, _ in MALFORMED}) == len(MALFORMED)


def test_missing_file_names_the_file(tmp_path: Path) -> None:
    """A file that does not exist is an error naming it."""
    with pytest.raises(MissionError, match=r"nope\.yaml: \(file\): cannot read"):
        load_mission(tmp_path / "nope.yaml")


def test_all_problems_reported_at_once(tmp_path: Path) -> None:
    """Several independent problems are all listed, one line each."""
    doc = _mutate({"goals": {"r1": [{"x": "a", "y": math.nan}], "r2": [{"x": 1.0}]}})
    assert len(_rejected(tmp_path / "many.yaml", doc).problems) == 3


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
    """Goal policy beats robot policy beats the default; namespaces get one leading slash."""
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


def test_every_problem_of_a_file_is_listed(tmp_path: Path) -> None:
    """Independent problems anywhere in the document each get their own line."""
    text = (
        "name: ../out\n"
        "robots:\n"
        '  - {name: r1, namespace: "/a b"}\n'
        "  - {name: r-2, start: {x: 1.0e+12, y: 0}}\n"
        "goals: {r1: [{x: .nan, y: 0, timeout: -1}]}\n"
    )
    error = _rejected(tmp_path / "many.yaml", text)
    fields = [loc for loc, _ in error.problems]
    assert fields == [
        "name", "robots[0].namespace", "robots[1].name", "robots[1].start.x", "goals.r1[0].x",
        "goals.r1[0].timeout",
    ]  # fmt: skip
    assert len(str(error).splitlines()) == 6


def test_every_duplicate_key_is_listed(tmp_path: Path) -> None:
    """Duplicate keys at several levels are all reported, in file order, with both lines."""
    text = (
        "name: d\n"
        "name: e\n"
        "robots: [{name: r1, name: r2}]\n"
        "goals:\n"
        "  r1: [{x: 1, y: 1}]\n"
        "  r1: [{x: 2, y: 2}]\n"
    )
    assert _rejected(tmp_path / "dups.yaml", text).problems == [
        ("(root)", "duplicate key 'name' at line 2 (first at line 1)"),
        ("robots[0]", "duplicate key 'name' at line 3 (first at line 3)"),
        ("goals", "duplicate key 'r1' at line 6 (first at line 5)"),
    ]


def test_merge_keys_and_aliases_are_not_duplicates(tmp_path: Path) -> None:
    """A YAML merge key may be overridden, and an alias used twice is not a duplicate."""
    text = (
        "robots:\n"
        "  - {name: r1, namespace: /r1}\n"
        "  - {name: r2, namespace: /r2, start: {x: 1, y: 0}}\n"
        "goals:\n"
        "  r1:\n"
        "    - &g {x: 1, y: 1, timeout: 20}\n"
        "    - {<<: *g, x: 2}\n"
        "  r2: [*g]\n"
    )
    path = tmp_path / "merge.yaml"
    path.write_text(text, encoding="utf-8")
    mission = load_mission(path)
    assert [(g.x, g.timeout) for g in mission.goals["r1"]] == [(1.0, 20.0), (2.0, 20.0)]


def test_size_limit_is_checked_before_parsing(tmp_path: Path) -> None:
    """A file one byte over the limit is refused unread: its content is never decoded or parsed.

    The oversized file is not UTF-8 and not YAML, so any attempt to decode or parse it would give
    another error than "too large". A valid file padded to exactly the limit still loads.
    """
    big = tmp_path / "big.yaml"
    big.write_bytes(b"robots: [\xff" + b" " * (MAX_FILE_BYTES - 9))
    assert big.stat().st_size == MAX_FILE_BYTES + 1
    with pytest.raises(MissionError) as info:
        load_mission(big)
    assert info.value.problems == [
        ("(file)", f"too large: {MAX_FILE_BYTES + 1:,} bytes; mission files are limited to "
         f"{MAX_FILE_BYTES:,} bytes"),
    ]  # fmt: skip
    head = "robots: [{name: r1}]\ngoals: {r1: [{x: 1, y: 1}]}\n#"
    limit = tmp_path / "limit.yaml"
    limit.write_text(head + "x" * (MAX_FILE_BYTES - len(head) - 1) + "\n", encoding="utf-8")
    assert limit.stat().st_size == MAX_FILE_BYTES
    assert load_mission(limit).robots[0].name == "r1"


def test_size_limit_holds_for_files_without_a_size() -> None:
    """A character device reports size 0: reading stops one byte past the limit."""
    with pytest.raises(MissionError, match=r"/dev/zero: \(file\): too large: more than"):
        load_mission("/dev/zero")


def test_a_directory_is_a_one_line_error(tmp_path: Path) -> None:
    """A folder given as the mission file is reported, not raised."""
    with pytest.raises(MissionError, match=r": \(file\): cannot read: Is a directory"):
        load_mission(tmp_path)


# --------------------------------------------------------------------------- ROS name rules
NAMES = [
    "/", "", "a", "/a", "/a/", "/a//b", "/a/b", "/_a", "/a_", "/a__b", "/1a", "/a/1b", "/a1/b2",
    "/a-b", "/a b", "/a\nb", "/a.b", "/~", "/~/a", "/{a}", "/ä", "/A/B_c", "//", "a/b",
    "/" + "a" * 244, "/" + "a" * 245, "/" + "a" * 246, "/" + "a" * 247, "/" + "a" * 300,
    "a" * 255, "a" * 256, "_a", "1a", "a1",
]  # fmt: skip


@pytest.mark.parametrize("name", NAMES, ids=[repr(n)[:20] for n in NAMES])
def test_ros_name_rules_match_rclpy(name: str) -> None:
    """The pure validators accept exactly what rclpy's validators accept."""
    from rclpy.exceptions import NameValidationException
    from rclpy.validate_full_topic_name import validate_full_topic_name
    from rclpy.validate_namespace import validate_namespace
    from rclpy.validate_node_name import validate_node_name

    for ours, theirs in (
        (full_name_problem, validate_full_topic_name),
        (namespace_problem, validate_namespace),
        (node_name_problem, validate_node_name),
    ):
        try:
            rclpy_ok = theirs(name)
        except NameValidationException:
            rclpy_ok = False
        assert (ours(name) is None) == rclpy_ok, (ours.__name__, name, ours(name))


def test_names_that_validate_can_be_created_in_rclpy(ros_context: object, tmp_path: Path) -> None:
    """At the longest accepted namespace and robot name, rclpy creates everything a run creates.

    The server node in the namespace (with its parameter services and action server), the
    runner's action client and its cancel service: exactly what a run creates. One character
    more and the mission is rejected, and rclpy indeed refuses the server node.
    """
    import rclpy
    from rclpy.action import ActionClient, ActionServer
    from rclpy.exceptions import InvalidServiceNameException
    from std_srvs.srv import Trigger

    from group_gp2_interfaces.action import NavigateToGoal

    robot = "r" * mission_module.MAX_NAME_LENGTH
    doc = {
        "robots": [{"name": robot, "namespace": LONGEST_NS}],
        "goals": {robot: [{"x": 1, "y": 1}]},
    }
    path = tmp_path / "long.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    ns = load_mission(path).robots[0].namespace
    server = rclpy.create_node("navigate_to_goal_server", namespace=ns, context=ros_context)
    runner = rclpy.create_node("fleet_runner", context=ros_context)
    try:
        ActionServer(server, NavigateToGoal, "navigate_to_goal", lambda handle: None)
        ActionClient(runner, NavigateToGoal, f"{ns}/navigate_to_goal")
        runner.create_service(Trigger, f"~/cancel/{robot}", lambda req, res: res)
    finally:
        server.destroy_node()
        runner.destroy_node()
    doc["robots"][0]["namespace"] = LONGEST_NS + "n"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    with pytest.raises(MissionError, match="set_parameters_atomically' is 248 characters"):
        load_mission(path)
    with pytest.raises(InvalidServiceNameException, match="set_parameters_atomically"):
        rclpy.create_node(
            "navigate_to_goal_server", namespace=LONGEST_NS + "n", context=ros_context
        )


# --------------------------------------------------------------------------- headings
HEADINGS = [
    # (written, loaded)
    (0.0, 0.0),
    (math.pi, math.pi),
    (-math.pi, math.pi),  # the interval is (-pi, pi]
    (3 * math.pi, math.pi),
    (-3 * math.pi, math.pi),
    (7.0, 7.0 - 2 * math.pi),
    (-7.0, -7.0 + 2 * math.pi),
    (3.1415927, 3.1415927 - 2 * math.pi),  # pi written with 8 digits is just above pi
    (2.0943951, 2.0943951),
    (1.0e300, math.remainder(1.0e300, 2 * math.pi)),
    (-1.0e300, math.remainder(-1.0e300, 2 * math.pi)),
]


@pytest.mark.parametrize(("written", "loaded"), HEADINGS)
def test_headings_are_normalised_on_load(tmp_path: Path, written: float, loaded: float) -> None:
    """final_heading and start yaw land in (-pi, pi]; a real wrap (beyond 2 pi) is noted."""
    assert -math.pi < normalize_angle(written) <= math.pi
    assert normalize_angle(written) == pytest.approx(loaded, abs=1e-12)
    doc = _mutate({"goals": {"r1": [{"x": 1.0, "y": 1.0, "final_heading": written}]}})
    doc["robots"][0]["start"]["yaw"] = written
    path = tmp_path / "h.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    mission = load_mission(path)
    assert mission.goals["r1"][0].final_heading == normalize_angle(written)
    assert mission.robots[0].start.yaw == normalize_angle(written)
    wrapped = abs(written) > 2 * math.pi
    notes = [loc for loc, _ in mission.notes]
    assert notes == (["robots[0].start.yaw", "goals.r1[0].final_heading"] if wrapped else [])


# --------------------------------------------------------------------------- time bounds
TRAVEL = [
    # (start x, y, yaw), goal (x, y, final_heading), predicted s: distance / 0.5 + turns / 1.0
    ((0.0, 0.0, 0.0), (5.0, 0.0, 0.0), 10.0),
    ((0.0, 0.0, 0.0), (0.0, 2.0, math.pi / 2), 4.0 + math.pi / 2),
    ((0.0, 0.0, 0.0), (-1.0, 0.0, 0.0), 2.0 + 2 * math.pi),  # turn around and back
    ((0.0, 0.0, 0.0), (0.0, 0.0, math.pi / 2), math.pi / 2),  # turn in place only
    ((0.0, 0.0, 3.0), (0.0, 0.0, -3.0), 2 * math.pi - 6.0),  # the short way round
    ((5.0, 0.0, 0.0), (-2.5, 4.330127, 2.0943951), 2 * math.sqrt(75.0) + math.pi),  # GP2 leg 2
]


@pytest.mark.parametrize(("start", "goal", "predicted"), TRAVEL)
def test_default_timeout_follows_the_predicted_travel(
    start: tuple[float, float, float], goal: tuple[float, float, float], predicted: float
) -> None:
    """The default bound is factor x (distance / MAX_LINEAR + turns / MAX_ANGULAR) + margin."""
    spec = MissionGoal(x=goal[0], y=goal[1], final_heading=goal[2])
    assert predicted_travel_time(start, spec) == pytest.approx(predicted, abs=1e-6)
    bound = default_timeout(start, spec)
    assert bound == pytest.approx(TIMEOUT_FACTOR * predicted + TIMEOUT_MARGIN, abs=1e-6)
    assert math.isfinite(bound) and bound >= TIMEOUT_MARGIN


def test_speed_limits_are_the_gp2_controllers() -> None:
    """The prediction uses the GP2 controller's speed limits."""
    from group_gp2 import controller

    assert (mission_module.MAX_LINEAR, mission_module.MAX_ANGULAR) == (
        controller.MAX_LINEAR,
        controller.MAX_ANGULAR,
    )


def _controller_time(start: tuple[float, float, float], goal: tuple[float, float, float]) -> float:
    """Drive the GP2 controller to a goal on an ideal unicycle with the sim's acceleration limits.

    Args:
        start: Start pose.
        goal: Goal pose.

    Returns:
        Time until the controller reports the goal reached (s, 20 Hz ticks).
    """
    from group_gp2.controller import CONTROL_RATE_HZ, Gains, Phase, compute_command
    from sim_drake.rosbot import DiffDriveParams

    limits, gains, dt = DiffDriveParams(), Gains(), 1.0 / CONTROL_RATE_HZ
    x, y, yaw = start
    v = w = t = 0.0
    phase = Phase.POSITION
    while t < 1000.0:
        cmd = compute_command(x, y, yaw, *goal, gains, phase)
        if cmd.reached:
            return t
        phase = cmd.phase
        dv, dw = limits.max_linear_acceleration * dt, limits.max_angular_acceleration * dt
        v += min(dv, max(-dv, cmd.v - v))
        w += min(dw, max(-dw, cmd.w - w))
        x, y, yaw, t = x + v * math.cos(yaw) * dt, y + v * math.sin(yaw) * dt, yaw + w * dt, t + dt
    return math.inf


@pytest.mark.parametrize(("start", "goal", "predicted"), TRAVEL)
def test_default_timeout_leaves_room_for_the_real_controller(
    start: tuple[float, float, float], goal: tuple[float, float, float], predicted: float
) -> None:
    """The GP2 controller (ideal robot, sim acceleration limits) arrives well within the bound.

    The prediction is a lower bound of the controller's time, and the bound is at least twice it.
    """
    took = _controller_time(start, goal)
    bound = default_timeout(start, MissionGoal(x=goal[0], y=goal[1], final_heading=goal[2]))
    assert predicted <= took <= bound / 2, (predicted, took, bound)


def test_plan_gives_every_goal_a_finite_timeout(tmp_path: Path) -> None:
    """Goal timeout, else mission default, else derived along the planned path (also for pools)."""
    doc = {
        "name": "bounds",
        "robots": [{"name": "r1", "start": {"x": 0.0, "y": 0.0, "yaw": 0.0}}],
        "goals": {"r1": [{"x": 5.0, "y": 0.0}, {"x": 5.0, "y": 0.0, "final_heading": 1.5},
                         {"x": 0.0, "y": 0.0, "timeout": 7.0}]},
    }  # fmt: skip
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    report, _ = plan_mission(load_mission(path), path)
    assert [g.timeout for g in report.goals] == pytest.approx(
        [TIMEOUT_FACTOR * 10.0 + TIMEOUT_MARGIN, TIMEOUT_FACTOR * 1.5 + TIMEOUT_MARGIN, 7.0]
    )
    doc["defaults"] = {"timeout": 60.0}
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    report, _ = plan_mission(load_mission(path), path)
    assert [g.timeout for g in report.goals] == [60.0, 60.0, 7.0]
    pool = MISSIONS / "task_pool.yaml"
    text = pool.read_text(encoding="utf-8").replace("  timeout: 90.0\n", "")
    path.write_text(text, encoding="utf-8")
    report, _ = plan_mission(load_mission(path), path)
    assert all(math.isfinite(g.timeout) and g.timeout > TIMEOUT_MARGIN for g in report.goals)


def test_the_sim_reads_the_robots_of_a_mission_as_the_mission_does(tmp_path: Path) -> None:
    """One robot model: the robots file fleet writes loads in the sim with the same entries."""
    doc = _mutate({"robots": _robots({**R1, "namespace": "r1/"}, R2), "goals": ONE_GOAL})
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    mission = load_mission(path)
    robots = load_robots(write_robots_file(mission, tmp_path / "robots.yaml"))
    assert [r.model_dump() for r in robots.robots] == [
        RobotEntry.model_validate(r.model_dump(exclude={"on_failure"})).model_dump()
        for r in mission.robots
    ]
    assert [r.namespace for r in robots.robots] == ["/r1", "/r2"]
    assert all(isinstance(r, RobotEntry) for r in mission.robots)
