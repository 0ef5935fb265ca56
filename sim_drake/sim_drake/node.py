"""ROS 2 node ``drake_sim``: the Drake ROSbot fleet behind the real GP2 topics.

Per robot with namespace ``ns`` (from the robots file; "" = root namespace, the GP2 world) the node
subscribes ``ns/cmd_vel`` (geometry_msgs/TwistStamped, reliable depth 10, like
``diff_drive_controller``) and publishes, at ``odom_rate`` (20 Hz) of simulation time:
``ns/odometry/filtered`` (nav_msgs/Odometry, frame ``odom``, child ``base_link``, reliable
depth 10), and, while someone subscribes, ``ns/ground_truth/odom`` (frame ``world``) and TF
odom→base_link on ``ns/tf`` (when tf2_msgs is importable; see the package README). It publishes
``/clock`` at ``clock_rate`` (100 Hz; ``clock_publish_rate`` publishes only every n-th tick, e.g.
20 Hz at the control boundaries) of simulation time and is itself the time source: it does not use
use_sim_time.

Time: the main loop advances the Drake simulator one clock period per tick, paced by the wall clock
to ``real_time_factor`` (≤ 0: as fast as possible). Before each tick it takes the waiting
``cmd_vel`` messages straight from their subscriptions, and every ``SERVICE_PERIOD`` it runs a
``SingleThreadedExecutor`` round for the rest (parameter services; DESIGN §4: the
MultiThreadedExecutor of rclpy 7.1.6 starves timers under fast sim time). With
``lockstep:=true`` the sim waits at every control boundary for the robots' answers
(:mod:`sim_drake.lockstep`). The achieved real-time
factor is logged every ``report_period`` wall seconds and published on ``~/real_time_factor``.

Contact (issue 10): every physics step the robots' body boxes are checked for contact
(``sim_drake.contact_monitor``). Each contact start is logged (warn) and published on
``~/collisions`` (``/drake_sim/collisions``, sim_drake_msgs/Collision, reliable, depth 100), and
every report the minimum clearance since the previous report and overall, with their pairs and the
number of contacts so far, is published on ``~/separation`` (sim_drake_msgs/Separation, reliable,
transient local depth 1: a late subscriber gets the latest). The report line counts the contacts.

Signals: SIGINT (Ctrl-C, also what ``ros2 launch`` sends) and SIGTERM only set a flag that the main
loop polls between steps, and the process exits 0 without a traceback. rclpy's own handler is not
installed: it shuts the context down at an arbitrary point of the loop (a ``wait set`` or publish
on a shut-down context then raises) and re-raises ``KeyboardInterrupt`` wherever the main thread
happens to be. A second Ctrl-C re-installs Python's default handler, so a third one interrupts at
once. Once the node is cleaned up, both signals are ignored: under ``ros2 launch`` a Ctrl-C arrives
twice (from the terminal and forwarded by launch), and one landing in the interpreter's teardown,
where Python has restored the default handlers, would kill the process (exit status -2).
"""

import math
import os
import signal
import sys
import time
from collections.abc import Callable

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from geometry_msgs.msg import TransformStamped, TwistStamped
from nav_msgs.msg import Odometry
from pydrake.systems.analysis import Simulator
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.event_handler import PublisherEventCallbacks
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64

from sim_drake.contact_monitor import Closest, ContactMonitor, ContactStart
from sim_drake.controller import resolve_stamp
from sim_drake.diagram import SimConfig, build_fleet_diagram
from sim_drake.discovery import use_fast_discovery
from sim_drake.lockstep import Hold, Lockstep, LockstepConfig
from sim_drake.robots import RobotsFileError, default_robots, load_robots
from sim_drake.rosbot import DiffDriveParams, ImuParams
from sim_drake_msgs.msg import Collision, Separation

try:  # tf2_msgs has no PyPI wheel; `make setup` builds a vendored copy where it is missing.
    from tf2_msgs.msg import TFMessage
except ImportError:  # pragma: no cover - depends on the machine
    TFMessage = None

NODE_NAME = "drake_sim"
# Wall seconds the paced loop may fall behind before it drops the backlog (no sim-time bursts).
MAX_CATCH_UP = 0.02
# Wall seconds between two re-publications of /clock (and, at the first boundary, odometry) while
# lockstep holds a boundary: a best-effort /clock can be lost, and a late subscriber gets nothing.
REPUBLISH_PERIOD = 0.1
# Wall seconds between two executor rounds of the free-running loop (parameter services etc.).
# Commands are taken straight from their subscriptions at every tick (see _take_commands).
SERVICE_PERIOD = 0.05
# The sim's publishers carry no QoS event handlers (rclpy's default adds an incompatible-QoS
# warning handler to each): with 50 robots those 150 waitables were most of every wait-set
# rebuild. The cmd_vel subscriptions keep theirs: a mismatched teleop must still be reported.
_NO_EVENTS = PublisherEventCallbacks(use_default_callbacks=False)
_POSE_COVARIANCE = np.diag([1e-3, 1e-3, 1e-6, 1e-6, 1e-6, 1e-3]).ravel().tolist()
_TWIST_COVARIANCE = np.diag([1e-4, 1e-6, 1e-6, 1e-6, 1e-6, 1e-4]).ravel().tolist()


def _stamp(nanoseconds: int) -> Time:
    """Integer nanoseconds of simulation time as a ``builtin_interfaces/Time`` stamp."""
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def _fill_odometry(msg: Odometry, stamp: Time, pose: np.ndarray, body: np.ndarray) -> None:
    """Write pose (x, y, yaw) and body-frame twist (v, w) into ``msg``; frame ids are set once."""
    msg.header.stamp = stamp
    msg.pose.pose.position.x = float(pose[0])
    msg.pose.pose.position.y = float(pose[1])
    # Planar rotation about z: quaternion (0, 0, sin(yaw/2), cos(yaw/2)).
    msg.pose.pose.orientation.z = math.sin(0.5 * pose[2])
    msg.pose.pose.orientation.w = math.cos(0.5 * pose[2])
    msg.twist.twist.linear.x = float(body[0])
    msg.twist.twist.angular.z = float(body[1])


def _sim_config(p: dict[str, object]) -> SimConfig:
    """Check the node's parameters and turn them into the simulation configuration.

    Args:
        p: Parameter values by name.

    Returns:
        The configuration.

    Raises:
        ValueError: When a parameter is out of range; the message names it.
    """
    if p["model"] not in ("reduced", "multibody"):
        raise ValueError(f"model must be 'reduced' or 'multibody', not {p['model']!r}")
    for name in (
        "clock_rate",
        "odom_rate",
        "time_step",
        "cmd_vel_timeout",
        "report_period",
        "lockstep_timeout",
        "lockstep_idle_grace",
        "lockstep_start_timeout",
    ):
        if not p[name] > 0.0:
            raise ValueError(f"{name} must be positive, not {p[name]!r}")
    ratio = p["clock_rate"] / p["odom_rate"]
    if abs(ratio - round(ratio)) > 1e-9:
        raise ValueError("clock_rate must be an integer multiple of odom_rate")
    if p["clock_publish_rate"] < 0.0:
        raise ValueError(f"clock_publish_rate must be >= 0, not {p['clock_publish_rate']!r}")
    if p["clock_publish_rate"] > 0.0:
        every = p["clock_rate"] / p["clock_publish_rate"]
        if abs(every - round(every)) > 1e-9 or round(ratio) % round(every):
            raise ValueError(
                "clock_publish_rate must divide clock_rate and be a multiple of odom_rate "
                "(the odometry ticks must be published ticks), not "
                f"{p['clock_publish_rate']!r}"
            )
    if not p["imu_yaw_time_constant"] >= 0.0:
        value = p["imu_yaw_time_constant"]
        raise ValueError(f"imu_yaw_time_constant must be >= 0 (0 = no IMU yaw), not {value!r}")
    if not 0.0 <= p["gyro_weight"] <= 1.0:
        raise ValueError(f"gyro_weight must be in [0, 1], not {p['gyro_weight']!r}")
    return SimConfig(
        time_step=p["time_step"],
        controller=DiffDriveParams(cmd_vel_timeout=p["cmd_vel_timeout"]),
        imu=ImuParams(
            gyro_noise_stddev=p["gyro_noise_stddev"],
            gyro_bias=p["gyro_bias"],
            enabled_noise=p["imu_noise"],
            yaw_time_constant=p["imu_yaw_time_constant"],
            seed=p["seed"],
        ),
        gyro_weight=p["gyro_weight"],
        odom_in_world_frame=p["odom_in_world_frame"],
    )


class DrakeSimNode(Node):
    """Simulates every robot of the robots file in one Drake diagram and bridges it to ROS.

    The constructor forwards ``namespace``, ``context`` and ``parameter_overrides`` to ``Node``, so
    a test can run the sim and its own nodes in one process.
    """

    def __init__(self, **node_kwargs: object) -> None:
        """Declare parameters, load the robots, build the diagram and the ROS interfaces.

        Args:
            **node_kwargs: Forwarded to ``rclpy.node.Node``.

        Raises:
            RobotsFileError: When the robots file is invalid.
            ValueError: When a parameter is out of range.
        """
        super().__init__(NODE_NAME, **node_kwargs)
        p = self._declare_parameters()
        self._robots = load_robots(p["robots_file"]) if p["robots_file"] else default_robots()
        n = len(self._robots.robots)
        config = _sim_config(p)
        self._odom_every = round(p["clock_rate"] / p["odom_rate"])
        publish_rate = p["clock_publish_rate"] or p["clock_rate"]
        self._clock_every = round(p["clock_rate"] / publish_rate)
        self._period_ns = round(1e9 / p["clock_rate"])
        self._rtf_target = p["real_time_factor"]
        self._report_period = p["report_period"]
        starts = np.array([[r.start.x, r.start.y, r.start.yaw] for r in self._robots.robots])
        if p["model"] == "multibody":
            from sim_drake.multibody import build_multibody_fleet  # only this model needs it

            self._diagram = build_multibody_fleet(starts, config)
        else:
            self._diagram = build_fleet_diagram(starts, config)
        self._simulator = Simulator(self._diagram)
        self._sim_context = self._simulator.get_mutable_context()
        self._simulator.Initialize()
        self._contacts: ContactMonitor = self._diagram.GetSubsystemByName("contacts")
        self._command_port = self._diagram.GetInputPort("command")
        self._commands = np.zeros((n, 3))
        self._commands[:, 2] = np.nan  # no command received yet
        self._commands_dirty = True
        self._cmd_vel_timeout = p["cmd_vel_timeout"]
        self._stale_on_arrival = 0  # commands already older than cmd_vel_timeout when received
        self._tick = 0
        self._lockstep: Lockstep | None = None
        if p["lockstep"]:
            self._lockstep = Lockstep(
                n,
                LockstepConfig(
                    period_ns=self._period_ns * self._odom_every,
                    command_timeout_ns=round(p["cmd_vel_timeout"] * 1e9),
                    timeout=p["lockstep_timeout"],
                    idle_grace=p["lockstep_idle_grace"],
                    start_timeout=p["lockstep_start_timeout"],
                ),
            )
        self._publish_tf = p["publish_tf"] and TFMessage is not None
        if p["publish_tf"] and TFMessage is None:
            self.get_logger().warn(
                "tf2_msgs is not importable: TF odom->base_link is NOT published "
                "(run `make setup`, which builds the vendored tf2_msgs, "
                "or install ros-jazzy-tf2-msgs)"
            )
        self._make_interfaces()
        self._last_report = (time.monotonic(), 0)
        names = ", ".join(f"{r.name}@{r.namespace or '/'}" for r in self._robots.robots)
        self.get_logger().info(
            f"Drake sim ready ({p['model']} model): {n} robot(s) [{names}], "
            f"dt={config.time_step * 1e3:.1f} ms, ticks {p['clock_rate']:g} Hz, "
            f"/clock {p['clock_rate'] / self._clock_every:g} Hz, "
            f"odometry {p['odom_rate']:g} Hz, real_time_factor={self._rtf_target:g}, "
            f"pacing={'lockstep' if self._lockstep else 'free-running'}, "
            f"imu_noise={p['imu_noise']} seed={p['seed']}, tf={'on' if self._publish_tf else 'off'}"
        )

    @staticmethod
    def _parameter_defaults() -> dict[str, object]:
        """Every parameter's default, by name.

        Returns:
            The defaults (floats where the parameter is a number, so ``5`` is accepted too).
        """
        return {
            "robots_file": "",
            "model": "reduced",
            "real_time_factor": 1.0,
            "seed": 0,
            "imu_noise": True,
            "gyro_noise_stddev": ImuParams.gyro_noise_stddev,
            "gyro_bias": ImuParams.gyro_bias,
            "gyro_weight": 1.0,
            "imu_yaw_time_constant": ImuParams.yaw_time_constant,
            "cmd_vel_timeout": DiffDriveParams.cmd_vel_timeout,
            "time_step": SimConfig.time_step,
            "clock_rate": 100.0,
            "clock_publish_rate": 0.0,
            "odom_rate": 20.0,
            "odom_in_world_frame": True,
            "publish_tf": True,
            "report_period": 5.0,
            "lockstep": False,
            "lockstep_timeout": LockstepConfig.timeout,
            "lockstep_idle_grace": LockstepConfig.idle_grace,
            "lockstep_start_timeout": LockstepConfig.start_timeout,
        }

    def _declare_parameters(self) -> dict[str, object]:
        """Declare every parameter with its default; their values by name."""
        defaults = self._parameter_defaults()
        values = {}
        for name, default in defaults.items():
            if isinstance(default, float):
                # Accept `-p real_time_factor:=5` (an integer) as well as 5.0.
                descriptor = ParameterDescriptor(dynamic_typing=True)
                value = self.declare_parameter(name, default, descriptor).value
                try:
                    values[name] = float(value)
                except (TypeError, ValueError):
                    raise ValueError(f"parameter {name} must be a number, not {value!r}") from None
            else:
                values[name] = self.declare_parameter(name, default).value
        return values

    def _make_interfaces(self) -> None:
        """Create the /clock, per-robot and report publishers and the cmd_vel subscriptions."""
        # Depth 100: a recorder that falls behind a lockstep sim running at 10x still gets every
        # sample (a reliable keep-last writer drops what its depth cannot hold).
        reliable = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        # Only a robot's newest command matters (diff_drive_controller keeps just the latest).
        # A deeper queue made a backlogged sim, which takes one callback per step, apply commands
        # from its queue that were already older than cmd_vel_timeout: robots stood still.
        # Lockstep takes commands only at boundaries, and the first one stamped at or after the
        # boundary is the answer (sim_drake.lockstep): a later same-stamp zero must not hide it.
        latest = QoSProfile(
            depth=10 if self._lockstep else 1, reliability=ReliabilityPolicy.RELIABLE
        )
        # Reliable keep-last-1 is compatible with both best-effort (rclpy/rclcpp TimeSource) and
        # reliable subscribers.
        self._clock_pub = self.create_publisher(
            Clock, "/clock", QoSProfile(depth=1), event_callbacks=_NO_EVENTS
        )
        self._rtf_pub = self.create_publisher(
            Float64, "~/real_time_factor", 10, event_callbacks=_NO_EVENTS
        )
        self._collision_pub = self.create_publisher(
            Collision,
            "~/collisions",
            QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE),
            event_callbacks=_NO_EVENTS,
        )
        self._separation_pub = self.create_publisher(
            Separation,
            "~/separation",
            QoSProfile(
                depth=1,
                reliability=ReliabilityPolicy.RELIABLE,
                durability=DurabilityPolicy.TRANSIENT_LOCAL,
            ),
            event_callbacks=_NO_EVENTS,
        )
        self._odom_pubs = []
        self._cmd_subs: list[tuple[object, Callable[[TwistStamped], None]]] = []
        self._truth_pubs = []
        self._tf_pubs = []
        self._odom_msgs: list[Odometry] = []
        self._truth_msgs: list[Odometry] = []
        self._tf_msgs: list[TransformStamped] = []
        for index, robot in enumerate(self._robots.robots):
            ns = robot.namespace
            callback = self._cmd_vel_callback(index)
            sub = self.create_subscription(TwistStamped, f"{ns}/cmd_vel", callback, latest)
            self._cmd_subs.append((sub, callback))
            self._odom_pubs.append(
                self.create_publisher(
                    Odometry, f"{ns}/odometry/filtered", reliable, event_callbacks=_NO_EVENTS
                )
            )
            self._truth_pubs.append(
                self.create_publisher(
                    Odometry, f"{ns}/ground_truth/odom", reliable, event_callbacks=_NO_EVENTS
                )
            )
            odom = Odometry()
            odom.header.frame_id, odom.child_frame_id = "odom", "base_link"
            odom.pose.covariance = _POSE_COVARIANCE
            odom.twist.covariance = _TWIST_COVARIANCE
            truth = Odometry()
            truth.header.frame_id, truth.child_frame_id = "world", "base_link"
            transform = TransformStamped()
            transform.header.frame_id, transform.child_frame_id = "odom", "base_link"
            self._odom_msgs.append(odom)
            self._truth_msgs.append(truth)
            self._tf_msgs.append(transform)
            if self._publish_tf:
                self._tf_pubs.append(
                    self.create_publisher(
                        TFMessage, f"{ns}/tf", reliable, event_callbacks=_NO_EVENTS
                    )
                )

    def _cmd_vel_callback(self, index: int) -> Callable[[TwistStamped], None]:
        """The cmd_vel callback of the robot at ``index`` in the robots file."""

        def callback(msg: TwistStamped) -> None:
            """Store the robot's latest command; the controller applies it at its next update."""
            stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            now = self._sim_context.get_time()
            stamp = resolve_stamp(stamp, now)
            v, w = msg.twist.linear.x, msg.twist.angular.z
            if self._lockstep is not None:
                header = msg.header.stamp
                stamp_ns = header.sec * 1_000_000_000 + header.nanosec or self.sim_time_ns
                if not self._lockstep.accept(index, stamp_ns, v, w):
                    return
            if now - stamp > self._cmd_vel_timeout:
                self._stale_on_arrival += 1
            self._commands[index] = (v, w, stamp)
            self._commands_dirty = True

        return callback

    @property
    def commands(self) -> np.ndarray:
        """The command each robot's controller applies next: rows of (v, w, stamp in s).

        A copy; the stamp is NaN before the robot's first command.
        """
        return self._commands.copy()

    @property
    def sim_time_ns(self) -> int:
        """Current simulation time in ns."""
        return self._tick * self._period_ns

    def step(self) -> None:
        """Advance the simulation by one clock period and publish what is due."""
        if self._commands_dirty:
            self._command_port.FixValue(self._sim_context, self._commands.ravel())
            self._commands_dirty = False
        self._tick += 1
        now_ns = self.sim_time_ns
        self._simulator.AdvanceTo(now_ns * 1e-9)
        stamp = _stamp(now_ns)
        # Odometry before /clock: a control tick that the clock of this boundary triggers must
        # find the boundary's odometry already delivered.
        if self._tick % self._odom_every == 0:
            self._publish_robots(stamp)
        if self._tick % self._clock_every == 0:
            self._clock_pub.publish(Clock(clock=stamp))
        for start in self._contacts.drain():
            self._publish_collision(start)

    def _name(self, index: int) -> str:
        """The robot name at ``index`` in the robots file ("" for -1, no robot)."""
        return self._robots.robots[index].name if index >= 0 else ""

    def _publish_collision(self, start: ContactStart) -> None:
        """Log (warn) and publish one contact start."""
        msg = Collision(
            stamp=_stamp(round(start.time * 1e9)),
            robot_a=self._name(start.first),
            robot_b=self._name(start.second),
            penetration=start.penetration,
        )
        msg.position.x, msg.position.y = start.x, start.y
        self._collision_pub.publish(msg)
        self.get_logger().warn(
            f"collision: {msg.robot_a} and {msg.robot_b} at ({start.x:.3f}, {start.y:.3f}), "
            f"sim time {start.time:.3f} s, penetration {start.penetration * 1e3:.1f} mm"
        )

    def publish_separation(self) -> Closest:
        """Publish the minimum clearance since the previous call and overall on ``~/separation``.

        Returns:
            The window's minimum (what was published as ``min_clearance``).
        """
        window, overall = self._contacts.take_window(), self._contacts.overall
        self._separation_pub.publish(
            Separation(
                stamp=_stamp(self.sim_time_ns),
                min_clearance=window.clearance,
                robot_a=self._name(window.first),
                robot_b=self._name(window.second),
                overall_min_clearance=overall.clearance,
                overall_robot_a=self._name(overall.first),
                overall_robot_b=self._name(overall.second),
                collisions=self._contacts.count,
            )
        )
        return window

    def _publish_robots(self, stamp: Time) -> None:
        """Publish odometry of every robot, and its ground truth and TF where someone listens.

        ``odometry/filtered`` is always published; ground truth and TF are skipped for robots
        whose topic has no subscriber (with 20 robots this halves the node's publishing cost).

        Args:
            stamp: Simulation time of the messages.
        """
        n = len(self._odom_msgs)
        truth_pose = self._diagram.GetOutputPort("ground_truth_pose").Eval(self._sim_context)
        truth_vel = self._diagram.GetOutputPort("ground_truth_velocity").Eval(self._sim_context)
        estimate = self._diagram.GetOutputPort("odometry").Eval(self._sim_context).reshape(n, 5)
        truth_pose, truth_vel = truth_pose.reshape(n, 3), truth_vel.reshape(n, 2)
        for i in range(n):
            odom = self._odom_msgs[i]
            _fill_odometry(odom, stamp, estimate[i, 0:3], estimate[i, 3:5])
            self._odom_pubs[i].publish(odom)
            if self._truth_pubs[i].get_subscription_count() > 0:
                truth = self._truth_msgs[i]
                _fill_odometry(truth, stamp, truth_pose[i], truth_vel[i])
                self._truth_pubs[i].publish(truth)
            if self._publish_tf and self._tf_pubs[i].get_subscription_count() > 0:
                transform = self._tf_msgs[i]
                transform.header.stamp = stamp
                transform.transform.translation.x = odom.pose.pose.position.x
                transform.transform.translation.y = odom.pose.pose.position.y
                transform.transform.rotation = odom.pose.pose.orientation
                self._tf_pubs[i].publish(TFMessage(transforms=[transform]))

    def _report(self, wall_now: float) -> None:
        """Log and publish the real-time factor achieved since the last report (monotonic s)."""
        wall_then, ns_then = self._last_report
        achieved = (self.sim_time_ns - ns_then) * 1e-9 / max(wall_now - wall_then, 1e-9)
        self._last_report = (wall_now, self.sim_time_ns)
        self._rtf_pub.publish(Float64(data=achieved))
        window = self.publish_separation()
        target = f"{self._rtf_target:g}" if self._rtf_target > 0 else "max"
        closest = (
            f", min clearance {window.clearance:.3f} m ({self._name(window.first)}, "
            f"{self._name(window.second)})"
            if window.first >= 0
            else ""
        )
        self.get_logger().info(
            f"sim time {self.sim_time_ns * 1e-9:.2f} s, achieved real-time factor "
            f"{achieved:.2f} (target {target}), {self._contacts.count} collision(s){closest}"
            + (f", lockstep misses {self.lockstep_misses}" if self._lockstep is not None else "")
        )
        if self._stale_on_arrival:
            self.get_logger().warn(
                f"{self._stale_on_arrival} cmd_vel message(s) arrived older than "
                f"cmd_vel_timeout={self._cmd_vel_timeout:g} s and were ignored (is the "
                "publisher's clock behind /clock?)"
            )
            self._stale_on_arrival = 0

    def spin(
        self, executor: SingleThreadedExecutor, should_stop: Callable[[], bool] = lambda: False
    ) -> None:
        """Run the simulation loop until the context shuts down or ``should_stop()``.

        Free-running (the default): the loop is paced by the wall clock to ``real_time_factor``;
        commands are taken at every tick. When the loop falls behind the
        wall schedule by more than ``MAX_CATCH_UP`` it drops the backlog instead of bursting:
        like Gazebo, it then runs slower than the target (the achieved factor shows it), because a
        burst of sim time would make slower consumers see stale odometry.

        Lockstep (``lockstep:=true``): the same pacing is an upper bound (``real_time_factor`` ≤ 0:
        none), and at every control boundary the loop waits for the robots that hold it
        (:meth:`_hold_boundary`).

        Args:
            executor: The single-threaded executor this node was added to.
            should_stop: Polled every tick (at least every clock period of wall time); True ends
                the loop (a signal was received).
        """
        wall_period = 1e-9 * self._period_ns / self._rtf_target if self._rtf_target > 0 else 0.0
        deadline = time.monotonic()
        next_report = deadline + self._report_period
        next_service = deadline
        while self.context.ok() and not should_stop():
            now = time.monotonic()
            if now >= deadline:
                try:
                    self._take_commands()
                    self.step()
                    if self._lockstep is not None and self._tick % self._odom_every == 0:
                        self._hold_boundary(executor, should_stop)
                except Exception:
                    # A signal (SIGINT/SIGTERM) shuts the context down between the check above and
                    # the publish calls; that is a normal end, anything else is not.
                    if self.context.ok():
                        raise
                    break
                deadline += wall_period
                if now - deadline > MAX_CATCH_UP:
                    deadline = now
            if now >= next_service:  # also when there is no idle time (real_time_factor <= 0)
                executor.spin_once(timeout_sec=0.0)
                next_service = now + SERVICE_PERIOD
            elif now < deadline:
                time.sleep(min(deadline, next_service) - now)
            if now >= next_report:
                self._report(now)
                next_report = now + self._report_period

    def _take_commands(self) -> None:
        """Take every waiting ``cmd_vel`` straight from its subscription, without the executor.

        An executor round rebuilds the wait set of all the node's entities (50 robots: 50
        subscriptions and their event handlers, the services): once per arriving command, that
        was most of the sim's time. Taking from the subscription handle is what rclpy's executor
        itself does to take a message; the callback then runs as the executor would run it.
        """
        for sub, callback in self._cmd_subs:
            with sub.handle:
                while (taken := sub.handle.take_message(sub.msg_type, sub.raw)) is not None:
                    callback(taken[0])

    def _hold_boundary(
        self, executor: SingleThreadedExecutor, should_stop: Callable[[], bool]
    ) -> None:
        """Lockstep: wait at the boundary just published until every robot holding it answered.

        The rules (who holds, for how long, what counts as a miss) are
        :class:`sim_drake.lockstep.Lockstep`'s. While waiting, ``/clock`` is published again
        every ``REPUBLISH_PERIOD``, and at the first boundary the odometry too (servers that come
        up later must see both before they can answer).

        Args:
            executor: The executor that takes the commands.
            should_stop: True ends the wait (a signal was received).
        """
        lockstep = self._lockstep
        boundary = self.sim_time_ns
        self._take_commands()
        held = lockstep.holders(boundary)
        arrived = last_publish = time.monotonic()
        first_answer: float | None = None
        pending = lockstep.pending(boundary, held)
        if not lockstep.started:
            self.get_logger().info(
                f"lockstep: holding sim time {boundary * 1e-9:.2f} s until the robots' servers "
                "answer (the first cmd_vel; the others then get "
                f"lockstep_start_timeout={lockstep.config.start_timeout:g} s)"
            )
        while pending and self.context.ok() and not should_stop():
            now = time.monotonic()
            if first_answer is None and len(pending) < len(held):
                first_answer = now
            deadlines = [lockstep.deadline(held[i], arrived, first_answer) for i in pending]
            if now >= max(deadlines):
                missed = lockstep.give_up(pending, held)
                if missed:
                    names = ", ".join(self._name(i) for i in pending if held[i] is Hold.COMMANDING)
                    self.get_logger().warn(
                        f"lockstep: no cmd_vel for sim time {boundary * 1e-9:.2f} s from {names} "
                        f"within lockstep_timeout={lockstep.config.timeout:g} s; going on "
                        f"({int(lockstep.misses.sum())} miss(es) so far)",
                        throttle_duration_sec=5.0,
                    )
                break
            if now - last_publish >= REPUBLISH_PERIOD:
                stamp = _stamp(boundary)
                if not lockstep.started:
                    self._publish_robots(stamp)
                self._clock_pub.publish(Clock(clock=stamp))
                last_publish = now
            # Robots past their deadline are not waited for, but may still answer.
            wait = min([REPUBLISH_PERIOD] + [d - now for d in deadlines if d > now])
            executor.spin_once(timeout_sec=wait)  # wakes when a command (or a request) arrives
            self._take_commands()
            pending = lockstep.pending(boundary, held)
        lockstep.started = True

    @property
    def lockstep_misses(self) -> int:
        """Boundaries a commanding robot did not answer in time (lockstep; 0 when free-running)."""
        return int(self._lockstep.misses.sum()) if self._lockstep is not None else 0


class _StopRequest:
    """Set by SIGINT / SIGTERM; polled by the main loop (see the module docstring)."""

    def __init__(self) -> None:
        """Install the handlers for SIGINT and SIGTERM."""
        self.requested = False
        signal.signal(signal.SIGINT, self._handle)
        signal.signal(signal.SIGTERM, self._handle)

    def _handle(self, signum: int, frame: object) -> None:
        """Record the request; a second Ctrl-C re-installs the default handler."""
        if self.requested and signum == signal.SIGINT:
            signal.signal(signal.SIGINT, signal.default_int_handler)
        self.requested = True

    @staticmethod
    def ignore_further() -> None:
        """Ignore SIGINT and SIGTERM from now on (the process is exiting)."""
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def main(args: list[str] | None = None) -> int:
    """Run the ``drake_sim`` node until SIGINT / SIGTERM or shutdown.

    Args:
        args: Command-line arguments (``--ros-args ...``); defaults to ``sys.argv``.

    Returns:
        The process exit status: 0 after a signal or shutdown, 1 on an invalid robots file or
        parameter.
    """
    use_fast_discovery(os.environ)  # `ros2 run sim_drake drake_sim` from a plain shell too
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = _StopRequest()
    try:
        node = DrakeSimNode()
    except (RobotsFileError, ValueError) as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(f"cannot start the simulation: {exc}")
        rclpy.try_shutdown()
        return 1
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        node.spin(executor, should_stop=lambda: stop.requested)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass  # a second Ctrl-C, or a shutdown from elsewhere: still a normal end
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        stop.ignore_further()  # see the module docstring: the exit must not be killed
    return 0


if __name__ == "__main__":
    sys.exit(main())
