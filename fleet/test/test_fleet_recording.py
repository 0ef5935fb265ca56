"""Recording a run into ``run.mcap``: message definitions, QoS rules, a sim run, Ctrl-C, kill -9.

The pure rules (the ``ros2msg`` text rosbag2 writes, the QoS matching, the topic list) are checked
in milliseconds; the recording itself with the real Drake sim, one real GP2 server and the real
recorder process over Fast DDS, read back with ``mcap`` / ``mcap_ros2``. ``ros2 bag`` (ros2cli) is
not installable here, so the schema text is checked against rosbag2's algorithm and format
(``LocalMessageDefinitionSource``), and the file with the ``mcap`` libraries' own readers.
"""

import signal
import time
from pathlib import Path

import pytest
from action_msgs.msg import GoalStatus
from mcap.reader import NonSeekingReader, make_reader
from mcap_ros2.reader import read_ros2_messages
from nav_msgs.msg import Odometry
from rclpy.action import ActionClient
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from devkit.gp2_mission import outputs, records
from devkit.testing.fleet_system_probe import fleet
from devkit.testing.spin import spin_until, wait_until
from fleet.outputs import bag, msgdef, plot
from fleet.ros import recorder
from fleet.ros.bringup import Bringup
from group_gp2_interfaces.action import NavigateToGoal
from sim_drake import processes

SEP = "=" * 80
NS = "/robot1"
ROBOT_TOPICS = [f"{NS}/{t}" for t in recorder.ROBOT_TOPICS]


# ------------------------------------------------------------------ ros2msg text (ROS-free)


SHARE_FILES = {
    "a/msg/Top.msg": "# top\nb/Leaf leaf\nMid mid  # same package\nb/Leaf[] more\n",
    "a/msg/Mid.msg": "b/Leaf x\nuint8 K = 1\nstring name\n",
    "b/msg/Leaf.msg": "float64 v\n",
    "p/action/Go.action": "int32 g\n---\nbool ok\n---\nc/Pt here\n",
    "c/msg/Pt.msg": "float64 x\n",
    "unique_identifier_msgs/msg/UUID.msg": "uint8[16] uuid\n",
}
"""A small installed share tree: messages, a nested dependency, an action."""


def _share(tmp_path: Path, files: dict[str, str]) -> msgdef.ShareDir:
    """A fake ament share tree of ``pkg/kind/File`` texts; its lookup function."""
    for rel, text in files.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)

    def share_dir(package: str) -> Path:
        """The package's folder, LookupError when absent."""
        if not (tmp_path / package).is_dir():
            raise LookupError(package)
        return tmp_path / package

    return share_dir


def test_full_text_is_rosbag2s_ros2msg_format(tmp_path: Path) -> None:
    """Root text, then each dependency once, sorted, depth first, after 80 '=' and 'MSG: p/T'."""
    share = _share(tmp_path, SHARE_FILES)
    assert msgdef.full_text("a/msg/Top", share) == (
        "# top\nb/Leaf leaf\nMid mid  # same package\nb/Leaf[] more\n"
        f"\n{SEP}\nMSG: a/Mid\nb/Leaf x\nuint8 K = 1\nstring name\n"
        f"\n{SEP}\nMSG: b/Leaf\nfloat64 v\n"
    )


def test_action_types_are_built_from_the_action_file(tmp_path: Path) -> None:
    """Goal / result / feedback sections and the generated FeedbackMessage, which rosbag2 lacks."""
    share = _share(tmp_path, SHARE_FILES)
    assert msgdef.definition("p/action/Go_Goal", share) == "int32 g\n"
    assert msgdef.definition("p/action/Go_Result", share) == "bool ok\n"
    assert msgdef.full_text("p/action/Go_FeedbackMessage", share) == (
        "unique_identifier_msgs/UUID goal_id\np/Go_Feedback feedback\n"
        f"\n{SEP}\nMSG: p/Go_Feedback\nc/Pt here\n"
        f"\n{SEP}\nMSG: c/Pt\nfloat64 x\n"
        f"\n{SEP}\nMSG: unique_identifier_msgs/UUID\nuint8[16] uuid\n"
    )
    with pytest.raises(msgdef.DefinitionNotFoundError, match="p/msg/Nope"):
        msgdef.full_text("p/msg/Nope", share)
    with pytest.raises(msgdef.DefinitionNotFoundError, match="'zz' is not installed"):
        msgdef.full_text("zz/msg/X", share)
    with pytest.raises(ValueError, match="not a ROS type name"):
        msgdef.split_type("Odometry")


def test_installed_odometry_definition_lists_its_dependencies_as_rosbag2_does() -> None:
    """nav_msgs/msg/Odometry from the venv's share folders: the installed text, 9 dependencies."""
    from ament_index_python.packages import get_package_share_directory

    text = msgdef.full_text("nav_msgs/msg/Odometry", recorder._share_dir)
    own = (Path(get_package_share_directory("nav_msgs")) / "msg" / "Odometry.msg").read_text()
    assert text.startswith(own + f"\n{SEP}\nMSG: geometry_msgs/PoseWithCovariance\n")
    assert [line for line in text.splitlines() if line.startswith("MSG:")] == [
        "MSG: geometry_msgs/PoseWithCovariance", "MSG: geometry_msgs/Pose",
        "MSG: geometry_msgs/Point", "MSG: geometry_msgs/Quaternion",
        "MSG: geometry_msgs/TwistWithCovariance", "MSG: geometry_msgs/Twist",
        "MSG: geometry_msgs/Vector3", "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time",
    ]  # fmt: skip


def test_qos_and_topic_rules() -> None:
    """Subscriptions match every publisher; every robot gets its six topics plus the globals."""
    assert recorder.matched_qos([(True, True)]) == (True, True)  # action status: latched
    assert recorder.matched_qos([(True, True), (True, False)]) == (True, False)
    assert recorder.matched_qos([(False, False), (True, False)]) == (False, False)
    topics = recorder.wanted_topics(["", "/r1", "r2/"], ["/fleet_runner/status"])
    assert "/odometry/filtered" in topics and "/r2/navigate_to_goal/_action/status" in topics
    assert {"/clock", "/fleet_runner/status", "/drake_sim/collisions"} <= set(topics)
    assert len(topics) == 3 * len(recorder.ROBOT_TOPICS) + len(recorder.GLOBAL_TOPICS) + 1


# ------------------------------------------------------------------ a real recording


def _sim_and_recorder(out: Path, env: dict[str, str], servers: bool) -> Bringup:
    """Start the sim with one robot in ``/robot1`` (and its server), and the recorder."""
    robots = out / "robots.yaml"
    out.mkdir(parents=True, exist_ok=True)
    robots.write_text(
        f"robots:\n  - name: robot1\n    namespace: {NS}\n    start: {{x: 0, y: 0}}\n"
    )
    bringup = Bringup(out, env)
    bringup.start_recorder([NS])
    bringup._spawn(
        "sim",
        ["python", "-m", "sim_drake.node", "--ros-args", "-p", f"robots_file:={robots}",
         "-p", "real_time_factor:=2.0"],
    )  # fmt: skip
    if servers:
        bringup.start_servers([NS])
    return bringup


def test_recording_of_a_goal_on_the_sim(
    ros_env: dict[str, str], ros_context: object, tmp_path: Path
) -> None:
    """One goal on the sim: channels, schemas, counts against what a subscriber saw, Ctrl-C."""
    out = tmp_path / "run"
    node = Node("recording_test", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    executor.add_node(node)
    seen: dict[str, list] = {"odom": [], "feedback": []}
    node.create_subscription(
        Odometry, f"{NS}/odometry/filtered", lambda m: seen["odom"].append(bag.stamp(m)), 100
    )
    client = ActionClient(node, NavigateToGoal, f"{NS}/navigate_to_goal")
    bringup = _sim_and_recorder(out, ros_env, servers=True)
    try:
        assert spin_until(executor, lambda: not recorder.recorder_missing(node, ROBOT_TOPICS), 90)
        assert client.wait_for_server(timeout_sec=30)
        goal = NavigateToGoal.Goal()
        goal.goal_position.x, goal.final_heading = 0.6, 0.0
        first = len(seen["odom"])  # from here on the recorder has been subscribed a while
        send = client.send_goal_async(goal, feedback_callback=seen["feedback"].append)
        assert spin_until(executor, send.done, 30) and send.result().accepted
        result = send.result().get_result_async()
        assert spin_until(executor, result.done, 90), "goal did not finish"
        assert result.result().status == GoalStatus.STATUS_SUCCEEDED
        spin_until(executor, lambda: False, 1.0)  # the last messages reach both subscribers
        rc = processes.stop(bringup.procs["recorder"], 10.0)  # SIGINT first
    finally:
        bringup.stop()
        executor.shutdown()
        node.destroy_node()
    assert rc == [0], (out / "recorder.log").read_text()
    path = out / "run.mcap"
    info = bag.info(path)
    assert info.finished
    assert set(ROBOT_TOPICS) | {"/clock"} <= set(info.types), info.types
    assert all(info.schema_encodings[t] == "ros2msg" for t in info.types)
    assert all(info.message_encodings[t] == "cdr" for t in info.types)
    assert info.types[f"{NS}/navigate_to_goal/_action/feedback"] == (
        "group_gp2_interfaces/action/NavigateToGoal_FeedbackMessage"
    )
    assert info.types[f"{NS}/odometry/filtered"] == "nav_msgs/msg/Odometry"
    # The summary section (the seeking reader) agrees with a read of every record.
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    counts = {
        summary.channels[c].topic: n for c, n in summary.statistics.channel_message_counts.items()
    }
    assert counts == info.counts and summary.chunk_indexes
    # Counts against the run: every feedback and odometry message the test saw is in the bag.
    feedback = bag.messages(path, [f"{NS}/navigate_to_goal/_action/feedback"])
    assert len(feedback) == len(seen["feedback"]) > 0
    assert [m.msg.feedback.distance_remaining for m in feedback] == [
        f.feedback.distance_remaining for f in seen["feedback"]
    ]
    recorded_odom = {bag.stamp(m.msg) for m in bag.messages(path, [f"{NS}/odometry/filtered"])}
    during = set(seen["odom"][first:])
    assert len(during) > 20 and during <= recorded_odom, sorted(during - recorded_odom)[:5]
    statuses = bag.messages(path, [f"{NS}/navigate_to_goal/_action/status"])
    assert any(s.status == GoalStatus.STATUS_SUCCEEDED for m in statuses for s in m.msg.status_list)
    # mcap_ros2's own reader decodes the standard types straight from the file.
    cmds = [m.ros_msg for m in read_ros2_messages(str(path), topics=[f"{NS}/cmd_vel"])]
    assert cmds and cmds[-1].twist.linear.x == 0.0 and cmds[-1].twist.angular.z == 0.0
    truth = bag.messages(path, [f"{NS}/ground_truth/odom"])
    assert bag.pose_sample(truth[-1].msg)[1] == pytest.approx(0.6, abs=0.1)  # it drove there
    # `fleet plot run.mcap` draws the recorded robot (no report next to the bag).
    png = plot.plot_target(path)
    assert png == out / "run.png" and png.stat().st_size > 10_000
    # The GP2 demo's record, plot and report come from the same bag (no record.json).
    record = records.record_from_bag(path, NS)
    assert [(w.status, w.end is not None) for w in record.goals] == [("SUCCEEDED", True)]
    assert len(record.feedback) == len(seen["feedback"]) and record.cmd_stamps
    assert record.goals[0].start <= record.goals[0].end <= record.ground_truth[-1][0]
    demo = outputs.write_outputs(record, {"goals": []}, out)
    assert demo.stat().st_size > 10_000 and not (out / "record.json").exists()


def test_kill_9_leaves_a_readable_prefix(ros_env: dict[str, str], tmp_path: Path) -> None:
    """After SIGKILL everything flushed (every ``--flush`` s) is readable; no summary section."""
    out = tmp_path / "run"
    bringup = _sim_and_recorder(out, ros_env, servers=False)
    path = out / "run.mcap"
    try:
        # Running and flushed at least once with /clock in it.
        assert wait_until(
            lambda: bag.info(path).counts.get("/clock", 0) > 0 if path.exists() else False,
            90,
            lambda: time.sleep(0.5),
        )
        time.sleep(3.0)
        proc = bringup.procs["recorder"]
        proc.send_signal(signal.SIGKILL)
        killed = time.time_ns()
        assert proc.wait(10) == -signal.SIGKILL
    finally:
        bringup.stop()
    info = bag.info(path)
    assert not info.finished
    with open(path, "rb") as f, pytest.raises(Exception):  # noqa: B017, PT011 - any mcap error
        reader = make_reader(f)
        if reader.get_summary() is None:
            raise ValueError("no summary")
    assert {"/clock", f"{NS}/odometry/filtered", f"{NS}/tf"} <= set(info.counts), info.counts
    lost = (killed - info.end) * 1e-9
    print(f"kill -9: {sum(info.counts.values())} messages readable, last {lost:.2f} s lost")
    # The recorder flushes every 1 s of wall time; allow the niced process 2 s more under load.
    assert lost <= 3.0, lost
    # The standard streaming reader reads the same prefix record by record up to the cut.
    with open(path, "rb") as f:
        n = 0
        try:
            for _ in NonSeekingReader(f).iter_messages(log_time_order=False):
                n += 1
        except Exception:  # noqa: BLE001 - the truncated tail
            pass
    assert n == sum(info.counts.values())


def test_fleet_run_records_by_default_and_not_with_no_record(
    ros_env: dict[str, str], ros_context: object, tmp_path: Path
) -> None:
    """`fleet run` leaves a finished run.mcap next to the report; `--no-record` leaves none.

    The recorder subscribes ``/fleet/markers`` (so the scene is built and recorded); without
    it nothing does, and the marker publisher builds nothing (it builds only while subscribed).
    """
    mission = Path(__file__).resolve().parents[2] / "missions" / "gp2.yaml"
    probe = Node("markers_probe", context=ros_context)
    markers = "/fleet/markers"
    for extra in ([], ["--no-record"]):
        out = tmp_path / ("norec" if extra else "rec")
        log = tmp_path / f"{out.name}.log"
        args = ["run", str(mission), "--out", str(out), "--no-sim", "--no-servers"]
        args += ["--no-view", "--timeout", "20", *extra]  # > domain check (5 s)
        proc = fleet(args, ros_env, log)
        try:
            pause = lambda: time.sleep(0.2)  # noqa: E731
            assert wait_until(lambda: probe.count_publishers(markers) > 0, 40, pause)
            if extra:
                time.sleep(3.0)  # several discovery rounds of a recorder, if one ran
                assert probe.count_subscribers(markers) == 0, "something subscribes the scene"
            else:
                assert wait_until(lambda: probe.count_subscribers(markers) == 1, 15, pause)
            assert proc.wait(60) == 4, log.read_text()  # the --timeout exit: nothing to run on
        finally:
            processes.stop(proc, 5.0)
        assert (out / "report.json").is_file()
        if extra:
            assert not (out / "run.mcap").exists() and "Bag:" not in log.read_text()
        else:
            assert bag.info(out / "run.mcap").finished, log.read_text()
            assert f"Bag:    {out / 'run.mcap'}" in log.read_text()
            assert markers in bag.info(out / "run.mcap").counts  # the scene was recorded
    probe.destroy_node()
