"""``/fleet/markers``: the scene (:mod:`fleet.outputs.scene`) as ``visualization_msgs/MarkerArray``.

:class:`MarkerPublisher` hangs off a fleet node (``fleet run``'s
:class:`fleet.ros.runner.MissionRunner` and ``fleet serve``'s :class:`fleet.ros.serve.ServeNode`,
both :class:`fleet.ros.adapter.FleetNode`). Its 2 Hz timer (steady clock: it runs before ``/clock``
and while the sim is paused) samples each robot's path; only while someone listens (a DDS subscriber
of ``/fleet/markers``, or a sink such as the Foxglove live view, :mod:`fleet.ros.live`) it builds
the scene and publishes it. Every array starts with a ``DELETEALL`` marker, so markers of robots,
goals or layers that are gone vanish from RViz and Foxglove; each marker also has a lifetime, so a
viewer left open after the fleet stopped clears itself.

The traffic layers come from the dispatch core's status
(:func:`fleet.outputs.scene.traffic_reservations`: the space each robot holds, and the space a
blocked robot waits for) and, with traffic ``spacetime``, the critical sections ahead with their
passing order and where robots wait for them (:func:`fleet.outputs.scene.traffic_sections`,
layers ``section`` and ``wait``); a blocked robot's label names whom it waits for, and an inserted
side-step goal (the node's ``inserted_goals``, :class:`fleet.ros.adapter.FleetNode`) is marked as
such.

The predicted path of a robot's current goal is the :func:`fleet.core.eta.predict` rollout (the GP2
controller on the sim's robot model, about 4 ms), computed once per goal from the pose where the
robot was when the scene first showed that goal.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from fleet.core.dispatch.traffic_gate import HOLD_PREFIX
from fleet.core.eta import predict
from fleet.outputs.scene import (
    Kind,
    Reservation,
    RobotScene,
    Shape,
    Trail,
    build_scene,
    split_state,
    traffic_reservations,
    traffic_sections,
)

#: Topic of the scene (absolute: one per fleet, like ``/fleet/navigate_to_goal``).
MARKERS_TOPIC = "/fleet/markers"
#: Frame of every marker.
FRAME = "odom"
#: Publishing period (s, steady clock).
PERIOD_S = 0.5
#: Lifetime (s) of each marker: several periods, so a loaded machine does not make them blink.
LIFETIME_S = 5.0
#: Every n-th rollout sample (one per 50 ms control tick) is kept for the predicted path.
PREDICTION_STRIDE = 5

_TYPES = {
    Kind.CUBE: Marker.CUBE,
    Kind.ARROW: Marker.ARROW,
    Kind.TEXT: Marker.TEXT_VIEW_FACING,
    Kind.LINE_STRIP: Marker.LINE_STRIP,
    Kind.SPHERE_LIST: Marker.SPHERE_LIST,
    Kind.CYLINDER: Marker.CYLINDER,
}


def _marker(shape: Shape, stamp: Any, frame: str, lifetime: Duration) -> Marker:
    """One marker of a shape."""
    m = Marker()
    m.header.frame_id, m.header.stamp = frame, stamp
    m.ns, m.id, m.type, m.action = shape.ns, shape.id, _TYPES[shape.kind], Marker.ADD
    x, y, yaw = shape.pose
    m.pose.position.x, m.pose.position.y, m.pose.position.z = float(x), float(y), float(shape.z)
    m.pose.orientation.z, m.pose.orientation.w = math.sin(yaw / 2.0), math.cos(yaw / 2.0)
    m.scale.x, m.scale.y, m.scale.z = (float(v) for v in shape.scale)
    m.color = ColorRGBA(r=shape.color[0], g=shape.color[1], b=shape.color[2], a=shape.color[3])
    m.points = [Point(x=float(px), y=float(py), z=float(pz)) for px, py, pz in shape.points]
    m.text = shape.text
    m.lifetime = lifetime
    return m


def marker_array(
    shapes: Sequence[Shape], stamp: Any, frame: str = FRAME, lifetime_s: float = LIFETIME_S
) -> MarkerArray:
    """The scene as a MarkerArray: a ``DELETEALL`` marker first, then one marker per shape.

    Args:
        shapes: The scene (:func:`fleet.outputs.scene.build_scene`).
        stamp: ``builtin_interfaces/Time`` of every header (the node's clock: sim time).
        frame: Frame of every marker.
        lifetime_s: Lifetime of each marker (s).

    Returns:
        The array (namespaces = scene layers, ids = the shapes' stable ids).
    """
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id, clear.header.stamp = frame, stamp
    whole = int(lifetime_s)
    lifetime = Duration(sec=whole, nanosec=int((lifetime_s - whole) * 1e9))
    return MarkerArray(markers=[clear, *(_marker(s, stamp, frame, lifetime) for s in shapes)])


class MarkerPublisher:
    """Publishes a fleet node's scene on ``/fleet/markers`` at 2 Hz while anyone listens.

    The node must offer ``status()`` (:class:`fleet.core.dispatch.RobotStatus` per robot),
    ``snapshot()`` (:class:`fleet.outputs.view.RobotView` per robot, same order), ``task_specs``
    (open tasks by id) and ``inserted_goals`` (open side-steps by id), as
    :class:`fleet.ros.runner.MissionRunner` and :class:`fleet.ros.serve.ServeNode` do.

    Attributes:
        reservations: Turns the node's ``status()`` into the reserved space to draw (default
            :func:`fleet.outputs.scene.traffic_reservations`: held and wanted space; nothing with
            traffic off); None: none.
        sinks: Other receivers of the scene (the Foxglove view, :class:`fleet.ros.live.LiveView`):
            ``wanted() -> bool`` says whether it listens now, ``send(msg, robots)`` receives the
            array and the robots it shows.
        published: Arrays published on the DDS topic so far.
    """

    def __init__(self, node: Node, topic: str = MARKERS_TOPIC, period_s: float = PERIOD_S) -> None:
        """Create the publisher and its steady timer on ``node``.

        Args:
            node: The fleet node (see the class docstring).
            topic: Topic name.
            period_s: Period (s, steady clock) of sampling and publishing.
        """
        self.node = node
        self.pub = node.create_publisher(MarkerArray, topic, 1)
        self.reservations: Callable[[Sequence[Any]], Sequence[Reservation]] | None = (
            traffic_reservations
        )
        self.sinks: list[Any] = []
        self.published = 0
        self.trails: dict[str, Trail] = {}
        self._predicted: dict[str, tuple[str, tuple[tuple[float, float], ...]]] = {}
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.timer = node.create_timer(period_s, self.tick, clock=self._steady)

    def listening(self) -> bool:
        """Whether anyone wants the scene now.

        Returns:
            True with a DDS subscriber of the topic or a sink.
        """
        return self.pub.get_subscription_count() > 0 or any(s.wanted() for s in self.sinks)

    def tick(self) -> None:
        """Sample the paths; build and publish the scene if anyone listens."""
        statuses = self.node.status()
        for s in statuses:
            self.trails.setdefault(s.name, Trail()).add(s.pose[0], s.pose[1])
        dds = self.pub.get_subscription_count() > 0
        sinks = [s for s in self.sinks if s.wanted()]
        if not dds and not sinks:
            return
        robots = self.robots(statuses)
        reserved, sections = (), []
        if self.reservations is not None:
            reserved, sections = self.reservations(statuses), traffic_sections(statuses)
        shapes = build_scene(robots, reserved, sections=sections)
        msg = marker_array(shapes, self.node.get_clock().now().to_msg())
        if dds:
            self.pub.publish(msg)
            self.published += 1
        for sink in sinks:
            sink.send(msg, robots)

    def robots(self, statuses: Sequence[Any] | None = None) -> list[RobotScene]:
        """What the scene shows of each robot now.

        Args:
            statuses: The node's ``status()`` (read again when None).

        Returns:
            One :class:`fleet.outputs.scene.RobotScene` per robot, in the fleet's order.
        """
        statuses = self.node.status() if statuses is None else statuses
        specs = self.node.task_specs
        steps = self.node.inserted_goals
        out = []
        for s, view in zip(statuses, self.node.snapshot(), strict=True):
            goal = None
            predicted: tuple[tuple[float, float], ...] = ()
            if s.current is not None and s.current in specs:
                t = specs[s.current]
                goal = (t.x, t.y, t.final_heading)
                predicted = self._prediction(s.name, s.current, s.pose, goal)
            queued = tuple(
                (specs[q].x, specs[q].y, specs[q].final_heading) for q in s.queue if q in specs
            )
            trail = self.trails.get(s.name, Trail()).points
            out.append(RobotScene(name=s.name, state=split_state(str(view.state), s.waits_for),
                                  pose=tuple(s.pose), goal=goal, queued=queued,
                                  trail=tuple(trail), predicted=predicted,
                                  waits_for=tuple(s.waits_for),
                                  sidestep=steps.get(s.current),
                                  inserted_label=_hold_label(s)))  # fmt: skip
        return out

    def _prediction(
        self, robot: str, task: str, pose: Sequence[float], goal: tuple[float, float, float]
    ) -> tuple[tuple[float, float], ...]:
        """The rollout path of ``task`` from where the robot was when first asked (cached)."""
        cached = self._predicted.get(robot)
        if cached is not None and cached[0] == task:
            return cached[1]
        try:
            samples = predict(tuple(pose), goal).samples
        except ValueError:
            samples = ()
        path = tuple((p.x, p.y) for p in samples[::PREDICTION_STRIDE])
        if samples:
            path += ((samples[-1].x, samples[-1].y),)
        self._predicted[robot] = (task, path)
        return path


def _hold_label(status: Any) -> str:
    """``hold of r2: waiting for r1 at section 1`` while a robot drives to a traffic hold point.

    Args:
        status: The robot's :class:`fleet.core.dispatch.RobotStatus`.

    Returns:
        The text ("" unless its current goal is a traffic hold).
    """
    if status.current and status.current.startswith(HOLD_PREFIX):
        return f"hold of {status.name}: {status.traffic_note}".rstrip(": ")
    return ""
