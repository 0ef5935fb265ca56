"""The serve task log (real files): append, fsync'd lines, torn last line, resume rules; no ROS."""

import json
import math
import os
import signal
from pathlib import Path

import pytest

from fleet.core.dispatch.events import Task
from fleet.core.eta import default_long_goals, predict, predict_fast
from fleet.core.eta_cache import CachedEta
from fleet.core.eta_hops import default_short_hops
from fleet.core.tasklog import TaskLog, TaskLogError, open_tasks, read_log

GOAL_ID = "ab" * 16


def _accept(log: TaskLog, task: str, robot: str | None = None) -> None:
    """Log an accepted goal at (1, 2, 0.5)."""
    log.write("accepted", task=task, robot=robot, x=1.0, y=2.0, final_heading=0.5, source="client")


def test_every_event_is_one_line_on_disk_before_write_returns(tmp_path: Path) -> None:
    """Each write is a complete JSON line readable by another reader at once (no buffering)."""
    path = tmp_path / "out" / "tasks.jsonl"
    log = TaskLog(path)
    _accept(log, "t1")
    assert path.read_bytes().count(b"\n") == 1
    log.write("assigned", task="t1", robot="r1", previous=None, predicted_finish=math.inf)
    lines = path.read_text().splitlines()
    assert [json.loads(x)["event"] for x in lines] == ["accepted", "assigned"]
    assert json.loads(lines[1])["predicted_finish"] is None  # non-finite -> null, valid JSON
    log.close()
    with pytest.raises(ValueError, match="unknown task log event 'done'"):
        TaskLog(path).write("done", task="t1")


def test_an_unsynced_event_survives_a_kill_of_the_writer(tmp_path: Path) -> None:
    """``sync=False`` defers only the fsync: a SIGKILLed writer's events are all in the file."""
    path = tmp_path / "tasks.jsonl"
    pid = os.fork()
    if pid == 0:  # the child: a batch of accepted goals written unsynced, then killed at once
        log = TaskLog(path)
        for k in range(5):
            log.write("accepted", False, task=f"t{k}", robot=None, x=1.0, y=2.0,
                      final_heading=0.0, source="client")  # fmt: skip
        os.kill(os.getpid(), signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    assert os.WIFSIGNALED(status) and os.WTERMSIG(status) == signal.SIGKILL
    events, torn = read_log(path)
    assert [e["task"] for e in events] == [f"t{k}" for k in range(5)] and torn is None
    log = TaskLog(path)  # the next session appends after them and its sync covers them
    log.write("assigned", False, task="t0", robot="r1", previous=None, predicted_finish=1.0)
    log.sync()
    log.close()
    assert [e["event"] for e in read_log(path)[0]][-1] == "assigned"


def test_a_torn_last_line_is_dropped_and_cut_before_the_next_append(tmp_path: Path) -> None:
    """A session killed mid-write leaves a partial line: read skips it, reopening truncates it."""
    path = tmp_path / "tasks.jsonl"
    log = TaskLog(path)
    _accept(log, "t1")
    _accept(log, "t2")
    log.close()
    whole = path.read_bytes()
    with path.open("ab") as f:
        f.write(b'{"event":"ended","task":"t1","outc')
    events, note = read_log(path)
    assert [e["task"] for e in events] == ["t1", "t2"]
    assert note is not None and "line 3: torn last line dropped" in note
    log = TaskLog(path)  # the restart appends after cutting the torn tail
    assert path.read_bytes() == whole
    log.write("ended", task="t1", outcome="succeeded")
    log.close()
    events, note = read_log(path)
    assert note is None and [e["event"] for e in events] == ["accepted", "accepted", "ended"]
    assert [t.task for t in open_tasks(events)] == ["t2"]


def test_a_bad_line_before_the_end_is_an_error_naming_it(tmp_path: Path) -> None:
    """Only the last line may be torn; anything else is corruption, not silently skipped."""
    path = tmp_path / "tasks.jsonl"
    path.write_text('{"event":"accepted","task":"t1","x":0,"y":0}\nnot json\n{"event":"x"}\n')
    with pytest.raises(TaskLogError, match="line 2: not a JSON object"):
        read_log(path)
    path.write_text('{"event":"accepted","task":"t1","x":0,"y":0}\n{"event":"nope","task":"t"}\n')
    with pytest.raises(TaskLogError, match="line 2: not a task log event"):
        read_log(path)


@pytest.mark.parametrize(
    ("events", "expected"),
    [
        # never assigned, queued, sent: queued again with the original pinning (any robot here)
        ([], {"robot": None, "goal_id": None, "resumed": False}),
        ([("assigned", {"robot": "r2"})], {"robot": None, "goal_id": None, "resumed": False}),
        # sent, acceptance not logged: on that robot, after a cancel of what its server runs
        (
            [("assigned", {"robot": "r2"}), ("sent", {"robot": "r2", "started_ros": 4.0})],
            {"robot": "r2", "goal_id": None, "resumed": True, "started_ros": 4.0, "attempts": 1},
        ),
        # accepted by the server: adopted on that robot by its goal id
        (
            [
                ("sent", {"robot": "r2", "started_ros": 4.0}),
                ("started", {"robot": "r2", "goal_id": GOAL_ID}),
            ],
            {"robot": "r2", "goal_id": GOAL_ID, "resumed": False, "started_ros": 4.0},
        ),  # fmt: skip
        # failed on r2 and reassigned to r3 (not sent yet): a fresh task for any robot
        (
            [
                ("sent", {"robot": "r2"}),
                ("started", {"robot": "r2", "goal_id": GOAL_ID}),
                ("assigned", {"robot": "r3", "previous": "r2"}),
            ],
            {"robot": None, "goal_id": None, "resumed": False, "started_ros": None},
        ),  # fmt: skip
        # the session was stopped (Ctrl-C): sent again, as fleet run --resume does
        ([("ended", {"outcome": "interrupted"})], {"robot": None, "goal_id": None}),
        # ended for good: not queued again
        ([("ended", {"outcome": "succeeded"})], None),
        ([("ended", {"outcome": "operator_canceled"})], None),
        ([("ended", {"outcome": "lost"})], None),
    ],
)
def test_open_tasks_follow_the_resume_rules(
    tmp_path: Path, events: list[tuple[str, dict]], expected: dict | None
) -> None:
    """What a restart queues for a task, by the last events logged for it."""
    log = TaskLog(tmp_path / "tasks.jsonl")
    _accept(log, "t1")
    for kind, fields in events:
        log.write(kind, task="t1", **fields)
    log.close()
    tasks = open_tasks(read_log(tmp_path / "tasks.jsonl")[0])
    if expected is None:
        assert tasks == []
        return
    (task,) = tasks
    assert (task.x, task.y, task.final_heading) == (1.0, 2.0, 0.5)
    for key, value in expected.items():
        assert getattr(task, key) == value, key


def test_open_tasks_keep_acceptance_order_and_pinning(tmp_path: Path) -> None:
    """Pinned tasks stay pinned, settings are kept; the order is the order of acceptance."""
    log = TaskLog(tmp_path / "tasks.jsonl")
    for name, robot in (("a", "r1"), ("b", None), ("c", "r2")):
        _accept(log, name, robot)
    settings = {"goal_tolerance": 0.2, "yaw_tolerance": None, "timeout": 40.0}
    log.write("accepted", task="d", robot=None, x=0.0, y=0.0, source="mission",
              on_failure="reassign", **settings)  # fmt: skip
    log.write("ended", task="b", outcome="succeeded")
    log.close()
    tasks = open_tasks(read_log(tmp_path / "tasks.jsonl")[0])
    assert [(t.task, t.robot) for t in tasks] == [("a", "r1"), ("c", "r2"), ("d", None)]
    d = tasks[-1]
    assert (d.source, d.goal_tolerance, d.yaw_tolerance, d.timeout, d.on_failure) == (
        "mission", 0.2, None, 40.0, "reassign",
    )  # fmt: skip


def test_inconsistent_logs_are_errors() -> None:
    """An event of an unknown task, or a task accepted twice, is named."""
    accepted = {"event": "accepted", "task": "t", "x": 0.0, "y": 0.0}
    with pytest.raises(TaskLogError, match="event 1: ended of task 'u', which was never accepted"):
        open_tasks([{"event": "ended", "task": "u"}])
    with pytest.raises(TaskLogError, match="event 2: task 't' accepted twice"):
        open_tasks([accepted, accepted])


def test_cached_eta_is_the_tables_or_the_rollout_and_bounded() -> None:
    """The ETA is the hop tables' (near the rollout's), beyond them the rollout's; LRU bounded."""
    eta = CachedEta(maxsize=2)
    task = Task(id="t", x=2.0, y=1.0, final_heading=0.3)
    expected = default_short_hops().predict((0.0, 0.0, 0.0), (2.0, 1.0, 0.3))
    assert expected is not None
    expected = expected.duration_s
    rollout = predict((0.0, 0.0, 0.0), (2.0, 1.0, 0.3), keep_samples=False).duration_s
    assert abs(expected - rollout) < 0.1
    assert eta((0.0, 0.0, 0.0), task) == expected
    assert eta((0.004, -0.004, 0.001), task) == expected  # same 2 cm cell: no rollout
    assert (eta.hits, eta.misses) == (1, 1)
    for x in (1.0, 2.0, 3.0):
        eta((x, 0.0, 0.0), task)
    assert len(eta._cache) == 2 and eta.misses == 4
    far = Task(id="far", x=30.0, y=1.0, final_heading=0.3)  # beyond the tables: the rollout
    assert eta((0.0, 0.0, 0.0), far) == predict_fast(
        (0.0, 0.0, 0.0), (30.0, 1.0, 0.3), default_long_goals()
    ).duration_s
    with pytest.raises(ValueError, match="maxsize >= 1"):
        CachedEta(maxsize=0)


def test_cached_eta_never_rounds_a_pose_across_the_goal_tolerance() -> None:
    """A robot turning to its final heading just inside the tolerance gets its remaining turn.

    The pose is where the rollout of (1.5, 0, 0) -> ``goal`` rests 1.3 s before success (found by
    benchmarks/bench_serve.py): 0.098 m from the goal, but its 2 cm cell's centre is 0.102 m away,
    and a start rounded there was predicted to drive back in first (8.35 s). A pose of the same
    cell outside the tolerance gets its own rollout.
    """
    goal = (-0.10725840991202407, -0.009129825816118098, -0.3173569996006864)
    task = Task(id="t", x=goal[0], y=goal[1], final_heading=goal[2])
    eta = CachedEta()
    turning = (-0.06491, -0.09755, -0.169)
    assert eta(turning, task) == predict(turning, goal, keep_samples=False).duration_s < 2.0
    outside = (-0.055, -0.105, -0.169)  # the same cell, 0.109 m from the goal
    assert eta(outside, task) == predict(outside, goal, keep_samples=False).duration_s > 2.0
    assert (eta.hits, eta.misses) == (0, 2)


def test_a_task_of_several_stops_resumes_at_its_next_stop_on_its_robot(tmp_path: Path) -> None:
    """Killed between stops: the log's ``stop`` events make the restart go on at the next stop."""
    from fleet.core.dispatch import Stop
    from fleet.core.tasklog import resumed_task

    stops = [
        {"x": 1.0, "y": 0.0, "final_heading": 0.0, "goal_tolerance": None, "yaw_tolerance": None},
        {"x": 2.0, "y": 0.0, "final_heading": 0.0, "goal_tolerance": 0.2, "yaw_tolerance": None},
        {"x": 2.0, "y": 1.0, "final_heading": 1.5, "goal_tolerance": None, "yaw_tolerance": None},
    ]
    log = TaskLog(tmp_path / "tasks.jsonl")
    log.write("accepted", task="t", robot=None, x=1.0, y=0.0, final_heading=0.0, source="client",
              stops=stops, priority=4, earliest_start=3.0, deadline=90.0)  # fmt: skip
    log.write("assigned", task="t", robot="r2", previous=None, reason="", predicted_finish=9.0)
    for k in (0, 1):
        log.write("sent", task="t", robot="r2", started_ros=1.0 + k, attempt=k + 1)
        log.write("started", task="t", robot="r2", goal_id=f"{k:032x}", started_ros=1.0 + k)
        if k == 0:
            log.write("stop", task="t", robot="r2", stop=0, total_distance=1.0,
                      elapsed_time=2.0, finished_ros=3.0)  # fmt: skip
    log.close()
    (logged,) = open_tasks(read_log(tmp_path / "tasks.jsonl")[0])
    assert (logged.robot, logged.stop, logged.goal_id) == ("r2", 1, f"{1:032x}")
    task = resumed_task(logged, "continue")
    assert (task.stop, task.x, task.y, task.goal_tolerance) == (1, 2.0, 0.0, 0.2)
    assert task.stops[2] == Stop(2.0, 1.0, 1.5) and task.robot == "r2"
    assert (task.priority, task.earliest_start, task.deadline) == (4, 3.0, 90.0)
    # its second stop ended too: a restart goes on at the third, on r2, with a fresh goal
    log = TaskLog(tmp_path / "tasks.jsonl")
    log.write("stop", task="t", robot="r2", stop=1, total_distance=1.0, elapsed_time=2.0,
              finished_ros=5.0)  # fmt: skip
    log.close()
    (logged,) = open_tasks(read_log(tmp_path / "tasks.jsonl")[0])
    assert (logged.robot, logged.stop, logged.goal_id, logged.resumed) == ("r2", 2, None, False)
