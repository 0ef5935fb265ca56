"""The operator's HTTP side of ``fleet serve``: JSON API, Server-Sent Events, the web dashboard.

What it is: :mod:`~fleet.http.models` (the pydantic request and response bodies),
:mod:`~fleet.http.board` (the tasks as the task log tells them), :mod:`~fleet.http.hub` (fan-out
of events to the ``/api/events`` streams), :mod:`~fleet.http.app` (the FastAPI application, its
bearer-token and body-size guards), :mod:`~fleet.http.server` (address rules, the uvicorn thread)
and ``static/`` (the dashboard: plain HTML, JavaScript and CSS, shipped as package data).

Execution model: uvicorn runs in its own thread with its own asyncio loop. Nothing here touches
rclpy or the dispatcher: every request goes through a :class:`~fleet.http.app.FleetOps`, whose
``run`` hands a call to the thread that owns the fleet (``fleet.ros.http_bridge``: the rclpy
executor) and returns a future the request awaits.

What it may import: the standard library, pydantic, FastAPI / Starlette, uvicorn, and
``fleet.core``, ``fleet.outputs`` and ``fleet.http`` itself. Never rclpy, a ROS message package,
``fleet.ros`` or the command line (``fleet/test/test_fleet_layers.py``).
"""
