"""`fleet serve --http`: the HTTP API against a real serve session (issue 23).

Real ``fleet serve`` processes, real HTTP over a socket (httpx), the Drake sim with the GP2
servers over Fast DDS where robots must move (sim at 5x; robot behaviour asserted on the sim's
ground truth and the servers' commands), ``--no-sim`` where only the API's own rules are under
test (bad input, the guards, the address rules: no robot needs to move). Every test has its own
ROS domain.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import httpx
import pytest
from action_msgs.msg import GoalStatus
from rclpy.action import ActionClient
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from devkit.testing.fleet_system_probe import Watch, log_tail, rest_time, robots_mission, wait_for
from devkit.testing.http_probe import EventReader, Serve, start_serve
from devkit.testing.spin import spin_until
from fleet.core.tasklog import read_log
from fleet.ros.serve import robot_action
from group_gp2_interfaces.action import NavigateToGoal

RTF = "5"
#: Exit code of `fleet serve` after Ctrl-C (documented in fleet/README.md).
EXIT_INTERRUPTED = 130


def _task(client: httpx.Client, task_id: str) -> dict[str, Any]:
    """GET one task (asserting 200)."""
    r = client.get(f"/api/tasks/{task_id}")
    assert r.status_code == 200, r.text
    return r.json()


def _until_state(
    client: httpx.Client, task_id: str, states: tuple[str, ...], serve: Serve, timeout: float
) -> dict[str, Any]:
    """Poll the task until its state is one of ``states``; it (asserting it got there)."""
    seen: list[dict[str, Any]] = []

    def there() -> bool:
        """Whether it is there yet."""
        seen.append(_task(client, task_id))
        return seen[-1]["state"] in states

    assert wait_for(there, timeout, serve.proc), (seen[-1:], log_tail(serve.log))
    return seen[-1]


def _submit(client: httpx.Client, x: float, y: float, robot: str | None = None) -> str:
    """POST one task; its id (asserting 201)."""
    r = client.post("/api/tasks", json={"stops": [{"x": x, "y": y}], "robot": robot})
    assert r.status_code == 201, r.text
    return r.json()["id"]


def _log_lines(out: Path, task_id: str) -> list[str]:
    """The task log's event names of one task."""
    return [e["event"] for e in read_log(out / "tasks.jsonl")[0] if e["task"] == task_id]


def test_http_and_ros_actions_share_tasks_events_and_robots(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """One id space, one log: an HTTP task and a ROS goal both show in the API and run.

    The event stream carries one ``task`` event per task log line and robot snapshots at
    most 2 per second; the filters select by state and robot. Out of service, a robot's
    queued any-robot tasks move to the other robot; back in service, it takes work again.
    """
    mission = robots_mission(tmp_path / "two.yaml", [("r1", 0.0, 0.0), ("r2", 0.0, 6.0)])
    node = Node("http_test_client", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    action = ActionClient(node, NavigateToGoal, robot_action("r2"))
    serve = start_serve(mission, tmp_path / "out", ros_env, tmp_path / "serve.log", "--rtf", RTF)
    events = EventReader(serve.url)
    try:
        with serve.client() as client:
            assert wait_for(lambda: events.of("hello"), 30), log_tail(serve.log)
            http_id = _submit(client, 1.0, 0.0)
            assert len(bytes.fromhex(http_id)) == 16
            # A goal over ROS, pinned to r2.
            assert spin_until(executor, action.server_is_ready, 30)
            goal = NavigateToGoal.Goal(final_heading=0.0)
            goal.goal_position.x, goal.goal_position.y = 1.0, 6.0
            sent = action.send_goal_async(goal)
            assert spin_until(executor, sent.done, 30) and sent.result().accepted
            ros_id = bytes(sent.result().goal_id.uuid).hex()
            view = _task(client, ros_id)
            assert (view["source"], view["pinned"]) == ("client", "r2")
            result = sent.result().get_result_async()
            assert spin_until(executor, result.done, 90), log_tail(serve.log)
            assert result.result().status == GoalStatus.STATUS_SUCCEEDED
            done = _until_state(client, http_id, ("succeeded",), serve, 90)
            assert done["robot"] == "r1" and done["stops"][0]["success"] is True
            assert done["stops"][0]["total_distance"] > 0.5
            ros_view = _until_state(client, ros_id, ("succeeded",), serve, 30)
            assert ros_view["stops"][0]["total_distance"] > 0.5
            ids = [t["id"] for t in client.get("/api/tasks", params={"state": "succeeded"}).json()]
            assert ids == [http_id, ros_id]
            assert [t["id"] for t in client.get("/api/tasks?robot=r2").json()] == [ros_id]
            assert client.get("/api/tasks?state=running").json() == []
            assert client.get("/api/tasks/" + "0" * 32).status_code == 404
            # Out of service: r1's queued any-robot tasks move to r2 (6 m away: none was its).
            queued = [_submit(client, 1.4 + 0.3 * k, 0.0) for k in range(3)]  # ahead of r1
            assert all(_task(client, t)["robot"] == "r1" for t in queued), log_tail(serve.log)
            r1 = client.post("/api/robots/r1/out_of_service")
            assert r1.status_code == 200 and r1.json()["in_service"] is False
            assert wait_for(lambda: all(_task(client, t)["robot"] == "r2" or
                                        _task(client, t)["ended"] for t in queued), 30)  # fmt: skip
            moved = [t for t in queued if _task(client, t)["robot"] == "r2"]
            assert len(moved) >= 2, [_task(client, t) for t in queued]
            assert client.post("/api/robots/zz/out_of_service").status_code == 404
            r1 = client.post("/api/robots/r1/in_service")
            assert r1.status_code == 200 and r1.json()["in_service"] is True
            back = _submit(client, 0.6, -0.5, robot="r1")
            assert _until_state(client, back, ("succeeded",), serve, 90)["robot"] == "r1"
            robots = {r["name"]: r for r in client.get("/api/robots").json()}
            assert robots["r1"]["succeeded"] >= 2 and robots["r1"]["in_service"]
        assert serve.stop() == EXIT_INTERRUPTED, log_tail(serve.log)
        assert events.ended.wait(10), "the event stream outlived the server"
    finally:
        events.close()
        serve.kill()
        executor.shutdown()
        node.destroy_node()
    # One stream event per log line of the task (its state changes), in the log's order.
    assert events.task_states(http_id)[-1] == "succeeded"
    assert "running" in events.task_states(http_id)
    assert len(events.task_states(http_id)) == len(_log_lines(serve.out, http_id))
    assert len(events.task_states(ros_id)) == len(_log_lines(serve.out, ros_id))
    # Robot snapshots from a 2 Hz timer of the steady clock: a late one is followed by an early
    # one (the timer keeps its schedule), never more than 2 per second over the stream.
    snapshots = [e.data["wall"] for e in events.of("robots")]
    assert len(snapshots) >= 4
    assert len(snapshots) <= 2 * (snapshots[-1] - snapshots[0]) + 2, snapshots
    accepted = [e for e in read_log(serve.out / "tasks.jsonl")[0] if e["event"] == "accepted"]
    assert {e["task"]: e["source"] for e in accepted}[http_id] == "http"


def test_cancel_over_http_stops_the_robot_and_ctrl_c_keeps_serve_guarantees(
    ros_env: dict[str, str], ros_context: Context, tmp_path: Path
) -> None:
    """Cancel: a queued task ends at once, a running one on the robot, which comes to rest.

    A second cancel is a 409. Ctrl-C with a task running: exit 130, the task ends
    ``interrupted`` in the log, the robot is commanded to zero, and the port is closed.
    """
    mission = robots_mission(tmp_path / "one.yaml", [("r1", 0.0, 0.0)])
    watch = Watch(ros_context, ["/r1"])
    serve = start_serve(mission, tmp_path / "out", ros_env, tmp_path / "serve.log", "--rtf", RTF)
    try:
        with serve.client() as client:
            far = _submit(client, 6.0, 0.0)
            queued = _submit(client, 1.0, 1.0)
            _until_state(client, far, ("running",), serve, 60)
            assert wait_for(lambda: watch.driving("/r1"), 30), watch.truth["/r1"][-3:]
            r = client.post(f"/api/tasks/{queued}/cancel")
            assert r.status_code == 200 and r.json()["state"] == "operator_canceled", r.text
            assert "before it was sent" in r.json()["task"]["message"]
            asked_wall, asked_sim = time.time(), watch.sim_time
            r = client.post(f"/api/tasks/{far}/cancel")
            assert r.status_code == 200 and r.json()["state"] == "operator_canceled", r.text
            assert client.post(f"/api/tasks/{far}/cancel").status_code == 409
            assert client.post("/api/tasks/nope/cancel").status_code == 404
            # Ground truth: at rest, short of the goal, after a zero command.
            assert wait_for(lambda: rest_time(watch.truth["/r1"], asked_sim) is not None, 30)
            assert any(c.wall >= asked_wall and c.v == 0.0 and c.w == 0.0
                       for c in watch.cmds["/r1"])  # fmt: skip
            assert watch.truth["/r1"][-1].x < 5.0
            # Ctrl-C while a task runs.
            last = _submit(client, -3.0, 0.0)
            _until_state(client, last, ("running",), serve, 60)
            assert wait_for(lambda: watch.driving("/r1"), 30)
            stopped = time.time()
        assert serve.stop() == EXIT_INTERRUPTED, log_tail(serve.log)
    finally:
        watch.close()
        serve.kill()
    ends = {e["task"]: e["outcome"] for e in read_log(serve.out / "tasks.jsonl")[0]
            if e["event"] == "ended"}  # fmt: skip
    assert ends == {far: "operator_canceled", queued: "operator_canceled", last: "interrupted"}
    assert any(c.wall >= stopped and c.v == 0.0 and c.w == 0.0 for c in watch.cmds["/r1"])
    with pytest.raises(httpx.ConnectError):
        httpx.get(serve.url + "api/robots", timeout=5)


# ---------------------------------------------------------------- the API's rules (no sim)
def _no_sim(tmp_path: Path, env: dict[str, str], *extra: str) -> Serve:
    """`fleet serve --no-sim` (no robot moves: the API's own rules are under test)."""
    mission = robots_mission(
        tmp_path / "idle.yaml",
        [("r1", 0.0, 0.0), ("r2", 0.0, 2.0)],
        workspace={"x_min": -5, "x_max": 5, "y_min": -5, "y_max": 5},
    )
    return start_serve(mission, tmp_path / "out", env, tmp_path / "serve.log", "--no-sim",
                       *extra)  # fmt: skip


#: Bad bodies and the location their 422 must name.
BAD_BODIES = [
    ({"stops": [{"x": 1.0, "y": 0.0}], "robot": "zz"}, ["body", "robot"]),
    ({"stops": [{"x": 1.0}]}, ["body", "stops", 0, "y"]),
    ({"stops": [{"x": "one", "y": 0}]}, ["body", "stops", 0, "x"]),
    ({"stops": [{"x": 1e7, "y": 0}]}, ["body", "stops", 0, "x"]),
    ({"stops": [{"x": 7.0, "y": 0}]}, ["body", "stops", 0]),  # outside the workspace
    ({"stops": [{"x": 1, "y": 0, "goal_tolerance": -0.1}]}, ["body", "stops", 0, "goal_tolerance"]),
    ({"stops": [{"x": 1, "y": 0}] * 1001}, ["body", "stops"]),
    ([1, 2], ["body"]),
    ({"stops": []}, ["body", "stops"]),
    ({}, ["body", "stops"]),
    ({"stops": [{"x": 1, "y": 0}], "deadline": 5, "earliest_start": 9}, ["body", "deadline"]),
    ({"stops": [{"x": 1, "y": 0}], "speed": 1}, ["body", "speed"]),
    ({"stops": [{"x": 1, "y": 0}], "deadline": 1e12}, ["body", "deadline"]),
    ({"stops": [{"x": 1, "y": 0}, {"x": 2, "y": 9}]}, ["body", "stops", 1]),  # outside
    (b'{"stops": [{"x": NaN, "y": 0}]}', ["body", "stops", 0, "x"]),
    (b'{"stops": [{"x": 1, "y": Infinity}]}', ["body", "stops", 0, "y"]),
    (b'{"stops": [', ["body", 11]),  # where the JSON breaks off
]


def test_bad_bodies_get_422_naming_the_field(ros_env: dict[str, str], tmp_path: Path) -> None:
    """Each bad body is a 422 whose error names the field; nothing reaches the task log.

    A good task of two stops with a priority, an earliest start and a deadline is accepted and
    shows them.
    """
    serve = _no_sim(tmp_path, ros_env)
    good = {"stops": [{"x": 1, "y": 0}, {"x": 2, "y": 1, "final_heading": 1.0}], "robot": "r2",
            "priority": 3, "earliest_start": 5, "deadline": 90}  # fmt: skip
    try:
        with serve.client() as client:
            for body, loc in BAD_BODIES:
                if isinstance(body, bytes):
                    headers = {"content-type": "application/json"}
                    r = client.post("/api/tasks", content=body, headers=headers)
                else:
                    r = client.post("/api/tasks", json=body)
                assert r.status_code == 422, (body, r.text)
                assert loc in [e["loc"] for e in r.json()["detail"]], (body, r.json())
            assert client.get("/api/tasks").json() == []
            r = client.post("/api/tasks", json=good)
            assert r.status_code == 201, r.text
            view = client.get(f"/api/tasks/{r.json()['id']}").json()
            assert [(s["x"], s["y"]) for s in view["stops"]] == [(1, 0), (2, 1)]
            assert (view["pinned"], view["priority"], view["earliest_start"],
                    view["deadline"]) == ("r2", 3, 5, 90)  # fmt: skip
        assert serve.stop() == EXIT_INTERRUPTED, log_tail(serve.log)
    finally:
        serve.kill()
    accepted = [e for e in read_log(serve.out / "tasks.jsonl")[0] if e["event"] == "accepted"]
    assert [(len(e["stops"]), e["priority"], e["deadline"]) for e in accepted] == [(2, 3, 90)]


def test_guards_413_no_cors_no_files_and_the_schema(
    ros_env: dict[str, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Bodies over 1 MiB: 413. No CORS headers. Only the dashboard's files; /docs and schema.

    Run from an empty working directory: afterwards nothing was written outside ``--out``.
    """
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    mission = robots_mission(tmp_path / "idle.yaml", [("r1", 0.0, 0.0)])
    before = set(tmp_path.rglob("*"))
    monkeypatch.chdir(cwd)  # serve's working directory
    serve = start_serve(mission, tmp_path / "out", ros_env, tmp_path / "serve.log", "--no-sim")
    try:
        with serve.client() as client:
            big = b'{"stops": [{"x": 1, "y": 0}], "pad": "' + b"x" * (1 << 20) + b'"}'
            r = client.post("/api/tasks", content=big, headers={"content-type": "application/json"})
            assert r.status_code == 413, r.text

            def chunked() -> Any:
                """The same body without a Content-Length."""
                for k in range(0, len(big), 65536):
                    yield big[k : k + 65536]

            r = client.post("/api/tasks", content=chunked(),
                            headers={"content-type": "application/json"})  # fmt: skip
            assert r.status_code == 413, r.text
            ok = client.post("/api/tasks", json={"stops": [{"x": 1.0, "y": 0.0}]},
                             headers={"Origin": "http://evil.example"})  # fmt: skip
            assert ok.status_code == 201
            assert not any(h.startswith("access-control-") for h in ok.headers)
            pre = client.options(
                "/api/tasks",
                headers={"Origin": "http://evil.example", "Access-Control-Request-Method": "POST"},
            )
            assert pre.status_code == 405 and "access-control-allow-origin" not in pre.headers
            page = client.get("/")
            assert page.status_code == 200 and "/static/app.js" in page.text
            assert "default-src 'self'" in page.headers["content-security-policy"]
            for path in ("/static/app.js", "/static/style.css"):
                assert client.get(path).status_code == 200
            for path in (
                "/static/../../../etc/passwd",
                "/static/%2e%2e/%2e%2e/etc/passwd",
                "/static/index.html",
                "/static/",
                "/etc/passwd",
                "/tasks.jsonl",
            ):
                assert client.get(path).status_code == 404, path
            schema = client.get("/openapi.json").json()
            assert {"/api/tasks", "/api/tasks/{task_id}/cancel", "/api/events"} <= set(
                schema["paths"]
            )
            assert client.get("/docs").status_code == 200
        assert serve.stop() == EXIT_INTERRUPTED, log_tail(serve.log)
    finally:
        serve.kill()
    assert not list(cwd.iterdir())
    new = set(tmp_path.rglob("*")) - before
    outside = [p for p in new if serve.out not in p.parents and p != serve.out]
    assert outside == [tmp_path / "serve.log"], outside


def test_a_non_loopback_address_needs_a_token_and_every_request_carries_it(
    ros_env: dict[str, str], tmp_path: Path
) -> None:
    """0.0.0.0 without --http-token: refused, nothing started. With one: 401 unless carried."""
    mission = robots_mission(tmp_path / "idle.yaml", [("r1", 0.0, 0.0)])
    refused = subprocess.run(
        [sys.executable, "-m", "fleet.cli", "serve", str(mission), "--no-sim", "--no-view",
         "--out", str(tmp_path / "refused"), "--http", "0.0.0.0:0"],
        env=ros_env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert refused.returncode == 2, refused.stderr
    assert "--http-token" in refused.stderr and not (tmp_path / "refused").exists()
    token = "t0ken-" + os.urandom(12).hex()
    (tmp_path / "token").write_text(token + "\n", encoding="utf-8")
    serve = _no_sim(tmp_path, ros_env, "--http", "0.0.0.0:0", "--http-token",
                    str(tmp_path / "token"))  # fmt: skip
    local = serve.url.replace("0.0.0.0", "127.0.0.1")
    try:
        assert "bearer token required" in serve.log.read_text()
        with httpx.Client(base_url=local, timeout=30) as client:
            for method, path in (("GET", "/"), ("GET", "/api/tasks"), ("GET", "/api/events"),
                                 ("GET", "/openapi.json"), ("POST", "/api/tasks")):  # fmt: skip
                r = client.request(method, path)
                assert r.status_code == 401, (path, r.status_code)
                wrong = client.request(method, path, headers={"Authorization": "Bearer nope"})
                assert wrong.status_code == 401, path
            auth = {"Authorization": f"Bearer {token}"}
            assert client.get("/api/robots", headers=auth).status_code == 200
            r = client.post("/api/tasks", json={"stops": [{"x": 1, "y": 0}]}, headers=auth)
            assert r.status_code == 201
        with httpx.Client(base_url=local, timeout=30) as browser_like:
            # The dashboard opened as /?token=...: its script and stream then ride on the cookie.
            assert browser_like.get("/", params={"token": token}).status_code == 200
            assert browser_like.get("/static/app.js").status_code == 200
            assert browser_like.get("/api/tasks").status_code == 200
        events = EventReader(local, headers={"Authorization": f"Bearer {token}"})
        assert wait_for(lambda: events.of("hello"), 30)
        events.close()
        assert serve.stop() == EXIT_INTERRUPTED, log_tail(serve.log)
    finally:
        serve.kill()
