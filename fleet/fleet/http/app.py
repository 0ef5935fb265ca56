"""The FastAPI application of ``fleet serve --http``: the API, the event stream, the dashboard.

Routes (the OpenAPI schema at ``/openapi.json``, its page at ``/docs``):

- ``POST /api/tasks`` (201 ``{"id"}``, 422 naming the field), ``GET /api/tasks`` (filters
  ``state``, ``robot``), ``GET /api/tasks/{id}`` (404 unknown), ``POST /api/tasks/{id}/cancel``
  (200 with the state it ended in, 409 when it had already ended);
- ``GET /api/robots``, ``POST /api/robots/{name}/out_of_service`` and ``.../in_service``;
- ``GET /api/fleet`` (what the map needs), ``GET /api/events`` (Server-Sent Events: ``hello``
  with every task and robot, then one ``task`` per task change and ``robots`` at 2 Hz);
- ``/`` and ``/static/{app.js,style.css}``: the dashboard, read from the package once at start.

Two guards wrap every route, below the routing: a bearer token (when configured: the
``Authorization: Bearer`` header, or ``?token=`` once for the dashboard, which then carries it
in a ``SameSite=Strict`` cookie; 401 otherwise) and a 1 MiB bound on request bodies (413). No
CORS headers: a page of another origin cannot read the answers. No route reads or writes a file.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import hmac
import re
from collections.abc import Awaitable, Callable
from http.cookies import SimpleCookie
from importlib import resources
from typing import Any, Protocol, TypeVar
from urllib.parse import parse_qs

from fastapi import Body, FastAPI, HTTPException, Query
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import HTMLResponse, JSONResponse, Response, StreamingResponse

from fleet.core.mission import _loc_to_path
from fleet.core.requests import RequestError, RequestLimits, TaskRequest, validate_request
from fleet.http.hub import EventHub, format_event
from fleet.http.models import CancelAnswer, Created, FleetInfo, RobotInfo, TaskView

T = TypeVar("T")
#: The cookie that carries the bearer token for the dashboard's own requests.
COOKIE = "fleet_token"
#: Largest request body accepted (bytes).
MAX_BODY = 1 << 20
#: Seconds a request waits for the fleet's thread to answer it before a 503.
CALL_TIMEOUT = 10.0
#: Seconds a cancel waits for the robot to end the task before answering with the state then.
CANCEL_WAIT = 20.0
#: Seconds between two comments on an idle event stream (proxies keep it open).
KEEPALIVE = 15.0
#: The dashboard's files (package data of ``fleet.http``), by URL path.
STATIC = {
    "/": ("index.html", "text/html; charset=utf-8"),
    "/static/app.js": ("app.js", "text/javascript; charset=utf-8"),
    "/static/style.css": ("style.css", "text/css; charset=utf-8"),
}
#: The dashboard loads nothing from elsewhere.
CSP = "default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'"

Scope = dict[str, Any]
Receive = Callable[[], Awaitable[dict[str, Any]]]
Send = Callable[[dict[str, Any]], Awaitable[None]]
Asgi = Callable[[Scope, Receive, Send], Awaitable[None]]


class UnavailableError(RuntimeError):
    """The fleet takes no requests (the session is stopping): answered 503."""


class FleetOps(Protocol):
    """What the API asks of the fleet; every method but ``run`` runs in the fleet's thread.

    Attributes:
        limits: The fleet's robots and workspace, which a task request is validated against.
    """

    limits: RequestLimits

    def run(self, fn: Callable[..., T], *args: Any) -> concurrent.futures.Future[T]:
        """Call ``fn(*args)`` in the fleet's thread (called from any thread).

        Args:
            fn: One of the methods below.
            *args: Its arguments.

        Returns:
            A future of its result.
        """

    def info(self) -> FleetInfo:
        """Mission name, workspace, footprint, ROS time.

        Returns:
            The map's facts.
        """

    def submit(self, request: TaskRequest) -> str:
        """Submit a validated task.

        Args:
            request: What ``validate_request`` returned.

        Returns:
            Its id.

        Raises:
            RequestError: A field the dispatcher refuses (naming it).
            UnavailableError: The session is stopping.
        """

    def tasks(self, state: str | None, robot: str | None) -> list[TaskView]:
        """Tasks in acceptance order, filtered.

        Args:
            state: Only this state (``open`` / ``ended`` for the groups), None for all.
            robot: Only tasks held by or pinned to it, None for all.

        Returns:
            The tasks.
        """

    def task(self, task_id: str) -> TaskView | None:
        """One task.

        Args:
            task_id: Its id.

        Returns:
            It, None when unknown.
        """

    def cancel(
        self, task_id: str
    ) -> tuple[TaskView, concurrent.futures.Future[TaskView] | None] | None:
        """Cancel a task.

        Args:
            task_id: Its id.

        Returns:
            None when unknown; else the task now and a future of its end (None when it had
            already ended).
        """

    def robots(self) -> list[RobotInfo]:
        """Every robot.

        Returns:
            Them, in the fleet's order.
        """

    def set_in_service(self, name: str, in_service: bool) -> RobotInfo | None:
        """Put a robot out of service or back into it.

        Args:
            name: Robot name.
            in_service: True to put it back.

        Returns:
            The robot after the change, None when unknown.
        """


def create_app(ops: FleetOps, hub: EventHub, token: str | None = None) -> Asgi:
    """The application with its guards.

    Args:
        ops: The fleet.
        hub: The event fan-out that ``/api/events`` streams from.
        token: Bearer token every request must carry, None for none (local binds only).

    Returns:
        The ASGI application to serve.
    """
    app = FastAPI(
        title="fleet serve",
        summary="Tasks and robots of a GP2 fleet; the same tasks as its ROS actions.",
        version="1",
    )
    files = {path: (_package_file(name), kind) for path, (name, kind) in STATIC.items()}

    @app.exception_handler(RequestValidationError)
    async def invalid(_request: Any, exc: RequestValidationError) -> JSONResponse:
        """422: each error's location, field path, message, type (not the input: it may be NaN)."""
        errors = [
            {
                "loc": list(e["loc"]),
                "field": _loc_to_path(tuple(e["loc"])[1:]),
                "msg": e["msg"],
                "type": e["type"],
            }
            for e in exc.errors()
        ]
        return JSONResponse({"detail": errors}, status_code=422)

    async def call(fn: Callable[..., T], *args: Any) -> T:
        """Run ``fn`` in the fleet's thread and await its answer."""
        future = asyncio.wrap_future(ops.run(fn, *args))
        try:
            return await asyncio.wait_for(future, CALL_TIMEOUT)
        except UnavailableError as exc:
            raise HTTPException(503, str(exc)) from None
        except TimeoutError:
            raise HTTPException(
                503, f"the fleet did not answer within {CALL_TIMEOUT:.0f} s"
            ) from None

    @app.post(
        "/api/tasks",
        status_code=201,
        response_model=Created,
        tags=["tasks"],
        openapi_extra={"requestBody": {"required": True, "content": {"application/json": {
            "schema": {"$ref": "#/components/schemas/TaskRequest"}}}}},
    )  # fmt: skip
    async def submit(body: Any = Body(...)) -> Created:  # noqa: B008 (FastAPI's idiom)
        """Submit a task (:class:`fleet.core.requests.TaskRequest`); 422 names the bad field.

        The body goes through :func:`fleet.core.requests.validate_request`, the one check of
        every way in (the ROS actions, ``fleet submit``), against the fleet's robots and
        workspace.
        """
        try:
            request = validate_request(body, ops.limits)
            return Created(id=await call(ops.submit, request))
        except RequestError as exc:
            raise RequestValidationError(
                [
                    {"loc": ("body", *_path_loc(p)), "msg": m, "type": "value_error"}
                    for p, m in exc.problems
                ]
            ) from None

    @app.get("/api/tasks", response_model=list[TaskView], tags=["tasks"])
    async def tasks(
        state: str | None = Query(None, description="queued, sending, running, open, ended, "
                                  "or an outcome (succeeded, operator_canceled, ...)"),
        robot: str | None = Query(None, description="held by or pinned to this robot"),
    ) -> list[TaskView]:  # fmt: skip
        """Every task, in acceptance order."""
        return await call(ops.tasks, state, robot)

    @app.get("/api/tasks/{task_id}", response_model=TaskView, tags=["tasks"])
    async def task(task_id: str) -> TaskView:
        """One task: state, robot, stop index, ETA, outcome, per-stop results."""
        view = await call(ops.task, task_id)
        if view is None:
            raise HTTPException(404, f"no task {task_id!r}")
        return view

    @app.post(
        "/api/tasks/{task_id}/cancel",
        response_model=CancelAnswer,
        tags=["tasks"],
        responses={404: {"description": "unknown task"}, 409: {"description": "already ended"}},
    )
    async def cancel(task_id: str) -> CancelAnswer:
        """Cancel a task and answer with the state it ended in (a queued one ends at once)."""
        answer = await call(ops.cancel, task_id)
        if answer is None:
            raise HTTPException(404, f"no task {task_id!r}")
        view, end = answer
        if end is None:
            raise HTTPException(409, f"task {task_id} had already ended: {view.state}")
        try:
            view = await asyncio.wait_for(asyncio.wrap_future(end), CANCEL_WAIT)
        except TimeoutError:
            view = await call(ops.task, task_id)  # still stopping: say so
        return CancelAnswer(id=task_id, state=view.state, task=view)

    @app.get("/api/robots", response_model=list[RobotInfo], tags=["robots"])
    async def robots() -> list[RobotInfo]:
        """Every robot: state, pose, queue, predicted finish."""
        return await call(ops.robots)

    async def service(name: str, in_service: bool) -> RobotInfo:
        """Put a robot out of or back into service."""
        robot = await call(ops.set_in_service, name, in_service)
        if robot is None:
            raise HTTPException(404, f"no robot {name!r}")
        return robot

    @app.post("/api/robots/{name}/out_of_service", response_model=RobotInfo, tags=["robots"])
    async def out_of_service(name: str) -> RobotInfo:
        """Take a robot out of service: its goal is canceled, its queued any-robot tasks move."""
        return await service(name, False)

    @app.post("/api/robots/{name}/in_service", response_model=RobotInfo, tags=["robots"])
    async def in_service(name: str) -> RobotInfo:
        """Put a robot back into service."""
        return await service(name, True)

    @app.get("/api/fleet", response_model=FleetInfo, tags=["fleet"])
    async def fleet() -> FleetInfo:
        """Mission, workspace and robot footprint (the dashboard's map)."""
        return await call(ops.info)

    @app.get("/api/events", tags=["fleet"], response_class=StreamingResponse)
    async def events() -> StreamingResponse:
        """Server-Sent Events: ``hello``, then ``task`` per change and ``robots`` at 2 Hz."""
        sub = hub.subscribe()  # before the snapshot: no change falls between the two
        try:
            hello = {
                "tasks": await call(ops.tasks, None, None),
                "robots": await call(ops.robots),
                "fleet": await call(ops.info),
            }
        except BaseException:
            hub.unsubscribe(sub)
            raise

        async def stream() -> Any:
            """The events until the server stops or the client leaves."""
            try:
                yield format_event("hello", jsonable_encoder(hello))
                while True:
                    try:
                        item = await asyncio.wait_for(sub.queue.get(), KEEPALIVE)
                    except TimeoutError:
                        yield ": keep-alive\n\n"
                        continue
                    if item is None:
                        return
                    yield item
            finally:
                hub.unsubscribe(sub)

        headers = {"Cache-Control": "no-store", "X-Accel-Buffering": "no"}
        return StreamingResponse(stream(), media_type="text/event-stream", headers=headers)

    def page(path: str) -> Callable[[], Awaitable[Response]]:
        """A route answering one dashboard file."""
        body, kind = files[path]

        async def answer() -> Response:
            """The file, from memory."""
            cls = HTMLResponse if path == "/" else Response
            return cls(body, media_type=kind, headers={"Content-Security-Policy": CSP})

        return answer

    for path in files:
        app.add_api_route(path, page(path), methods=["GET"], include_in_schema=False)
    _document_request(app)
    return limit_body(require_token(app, token))


def _document_request(app: FastAPI) -> None:
    """Put :class:`TaskRequest` (and its stop) into the OpenAPI schema's components.

    ``POST /api/tasks`` reads its body as plain JSON (the core's ``validate_request`` checks it,
    not FastAPI), so the schema is added by hand.
    """
    build = app.openapi

    def openapi() -> dict[str, Any]:
        """The generated schema plus the request's models (built once)."""
        if app.openapi_schema is None:
            schema = build()
            models = TaskRequest.model_json_schema(ref_template="#/components/schemas/{model}")
            components = schema.setdefault("components", {}).setdefault("schemas", {})
            components.update(models.pop("$defs", {}))
            components["TaskRequest"] = models
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi


def _path_loc(path: str) -> list[str | int]:
    """A field path of :class:`RequestError` (``stops[3].x``) as a location list."""
    if path == "(root)":
        return []
    parts = re.findall(r"\[\d+\]|[^.\[\]]+", path)
    return [int(p[1:-1]) if p.startswith("[") else p for p in parts]


def _package_file(name: str) -> bytes:
    """A dashboard file from the installed package (works offline, from any install)."""
    return resources.files("fleet.http").joinpath("static", name).read_bytes()


def require_token(app: Asgi, token: str | None) -> Asgi:
    """Answer 401 to every HTTP request without the bearer token.

    The token is taken from the ``Authorization: Bearer`` header, else from ``?token=`` (open
    the dashboard as ``/?token=...``), else from the :data:`COOKIE` cookie. A request let in by
    ``?token=`` gets that cookie (``HttpOnly``, ``SameSite=Strict``), so the page's own
    requests (its script, its ``EventSource``, which cannot send headers) carry it, and a page
    of another site cannot make the browser send it.

    Args:
        app: The application inside.
        token: The token, None to let everything through.

    Returns:
        The guarded application.
    """
    if token is None:
        return app
    expected = token.encode()
    cookie = f"{COOKIE}={token}; HttpOnly; SameSite=Strict; Path=/".encode()

    async def guarded(scope: Scope, receive: Receive, send: Send) -> None:
        """Check the header, the query or the cookie, in constant time."""
        if scope["type"] != "http":
            return await app(scope, receive, send)
        given, cookies = b"", b""
        for key, value in scope.get("headers", []):
            if key == b"authorization" and value[:7].lower() == b"bearer ":
                given = value[7:].strip()
            elif key == b"cookie":
                cookies = value
        query = parse_qs(scope.get("query_string", b"").decode("latin-1"))
        from_query = not given and bool(query.get("token"))
        if from_query:
            given = query["token"][0].encode()
        elif not given and cookies:
            jar = SimpleCookie(cookies.decode("latin-1"))
            given = jar[COOKIE].value.encode() if COOKIE in jar else b""
        if not hmac.compare_digest(given, expected):
            challenge = [(b"www-authenticate", b"Bearer")]
            return await _plain(send, 401, b"missing or wrong bearer token", challenge)
        if not from_query:
            return await app(scope, receive, send)

        async def with_cookie(message: dict[str, Any]) -> None:
            """Add the cookie to the answer's head."""
            if message["type"] == "http.response.start":
                message = {**message, "headers": [*message["headers"], (b"set-cookie", cookie)]}
            await send(message)

        await app(scope, receive, with_cookie)

    return guarded


def limit_body(app: Asgi, limit: int = MAX_BODY) -> Asgi:
    """Answer 413 to a request whose body is larger than ``limit`` bytes.

    A declared ``Content-Length`` over the limit is refused before anything is read; any other
    body (chunked) is read first, at most ``limit`` bytes of it, and handed on in one piece.

    Args:
        app: The application inside.
        limit: Largest body (bytes).

    Returns:
        The guarded application.
    """

    async def guarded(scope: Scope, receive: Receive, send: Send) -> None:
        """Read the body up to the limit, then run the application on it."""
        if scope["type"] != "http":
            return await app(scope, receive, send)
        for key, value in scope.get("headers", []):
            if key == b"content-length" and value.isdigit() and int(value) > limit:
                return await _plain(send, 413, f"request body over {limit} bytes".encode())
        chunks, size = [], 0
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client left
                return
            chunks.append(message.get("body", b""))
            size += len(chunks[-1])
            if size > limit:
                return await _plain(send, 413, f"request body over {limit} bytes".encode())
            if not message.get("more_body", False):
                break
        pending = [{"type": "http.request", "body": b"".join(chunks), "more_body": False}]

        async def replay() -> dict[str, Any]:
            """The whole body first, then the client's own messages (its disconnect)."""
            return pending.pop() if pending else await receive()

        await app(scope, replay, send)

    return guarded


async def _plain(
    send: Send, status: int, text: bytes, headers: list[tuple[bytes, bytes]] | None = None
) -> None:
    """Send a short JSON error answer ``{"detail": text}``."""
    body = b'{"detail":"' + text.replace(b'"', b"'") + b'"}'
    await send(
        {
            "type": "http.response.start",
            "status": status,
            "headers": [
                (b"content-type", b"application/json"),
                (b"content-length", str(len(body)).encode()),
                *(headers or []),
            ],
        }
    )
    await send({"type": "http.response.body", "body": body})
