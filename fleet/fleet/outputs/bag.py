"""Read a run's bag (``run.mcap``, :mod:`fleet.ros.recorder`): the one source of plots and tables.

ROS-free (no rclpy): messages are decoded with ``mcap_ros2`` from the ``ros2msg`` schemas in the
file, so a bag can be read anywhere the ``mcap`` packages are installed. Used by ``fleet plot``,
the summary of ``fleet run`` and the GP2 demo (``devkit.gp2_mission``).

A finished file (the recorder got SIGINT / SIGTERM) is read through its summary section; an
unfinished one (the recorder was killed) is read from the start up to the last complete chunk,
which is everything flushed before the kill (:attr:`BagInfo.finished` tells which).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

BAG_NAME = "run.mcap"
"""The bag's file name, next to the report (``report.json`` / ``tasks.jsonl``)."""


@dataclass
class BagMessage:
    """One decoded message.

    Attributes:
        topic: Its topic.
        log_time: Reception time (Unix ns, wall clock).
        msg: The decoded message (attributes as the ROS fields).
    """

    topic: str
    log_time: int
    msg: Any


@dataclass
class BagInfo:
    """What a bag holds (``ros2 bag info`` in short).

    Attributes:
        finished: Whether the file has its summary section (recorder stopped cleanly).
        types: Message type per topic (the schema name).
        counts: Messages per topic.
        schema_encodings: Schema encoding per topic (``ros2msg``).
        message_encodings: Message encoding per topic (``cdr``).
        start: First log time (Unix ns), 0 when empty.
        end: Last log time (Unix ns), 0 when empty.
    """

    finished: bool
    types: dict[str, str] = field(default_factory=dict)
    counts: dict[str, int] = field(default_factory=dict)
    schema_encodings: dict[str, str] = field(default_factory=dict)
    message_encodings: dict[str, str] = field(default_factory=dict)
    start: int = 0
    end: int = 0


def _decodable(schema: Any) -> Any:
    """The schema with action type names made acceptable to ``mcap_ros2``'s parser.

    ``rosidl`` names an action's generated types ``X_Feedback``, ``X_FeedbackMessage``; the parser
    vendored by ``mcap_ros2`` refuses an ``_`` in a type name. For decoding only, those names are
    written without it (the file keeps the real names).
    """
    import re

    from mcap.records import Schema

    text = schema.data.decode()
    names = {schema.name.rsplit("/", 1)[-1]} | set(re.findall(r"^MSG: \S+/(\w+)$", text, re.M))
    odd = sorted((n for n in names if "_" in n), key=len, reverse=True)
    if not odd:
        return schema
    pattern = re.compile(r"\b(" + "|".join(map(re.escape, odd)) + r")\b")
    fix = lambda s: pattern.sub(lambda m: m[1].replace("_", ""), s)  # noqa: E731
    return Schema(
        id=schema.id, name=fix(schema.name), encoding=schema.encoding, data=fix(text).encode()
    )


def _records(path: Path, decode: bool, topics: Iterable[str] | None) -> Iterator[tuple]:
    """``(schema, channel, message, decoded or None)`` in file order, up to a truncated tail."""
    from mcap.exceptions import McapError
    from mcap.reader import NonSeekingReader
    from mcap_ros2.decoder import DecoderFactory

    wanted = None if topics is None else set(topics)
    factory = DecoderFactory()
    decoders: dict[int, Any] = {}
    with open(path, "rb") as f:
        reader = NonSeekingReader(f)
        it = reader.iter_messages(log_time_order=False)
        while True:
            try:
                schema, channel, message = next(it)
            except StopIteration:
                return
            except (McapError, EOFError, ValueError, OSError):
                return  # the unfinished tail of a killed recorder
            if wanted is not None and channel.topic not in wanted:
                continue
            decoded = None
            if decode and schema is not None:
                if channel.id not in decoders:
                    decoders[channel.id] = factory.decoder_for(
                        channel.message_encoding, _decodable(schema)
                    )
                decoded = decoders[channel.id](message.data)
            yield schema, channel, message, decoded


def info(path: str | Path) -> BagInfo:
    """Channels, types and counts of a bag (finished or not).

    Args:
        path: The MCAP file.

    Returns:
        The :class:`BagInfo`; for an unfinished file the counts are those of the readable part.
    """
    from mcap.reader import make_reader

    path = Path(path)
    finished = False
    try:
        with open(path, "rb") as f:
            finished = make_reader(f).get_summary() is not None
    except Exception:  # noqa: BLE001 - any broken footer means: not finished
        finished = False
    out = BagInfo(finished=finished)
    for schema, channel, message, _ in _records(path, False, None):
        t = channel.topic
        out.types[t] = schema.name if schema else ""
        out.schema_encodings[t] = schema.encoding if schema else ""
        out.message_encodings[t] = channel.message_encoding
        out.counts[t] = out.counts.get(t, 0) + 1
        out.start = message.log_time if not out.start else min(out.start, message.log_time)
        out.end = max(out.end, message.log_time)
    return out


def messages(path: str | Path, topics: Iterable[str] | None = None) -> list[BagMessage]:
    """Every (readable) message of a bag, decoded, in log-time order.

    Args:
        path: The MCAP file.
        topics: Only these topics; None = all.

    Returns:
        The messages.
    """
    out = [
        BagMessage(channel.topic, message.log_time, decoded)
        for _, channel, message, decoded in _records(Path(path), True, topics)
    ]
    out.sort(key=lambda m: m.log_time)
    return out


def stamp(msg: Any) -> float:
    """A message's header stamp.

    Args:
        msg: A decoded message with a ``header``.

    Returns:
        Seconds (ROS time of the publisher: sim time in the sim).
    """
    s = msg.header.stamp
    return s.sec + s.nanosec * 1e-9


def pose_sample(msg: Any) -> tuple[float, float, float, float]:
    """``(stamp, x, y, yaw)`` of a decoded ``nav_msgs/Odometry``.

    Args:
        msg: The odometry message.

    Returns:
        Header stamp (s), position (m) and yaw (rad) in the message's frame.
    """
    from group_gp2.quaternion import yaw_from_quaternion  # the repository's one yaw helper

    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    return stamp(msg), p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w)


class SimClock:
    """Sim time at a wall-clock reception time, from the bag's ``/clock`` messages."""

    def __init__(self, clock: list[BagMessage]) -> None:
        """Index the ``/clock`` messages.

        Args:
            clock: ``/clock`` messages in log-time order.
        """
        import bisect

        self._bisect = bisect.bisect_right
        self._log = [m.log_time for m in clock]
        self._sim = [m.msg.clock.sec + m.msg.clock.nanosec * 1e-9 for m in clock]

    def at(self, log_time: int) -> float:
        """The latest ``/clock`` received at or before a reception time.

        Args:
            log_time: Unix ns.

        Returns:
            Sim seconds (0 before the first ``/clock``).
        """
        i = self._bisect(self._log, log_time)
        return self._sim[i - 1] if i else 0.0


def topic(namespace: str, relative: str) -> str:
    """A robot's fully qualified topic.

    Args:
        namespace: Robot namespace (``""`` = root).
        relative: E.g. ``ground_truth/odom``.

    Returns:
        E.g. ``/robot1/ground_truth/odom``.
    """
    ns = namespace.strip("/")
    return f"/{ns}/{relative}" if ns else f"/{relative}"


def robot_paths(
    path: str | Path, namespaces: list[str], source: str = "ground_truth/odom"
) -> dict[str, list[tuple[float, float, float, float]]]:
    """Every robot's recorded poses.

    Args:
        path: The bag.
        namespaces: Robot namespaces.
        source: The odometry topic (relative) to read.

    Returns:
        Namespace -> ``[(stamp, x, y, yaw), ...]`` in log-time order (empty when not recorded).
    """
    names = {topic(ns, source): ns for ns in namespaces}
    out: dict[str, list] = {ns: [] for ns in namespaces}
    for m in messages(path, names):
        out[names[m.topic]].append(pose_sample(m.msg))
    return out


def recorded_namespaces(path: str | Path, source: str = "ground_truth/odom") -> list[str]:
    """Robot namespaces that have a ``source`` topic in the bag.

    Args:
        path: The bag.
        source: Relative topic that every robot has.

    Returns:
        Sorted namespaces (``""`` for the root namespace).
    """
    suffix = "/" + source
    return sorted(t[: -len(suffix)] for t in info(path).types if t.endswith(suffix))


def path_length(samples: list[tuple[float, ...]]) -> float:
    """Length of a planar path.

    Args:
        samples: ``(t, x, y, ...)`` samples in order.

    Returns:
        Sum of the distances between consecutive samples (m).
    """
    return sum(
        math.hypot(b[1] - a[1], b[2] - a[2]) for a, b in zip(samples, samples[1:], strict=False)
    )


SUMMARY_LINE = (
    "  {robot}: travelled {ground_truth_m:.2f} m (odometry {odometry_m:.2f} m) in {sim_s:.1f} s "
    "of sim time, {cmd_vel} cmd_vel recorded"
)
"""One robot's line of the recorded summary (the keys of :func:`robot_summary`)."""


def robot_summary(path: str | Path, robots: list[tuple[str, str]]) -> list[dict[str, Any]]:
    """Per-robot numbers of a recorded run (the ``fleet run`` summary's recorded part).

    Args:
        path: The bag.
        robots: ``(name, namespace)`` of each robot.

    Returns:
        Per robot: ``robot``, ``ground_truth_m`` and ``odometry_m`` (path lengths),
        ``sim_s`` (first to last ground-truth stamp), ``cmd_vel`` (commands recorded).
    """
    spaces = [ns for _, ns in robots]
    truth = robot_paths(path, spaces)
    odom = robot_paths(path, spaces, "odometry/filtered")
    counts = info(path).counts
    rows = []
    for name, ns in robots:
        t = truth[ns]
        rows.append(
            {
                "robot": name,
                "ground_truth_m": path_length(t),
                "odometry_m": path_length(odom[ns]),
                "sim_s": t[-1][0] - t[0][0] if t else 0.0,
                "cmd_vel": counts.get(topic(ns, "cmd_vel"), 0),
            }
        )
    return rows
