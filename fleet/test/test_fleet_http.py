"""ROS-free rules of the HTTP layer (fleet.http) and the dispatcher's return to service.

The address and token rules, the task board's fold of the task log, the event hub's fan-out
across threads, and the two guards (bearer token, body size) on a real ASGI application served
in-process by httpx. The API against a real ``fleet serve`` is tests/test_fleet_http.py.
"""

from __future__ import annotations

import asyncio
import threading
from pathlib import Path

import httpx
import pytest

from fleet.core.dispatch import Dispatcher, OperatorCancel, RobotInService, Task, TaskSubmitted
from fleet.core.dispatch.actions import TaskAssigned, TaskEnded
from fleet.core.tasklog import TaskLog, read_log
from fleet.http.app import limit_body, require_token
from fleet.http.board import TaskBoard
from fleet.http.hub import QUEUE_DEPTH, EventHub
from fleet.http.server import is_loopback, parse_address, read_token, token_problem

pytestmark = pytest.mark.timeout(30)


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("8080", ("127.0.0.1", 8080)),
        ("127.0.0.1:0", ("127.0.0.1", 0)),
        ("0.0.0.0:80", ("0.0.0.0", 80)),
        ("[::1]:8080", ("::1", 8080)),
        ("localhost:65535", ("localhost", 65535)),
    ],
)
def test_addresses_parse(text: str, expected: tuple[str, int]) -> None:
    """``[HOST:]PORT`` forms, the host defaulting to loopback."""
    assert parse_address(text) == expected


@pytest.mark.parametrize("text", ["", "http", ":8080", "1.2.3.4:", "1.2.3.4:65536", "x:-1"])
def test_bad_addresses_are_refused_naming_the_option(text: str) -> None:
    """A malformed address is an error that quotes it."""
    with pytest.raises(ValueError, match="--http"):
        parse_address(text)


def test_only_loopback_binds_without_a_token(tmp_path: Path) -> None:
    """127.0.0.0/8, ::1 and localhost need no token; any other address (or a name) does."""
    for host in ("127.0.0.1", "127.1.2.3", "::1", "localhost"):
        assert is_loopback(host) and token_problem(host, None) is None
    for host in ("0.0.0.0", "192.168.1.5", "::", "robots.example"):
        assert not is_loopback(host)
        assert "--http-token" in token_problem(host, None)
        assert token_problem(host, str(tmp_path / "token")) is None


def test_token_files(tmp_path: Path) -> None:
    """A token is one word of 16+ characters; a missing or weak file is refused by name."""
    good = tmp_path / "good"
    good.write_text("  s3cret-token-0123456789\n", encoding="utf-8")
    assert read_token(str(good)) == "s3cret-token-0123456789"
    for name, text in (("short", "abc"), ("spaced", "two words of token text"), ("empty", "")):
        (tmp_path / name).write_text(text, encoding="utf-8")
        with pytest.raises(ValueError, match=f"--http-token .*{name}"):
            read_token(str(tmp_path / name))
    with pytest.raises(ValueError, match="cannot read"):
        read_token(str(tmp_path / "missing"))


def test_request_error_paths_become_locations() -> None:
    """The core's field paths (``stops[3].x``) as the 422's location lists, and back."""
    from fleet.core.mission import _loc_to_path
    from fleet.http.app import _path_loc

    for path, loc in (("stops[3].x", ["stops", 3, "x"]), ("robot", ["robot"]), ("(root)", []),
                      ("stops", ["stops"]), ("stops[0]", ["stops", 0])):  # fmt: skip
        assert _path_loc(path) == loc
        assert _loc_to_path(tuple(loc)) == path


def test_board_folds_the_task_log(tmp_path: Path) -> None:
    """The board follows a task's log lines, written through the log's own hook."""
    seen = []
    board = TaskBoard(clock=lambda: 100.0, listener=seen.append)
    log = TaskLog(tmp_path / "tasks.jsonl", on_write=lambda r: board.apply(r["event"], r))
    log.write("accepted", task="t1", robot=None, x=1.0, y=2.0, final_heading=0.5, source="http")
    assert board.tasks["t1"].state == "queued" and board.tasks["t1"].robot is None
    log.write("assigned", task="t1", robot="r2", previous=None, reason="", predicted_finish=7.0)
    assert board.tasks["t1"].robot == "r2" and board.tasks["t1"].eta == 107.0
    log.write("sent", task="t1", robot="r2", started_ros=100.0, attempt=1)
    assert board.tasks["t1"].state == "sending"
    log.write("started", task="t1", robot="r2", goal_id="ab" * 16, started_ros=100.0)
    assert board.tasks["t1"].state == "running"
    log.write("ended", task="t1", robot="r2", outcome="succeeded", message="goal reached",
              success=True, total_distance=2.2, elapsed_time=5.0)  # fmt: skip
    t = board.tasks["t1"]
    assert (t.state, t.outcome, t.ended, t.eta) == ("succeeded", "succeeded", True, None)
    assert t.stops[0].success and t.stops[0].total_distance == 2.2
    log.close()
    # One notice per log line, in order.
    assert [v.state for v in seen] == ["queued", "queued", "sending", "running", "succeeded"]
    assert len(seen) == len(read_log(tmp_path / "tasks.jsonl")[0])
    assert [v.id for v in board.select("succeeded")] == ["t1"]
    assert board.select("open") == [] and board.select(robot="r1") == []


def test_board_follows_the_stops_of_a_task() -> None:
    """A task of two stops: each ``stop`` event fills its result and moves the stop index."""
    board = TaskBoard(clock=lambda: 100.0)
    stops = [{"x": 1.0, "y": 0.0, "final_heading": 0.0}, {"x": 2.0, "y": 1.0, "final_heading": 1.0}]
    board.apply("accepted", {"task": "t", "robot": None, "x": 1.0, "y": 0.0, "final_heading": 0.0,
                             "stops": stops, "priority": 2, "deadline": 50.0})  # fmt: skip
    assert [(s.x, s.y) for s in board.tasks["t"].stops] == [(1.0, 0.0), (2.0, 1.0)]
    board.apply("stop", {"task": "t", "robot": "r1", "stop": 0, "total_distance": 1.0,
                         "elapsed_time": 3.0})  # fmt: skip
    t = board.tasks["t"]
    assert (t.stop_index, t.stops[0].success, t.stops[0].total_distance) == (1, True, 1.0)
    board.apply("ended", {"task": "t", "robot": "r1", "outcome": "operator_canceled",
                          "success": False, "total_distance": 1.4, "elapsed_time": 4.0,
                          "stop": 1, "stop_distance": [1.0], "stop_elapsed": [3.0]})  # fmt: skip
    t = board.tasks["t"]
    assert (t.stop_index, t.priority, t.deadline, t.state) == (1, 2, 50.0, "operator_canceled")
    assert t.stops[1].success is False and t.stops[1].total_distance == pytest.approx(0.4)


def test_board_seeds_a_resumed_log_without_notices() -> None:
    """A resumed log's tasks show; an interrupted one is open again, a succeeded one stays."""
    seen = []
    board = TaskBoard(listener=seen.append)
    events = []
    for task, outcome in (("a", "succeeded"), ("b", "interrupted")):
        events.append({"event": "accepted", "task": task, "robot": "r1", "x": 1.0, "y": 0.0,
                       "final_heading": 0.0, "source": "client", "wall": 1.0})  # fmt: skip
        events.append({"event": "ended", "task": task, "robot": "r1", "outcome": outcome,
                       "message": "", "wall": 2.0})  # fmt: skip
    board.seed(events)
    assert not seen
    assert board.tasks["a"].state == "succeeded"
    assert board.tasks["b"].state == "queued" and not board.tasks["b"].ended
    assert board.tasks["b"].pinned == "r1"
    assert board.apply("sent", {"task": "unknown", "robot": "r1"}) is None


def test_hub_carries_events_from_another_thread_and_drops_a_stalled_stream() -> None:
    """Events published from a foreign thread arrive in order; one too far behind is ended."""

    async def scenario() -> tuple[list[str | None], bool, int]:
        """Subscribe, publish from a thread, read back."""
        hub = EventHub()
        sub = hub.subscribe()
        thread = threading.Thread(target=lambda: [hub.publish("task", {"n": n}) for n in range(3)])
        thread.start()
        thread.join()
        got = [await asyncio.wait_for(sub.queue.get(), 5) for _ in range(3)]
        stalled = hub.subscribe()
        for n in range(QUEUE_DEPTH + 5):
            hub.publish("robots", {"n": n})
        await asyncio.sleep(0.05)
        size = stalled.queue.qsize()
        hub.close()
        got.append(await asyncio.wait_for(sub.queue.get(), 5) if sub.queue.qsize() <= 1 else None)
        return got, stalled.dropped, size

    got, dropped, size = asyncio.run(scenario())
    assert [g.count('"n":') for g in got[:3]] == [1, 1, 1]
    assert ['"n":0', '"n":1', '"n":2'] == [next(p for p in ('"n":0', '"n":1', '"n":2') if p in g)
                                           for g in got[:3]]  # fmt: skip
    assert got[0].startswith("id: 1\nevent: task\ndata: {")
    assert dropped and size == QUEUE_DEPTH + 1  # the depth, then the end marker


async def _echo(scope: dict, receive: object, send: object) -> None:
    """A real ASGI app: answers the size of the body it read."""
    body, more = b"", True
    while more:
        message = await receive()
        body += message.get("body", b"")
        more = message.get("more_body", False)
    text = str(len(body)).encode()
    await send({"type": "http.response.start", "status": 200, "headers": []})
    await send({"type": "http.response.body", "body": text})


def _call(app: object, method: str, **kwargs: object) -> httpx.Response:
    """One request to an ASGI app in this process."""

    async def go() -> httpx.Response:
        """Send it."""
        transport = httpx.ASGITransport(app=app)
        async with httpx.AsyncClient(transport=transport, base_url="http://t") as client:
            return await client.request(method, "/x", **kwargs)

    return asyncio.run(go())


def test_bodies_over_one_mebibyte_get_413() -> None:
    """A declared or a streamed (chunked) body over the bound is refused; one at it passes."""
    app = limit_body(_echo)
    limit = 1 << 20
    assert _call(app, "POST", content=b"x" * limit).text == str(limit)
    assert _call(app, "POST", content=b"x" * (limit + 1)).status_code == 413

    async def chunks() -> object:
        """A body without Content-Length."""
        for _ in range(20):
            yield b"y" * 60_000

    r = _call(app, "POST", content=chunks())
    assert r.status_code == 413 and "request body over" in r.json()["detail"]


def test_the_token_guard() -> None:
    """401 without the token or with a wrong one; the header, ?token= or its cookie let one in."""
    token = "0123456789abcdef"
    app = require_token(_echo, token)
    assert _call(app, "GET").status_code == 401
    assert _call(app, "GET").headers["www-authenticate"] == "Bearer"
    assert _call(app, "GET", headers={"Authorization": "Bearer wrong"}).status_code == 401
    assert _call(app, "GET", headers={"Authorization": f"Bearer {token}"}).status_code == 200
    via_query = _call(app, "GET", params={"token": token})
    assert via_query.status_code == 200
    assert _call(app, "GET", params={"token": token[:-1]}).status_code == 401
    # ?token= hands the page a strict same-site cookie that lets its own requests in.
    cookie = via_query.headers["set-cookie"]
    assert cookie.startswith(f"fleet_token={token};") and "SameSite=Strict" in cookie
    assert "HttpOnly" in cookie
    assert _call(app, "GET", headers={"Cookie": f"fleet_token={token}"}).status_code == 200
    assert _call(app, "GET", headers={"Cookie": "fleet_token=wrong"}).status_code == 401
    assert _call(app, "GET", headers={"Cookie": "other=1"}).status_code == 401
    assert (
        "set-cookie" not in _call(app, "GET", headers={"Authorization": f"Bearer {token}"}).headers
    )
    assert require_token(_echo, None) is _echo


def test_a_robot_returns_to_service() -> None:
    """Out of service: pinned tasks are skipped; back in service: they are taken again."""
    core = Dispatcher({"a": (0.0, 0.0, 0.0), "b": (10.0, 0.0, 0.0)})
    t = {"now": 0.0, "ros_now": 0.0}
    core.handle(OperatorCancel(robot="a", **t))
    (end,) = core.handle(TaskSubmitted(task=Task(id="p1", robot="a", x=1.0, y=0.0), **t))
    assert isinstance(end, TaskEnded) and end.outcome == "skipped"
    out = core.handle(TaskSubmitted(task=Task(id="any1", x=1.0, y=0.0), **t))
    assert [a.robot for a in out if isinstance(a, TaskAssigned)] == ["b"]
    core.handle(RobotInService(robot="a", **t))
    assert core.status()[0].state == "idle" and not core.status()[0].stopped
    out = core.handle(TaskSubmitted(task=Task(id="p2", robot="a", x=1.0, y=0.0), **t))
    assert [a.robot for a in out if isinstance(a, TaskAssigned)] == ["a"]
    with pytest.raises(ValueError, match="unknown robot"):
        core.handle(RobotInService(robot="zz", **t))
    # Once every robot is stopped, nothing comes back.
    core.handle(OperatorCancel(**t))
    core.handle(RobotInService(robot="a", **t))
    assert core.status()[0].stopped
