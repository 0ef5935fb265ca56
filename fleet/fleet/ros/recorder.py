"""Record a run's topics into an MCAP bag (``run.mcap``), in its own process.

Usage: ``python -m fleet.ros.recorder OUT.mcap [--namespace NS]... [--topic NAME]...``
(``fleet run``, ``fleet serve`` and ``make demo`` start it through ``fleet.ros.bringup`` /
``sim_drake.processes``, niced, next to their report).

What is recorded: ``/clock``, for every robot namespace ``NS`` the topics in :data:`ROBOT_TOPICS`,
the global topics of :data:`GLOBAL_TOPICS` and any ``--topic``. A topic is subscribed once it is on
the ROS graph (checked every :data:`DISCOVERY_PERIOD` s), with the type the graph names (so a new
message package, e.g. ``sim_drake_msgs``, needs no change here) and a QoS matched to its
publishers as ``ros2 bag record`` does: reliable unless a publisher is best effort, transient
local when every publisher is (so the action status latched before the recorder started is
recorded too).

How: raw (serialized CDR) subscriptions, so nothing is deserialised; each message is written as
it came (``log_time`` = its reception time, ``publish_time`` = its source time, both Unix ns of the
wall clock, as rosbag2 writes them) with the ``mcap`` library into zstd chunks; the channel has
the ``offered_qos_profiles`` metadata and the schema the complete ``ros2msg`` text
(:mod:`fleet.outputs.msgdef`). The file is flushed (chunk closed, written to the OS) every
``--flush`` seconds. SIGINT / SIGTERM finish it (summary section with the chunk index and message
counts). After SIGKILL every chunk flushed before the kill is readable (``fleet.outputs.bag`` reads
such a file without its summary): at most the last ``--flush`` seconds are lost.

The node does not use sim time and has no executor: every :data:`POLL_PERIOD` s the loop takes
every queued message from every subscription (no Python callback, no wait-set round per message:
an executor cost 0.41 core at 20 robots, polling 0.06 core), looks at the graph while topics are
missing and flushes every ``--flush`` s. It lowers its own priority (``--nice``, default 10), so on
a loaded machine the sim and the servers win the CPU.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

from fleet.outputs import msgdef
from sim_drake.discovery import use_fast_discovery

ROBOT_TOPICS = (
    "odometry/filtered",
    "ground_truth/odom",
    "cmd_vel",
    "tf",
    "navigate_to_goal/_action/feedback",
    "navigate_to_goal/_action/status",
)
"""Relative topics recorded for every robot namespace."""

GLOBAL_TOPICS = (
    "/clock",
    "/drake_sim/collisions",
    "/drake_sim/separation",
    "/fleet/markers",
)
"""Topics recorded whenever they exist (the collision topics come with ``sim_drake_msgs``;
``/fleet/markers`` is the fleet's scene with the traffic reservations, :mod:`fleet.ros.markers`:
its publisher builds the scene only while subscribed, so recording it costs the fleet node the
2 Hz build)."""

DISCOVERY_PERIOD = 0.5
"""Seconds between two looks at the ROS graph for topics not yet recorded."""

DRAIN_LIMIT = 200
"""Most messages one poll takes from one subscription (its queue holds 100)."""

POLL_PERIOD = 0.05
"""Wall seconds between two polls of the subscriptions (20 Hz; a queue of 100 covers 5 s at
20 Hz, far more than one period)."""

NODE_NAME = "run_recorder"
"""The recorder's node name (``fleet.outputs.bag.recorder_subscribed`` looks for it)."""


def wanted_topics(namespaces: list[str], extra: list[str] = ()) -> list[str]:
    """The fully qualified topics to record.

    Args:
        namespaces: Robot namespaces (``""`` or ``/`` = root).
        extra: More topics (absolute, e.g. ``/fleet_runner/status``).

    Returns:
        Sorted unique names.
    """
    names = set(GLOBAL_TOPICS) | {t if t.startswith("/") else f"/{t}" for t in extra}
    for ns in namespaces:
        prefix = "/" + ns.strip("/") if ns.strip("/") else ""
        names.update(f"{prefix}/{t}" for t in ROBOT_TOPICS)
    return sorted(names)


def matched_qos(publishers: list[tuple[bool, bool]]) -> tuple[bool, bool]:
    """The subscription QoS that receives from every publisher (rosbag2's adaptive rule).

    Args:
        publishers: ``(reliable, transient_local)`` of each publisher.

    Returns:
        ``(reliable, transient_local)``: reliable when all publishers are, transient local when
        all are (a reliable or transient-local subscription would not match a best-effort or
        volatile publisher).
    """
    if not publishers:
        return True, False
    return all(r for r, _ in publishers), all(t for _, t in publishers)


def qos_metadata(publishers: list[dict[str, Any]]) -> str:
    """The ``offered_qos_profiles`` channel metadata as rosbag2 (Jazzy) writes it.

    Args:
        publishers: Per publisher ``history``, ``depth``, ``reliability``, ``durability``,
            ``liveliness`` (names as rosbag2 writes them, e.g. ``reliable``).

    Returns:
        A YAML list, one profile per publisher, durations "infinite" as rosbag2 writes them.
    """
    infinite = "\n    sec: 2147483647\n    nsec: 4294967295"
    out = []
    for p in publishers:
        out.append(
            f"- history: {p['history']}\n  depth: {p['depth']}\n"
            f"  reliability: {p['reliability']}\n  durability: {p['durability']}\n"
            f"  deadline:{infinite}\n"
            f"  lifespan:{infinite}\n  liveliness: {p['liveliness']}\n"
            f"  liveliness_lease_duration:{infinite}\n"
            "  avoid_ros_namespace_conventions: false"
        )
    return "\n".join(out)


def message_class(type_name: str) -> Any:
    """Import the Python class of a ROS type name from the graph.

    Args:
        type_name: ``pkg/msg/Type``, or an action's generated type such as
            ``pkg/action/X_FeedbackMessage``.

    Returns:
        The class (needed to create a subscription, even a raw one).

    Raises:
        ImportError: When the package is not importable or has no such type.
    """
    package, kind, short = msgdef.split_type(type_name)
    module = importlib.import_module(f"{package}.{kind}")
    if hasattr(module, short):
        return getattr(module, short)
    base, _, part = short.rpartition("_")
    action = getattr(module, base, None)
    found = getattr(action, part, None) or getattr(getattr(action, "Impl", None), part, None)
    if found is None:
        raise ImportError(f"no type {type_name}")
    return found


def _qos_names(info: Any) -> dict[str, Any]:
    """One publisher's QoS as the names rosbag2 writes."""
    q = info.qos_profile
    return {
        "history": q.history.name.lower(),
        "depth": q.depth,
        "reliability": q.reliability.name.lower(),
        "durability": q.durability.name.lower(),
        "liveliness": q.liveliness.name.lower(),
    }


class BagRecorder:
    """Subscribes to the wanted topics as they appear and writes every message to an MCAP writer.

    Attributes:
        counts: Messages written per topic.
    """

    def __init__(self, node: Any, writer: Any, topics: list[str]) -> None:
        """Prepare (subscriptions are made by :meth:`discover`).

        Args:
            node: The rclpy node (not on sim time).
            writer: A started ``mcap.writer.Writer``.
            topics: Fully qualified topic names to record.
        """
        self.node = node
        self.writer = writer
        self.topics = set(topics)
        self.counts: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._subs: dict[str, Any] = {}
        self._taking: list[tuple[str, int, Any]] = []

    def discover(self) -> None:
        """Subscribe to every wanted topic that now has a publisher on the graph."""
        from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

        for name, types in self.node.get_topic_names_and_types():
            if name not in self.topics or name in self._subs or not types:
                continue
            infos = self.node.get_publishers_info_by_topic(name)
            if not infos:
                continue
            log = self.node.get_logger()
            try:
                cls = message_class(types[0])
                text = msgdef.full_text(types[0], _share_dir)
            except (ImportError, msgdef.DefinitionNotFoundError, ValueError) as exc:
                log.warn(f"not recording {name} ({types[0]}): {exc}")
                self._subs[name] = None
                continue
            schema_id = self._schemas.get(types[0])
            if schema_id is None:
                schema_id = self.writer.register_schema(types[0], "ros2msg", text.encode())
                self._schemas[types[0]] = schema_id
            profiles = [_qos_names(i) for i in infos]
            metadata = {"offered_qos_profiles": qos_metadata(profiles), "topic_type_hash": ""}
            channel = self.writer.register_channel(name, "cdr", schema_id, metadata)
            reliable, latched = matched_qos(
                [
                    (
                        i.qos_profile.reliability == ReliabilityPolicy.RELIABLE,
                        i.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                    )
                    for i in infos
                ]
            )
            rel, dur = ReliabilityPolicy, DurabilityPolicy
            qos = QoSProfile(
                depth=100,
                reliability=rel.RELIABLE if reliable else rel.BEST_EFFORT,
                durability=dur.TRANSIENT_LOCAL if latched else dur.VOLATILE,
            )
            self.counts[name] = 0
            # Taken by poll(), never through an executor: the callback is not called.
            sub = self.node.create_subscription(cls, name, _unused, qos, raw=True)
            self._subs[name] = sub
            self._taking.append((name, channel, sub))
            log.info(f"recording {name} [{types[0]}] reliable={reliable} transient={latched}")

    def poll(self) -> int:
        """Take every message queued on every subscription and write it.

        One pass over the subscriptions per call, each drained (at most :data:`DRAIN_LIMIT`):
        no executor round and no Python callback per message, what keeps the recorder at a
        fraction of a core with 20 robots. The time stamps are the middleware's (reception and
        source time), so the polling period does not change them.

        Returns:
            Messages written.
        """
        add = self.writer.add_message
        written = 0
        for topic, channel, sub in self._taking:
            n = self.counts[topic]
            with sub.handle:
                for _ in range(DRAIN_LIMIT):
                    taken = sub.handle.take_message(sub.msg_type, True)
                    if taken is None:
                        break
                    data, info = taken
                    add(
                        channel,
                        log_time=info.get("received_timestamp") or time.time_ns(),
                        data=data,
                        publish_time=info.get("source_timestamp") or 0,
                        sequence=n,
                    )
                    n += 1
            written += n - self.counts[topic]
            self.counts[topic] = n
        return written

    def missing(self) -> list[str]:
        """Wanted topics not (yet) recorded.

        Returns:
            Their names, sorted.
        """
        return sorted(self.topics - set(self._subs))


def recorder_missing(node: Any, topics: list[str] | tuple[str, ...]) -> list[str]:
    """Topics the run's recorder (node :data:`NODE_NAME`) has not subscribed yet, seen on the graph.

    Who starts a recorder and then the part of a run that must be in the bag waits until this is
    empty (e.g. the GP2 harness before the client starts).

    Args:
        node: Any rclpy node on the run's domain.
        topics: Fully qualified topic names.

    Returns:
        Those without a subscription of the recorder.
    """
    return [
        t
        for t in topics
        if not any(i.node_name == NODE_NAME for i in node.get_subscriptions_info_by_topic(t))
    ]


def _unused(_msg: object) -> None:
    """The subscriptions' callback; never called (:meth:`BagRecorder.poll` takes the messages)."""


def _share_dir(package: str) -> Path:
    """``share/<package>`` through the ament index (LookupError when not installed)."""
    from ament_index_python.packages import get_package_share_directory

    return Path(get_package_share_directory(package))


def record(out: Path, topics: list[str], flush_period: float = 1.0) -> dict[str, int]:
    """Record until SIGINT or SIGTERM, then finish the file.

    Args:
        out: The MCAP file (replaced; parent folders are created).
        topics: Fully qualified topics (see :func:`wanted_topics`).
        flush_period: Wall seconds between two flushes (what a SIGKILL can lose).

    Returns:
        Messages written per topic.
    """
    import mcap
    import rclpy
    from mcap.writer import CompressionType, Writer
    from rclpy.signals import SignalHandlerOptions

    stop = {"signal": 0}

    def on_signal(signum: int, _frame: object) -> None:
        """Ask the loop to stop (the file is finished after the loop)."""
        stop["signal"] = signum

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, on_signal)
    out.parent.mkdir(parents=True, exist_ok=True)
    stream = open(out, "wb")  # noqa: SIM115 - closed after writer.finish() below
    writer = Writer(stream, chunk_size=512 * 1024, compression=CompressionType.ZSTD)
    writer.start(profile="ros2", library=f"fleet.ros.recorder (mcap {mcap.__version__})")
    use_fast_discovery(os.environ)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node(NODE_NAME)
    recorder = BagRecorder(node, writer, topics)
    next_look = next_flush = time.monotonic()
    try:
        while not stop["signal"]:
            now = time.monotonic()
            if now >= next_look:
                if recorder.missing():
                    recorder.discover()
                next_look = now + DISCOVERY_PERIOD
            recorder.poll()
            if now >= next_flush:
                writer.flush()
                next_flush = now + flush_period
            time.sleep(POLL_PERIOD)
        recorder.poll()  # what arrived until the signal
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        writer.finish()
        stream.close()
    return recorder.counts


def main(argv: list[str] | None = None) -> int:
    """The recorder's command line (see the module docstring).

    Args:
        argv: Arguments without the program name; defaults to ``sys.argv[1:]``.

    Returns:
        0 after a clean finish.
    """
    parser = argparse.ArgumentParser(
        prog="python -m fleet.ros.recorder", description=__doc__.split("\n")[0]
    )
    parser.add_argument("out", type=Path, help="MCAP file to write (e.g. out/<mission>/run.mcap)")
    parser.add_argument("--namespace", action="append", default=[], help="robot namespace")
    parser.add_argument("--topic", action="append", default=[], help="another topic to record")
    parser.add_argument("--flush", type=float, default=1.0, help="seconds between flushes")
    parser.add_argument("--nice", type=int, default=10, help="priority increment (0 = none)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    if args.nice:
        os.nice(args.nice)
    counts = record(args.out, wanted_topics(args.namespace, args.topic), args.flush)
    total = sum(counts.values())
    sys.stderr.write(f"recorder: {total} messages on {len(counts)} topics in {args.out}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
