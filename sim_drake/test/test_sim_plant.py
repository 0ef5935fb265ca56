"""Pure-physics checks of the Drake diagram (controller, reduced plant, odometry) without ROS."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from sim_drake.controller import limit_command, resolve_stamp, wheel_speeds
from sim_drake.diagram import SimConfig, build_fleet_diagram, command_vector
from sim_drake.plant import body_velocity
from sim_drake.rosbot import DiffDriveParams, ImuParams

TICK = 0.01


class Fleet:
    """A simulated fleet driven like the ROS node drives it: one command refresh per 10 ms tick."""

    def __init__(self, starts: list[tuple[float, float, float]], config: SimConfig) -> None:
        """Build the diagram and its simulator.

        Args:
            starts: Start pose (x, y, yaw) per robot.
            config: Simulation configuration.
        """
        self.n = len(starts)
        self.diagram = build_fleet_diagram(np.array(starts), config)
        self.simulator = Simulator(self.diagram)
        self.context = self.simulator.get_mutable_context()
        self.simulator.Initialize()
        self.set_commands(np.zeros(self.n), np.zeros(self.n), np.full(self.n, np.nan))

    def set_commands(self, v: np.ndarray, w: np.ndarray, stamps: np.ndarray) -> None:
        """Set every robot's (v, w, stamp) command.

        Args:
            v: Linear commands in m/s.
            w: Angular commands in rad/s.
            stamps: Command stamps in s (NaN = none).
        """
        port = self.diagram.GetInputPort("command")
        port.FixValue(self.context, command_vector(v, w, stamps))

    @property
    def time(self) -> float:
        """Current simulation time in s."""
        return self.context.get_time()

    def output(self, name: str, width: int) -> np.ndarray:
        """Evaluate an exported output as an (N, width) array.

        Args:
            name: Output port name.
            width: Values per robot.

        Returns:
            The output, one row per robot.
        """
        return self.diagram.GetOutputPort(name).Eval(self.context).reshape(self.n, width)

    def drive(
        self, v: float | np.ndarray, w: float | np.ndarray, duration: float, fresh: bool = True
    ) -> list[tuple[float, np.ndarray]]:
        """Command every robot for a duration, refreshing the stamp each tick when ``fresh``.

        Args:
            v: Linear command (scalar or per robot).
            w: Angular command (scalar or per robot).
            duration: Sim time to run in s.
            fresh: Stamp commands with the current time each tick; otherwise leave them as set.

        Returns:
            (time, ground-truth velocity (N, 2)) after every tick.
        """
        v_arr = np.broadcast_to(np.asarray(v, dtype=float), (self.n,))
        w_arr = np.broadcast_to(np.asarray(w, dtype=float), (self.n,))
        trace = []
        for _ in range(round(duration / TICK)):
            if fresh:
                self.set_commands(v_arr, w_arr, np.full(self.n, self.time))
            self.simulator.AdvanceTo(self.time + TICK)
            trace.append((self.time, self.output("ground_truth_velocity", 2).copy()))
        return trace


def quiet_config(**kwargs: object) -> SimConfig:
    """A configuration with the IMU noise switched off.

    Args:
        **kwargs: Overrides of SimConfig fields.

    Returns:
        The configuration.
    """
    return SimConfig(imu=ImuParams(enabled_noise=False), **kwargs)


def test_straight_half_metre_per_second_for_four_seconds_travels_two_metres() -> None:
    """0.5 m/s for 4 s then stop: 2.0 m ± 5 %, odometry (with noise) within 5 % of the truth."""
    fleet = Fleet([(0.0, 0.0, 0.0)], SimConfig())
    fleet.drive(0.5, 0.0, 4.0)
    fleet.drive(0.0, 0.0, 1.0)
    truth = fleet.output("ground_truth_pose", 3)[0]
    odom = fleet.output("odometry", 5)[0]
    travelled = math.hypot(truth[0], truth[1])
    assert travelled == pytest.approx(2.0, rel=0.05)
    assert abs(truth[1]) < 1e-9
    assert math.hypot(odom[0] - truth[0], odom[1] - truth[1]) < 0.05 * travelled


def test_spin_one_radian_per_second_has_the_commanded_rate_and_no_drift() -> None:
    """1.0 rad/s: yaw rate within 5 % after the 0.25 s ramp, position drift below 0.05 m."""
    fleet = Fleet([(1.0, -2.0, 0.3)], quiet_config())
    trace = fleet.drive(0.0, 1.0, 3.0)
    yaw_before = fleet.output("ground_truth_pose", 3)[0, 2]
    fleet.drive(0.0, 1.0, 1.0)
    pose = fleet.output("ground_truth_pose", 3)[0]
    assert pose[2] - yaw_before == pytest.approx(1.0, rel=0.05)
    assert all(abs(w[0, 1] - 1.0) < 0.05 for t, w in trace if t > 0.4)
    assert math.hypot(pose[0] - 1.0, pose[1] + 2.0) < 0.05


def test_acceleration_limit_takes_half_a_second_to_reach_half_a_metre_per_second() -> None:
    """0 → 0.5 m/s under the 1 m/s² limit takes about 0.5 s, never faster."""
    fleet = Fleet([(0.0, 0.0, 0.0)], quiet_config())
    trace = fleet.drive(0.5, 0.0, 1.5)
    reached = next(t for t, vel in trace if vel[0, 0] >= 0.49)
    assert 0.45 <= reached <= 0.6
    speeds = np.array([vel[0, 0] for _, vel in trace])
    # Over any 0.1 s window the speed rises by at most 1 m/s² × 0.1 s (+ one 4 ms plant step of
    # sampling jitter: the 10 ms samples do not fall on the 4 ms plant grid).
    assert np.all(speeds[10:] - speeds[:-10] <= 1.0 * (0.1 + 0.004))


def test_stale_command_brakes_to_zero_within_half_a_second_of_the_timeout() -> None:
    """A command that is not refreshed is ignored after 0.5 s and the robot stops 0.5 s later."""
    fleet = Fleet([(0.0, 0.0, 0.0)], quiet_config())
    fleet.drive(0.5, 0.0, 2.0)
    last_stamp = fleet.time
    trace = fleet.drive(0.5, 0.0, 1.5, fresh=False)
    speed = {round(t - last_stamp, 2): vel[0, 0] for t, vel in trace}
    assert speed[0.45] == pytest.approx(0.5, abs=1e-3)  # still fresh
    assert speed[0.7] < 0.4  # braking started at the timeout
    assert abs(speed[1.05]) < 5e-3  # stopped within 0.5 s of the timeout (plus servo lag)


def test_command_older_than_timeout_is_ignored() -> None:
    """A command whose stamp is already 1 s old never moves the robot."""
    fleet = Fleet([(0.0, 0.0, 0.0)], quiet_config())
    fleet.drive(0.0, 0.0, 2.0)
    fleet.set_commands(np.array([0.5]), np.array([1.0]), np.array([fleet.time - 1.0]))
    fleet.drive(0.5, 1.0, 1.0, fresh=False)
    assert np.allclose(fleet.output("ground_truth_pose", 3), 0.0)


def test_velocity_limits_are_enforced() -> None:
    """Commands beyond the limits saturate at 3.14 rad/s and at most 1.0 m/s."""
    fleet = Fleet([(0.0, 0.0, 0.0), (0.0, 0.0, 0.0)], quiet_config())
    fleet.drive(np.array([5.0, 0.0]), np.array([0.0, 10.0]), 3.0)
    velocity = fleet.output("ground_truth_velocity", 2)
    assert 0.9 < velocity[0, 0] <= 1.0
    assert velocity[1, 1] == pytest.approx(3.14, rel=0.01)


def test_robots_are_independent() -> None:
    """Driving one robot does not move the others, which stay at their own start poses."""
    starts = [(0.0, 0.0, 0.0), (0.0, 2.0, math.pi / 2), (-1.0, -1.0, 0.0)]
    fleet = Fleet(starts, quiet_config())
    fleet.drive(np.array([0.5, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), 2.0)
    pose = fleet.output("ground_truth_pose", 3)
    assert pose[0, 0] > 0.8 and abs(pose[0, 1]) < 1e-9
    assert math.hypot(pose[1, 0], pose[1, 1] - 2.0) < 1e-9 and pose[1, 2] > math.pi / 2 + 1.0
    assert np.allclose(pose[2], starts[2])


def test_noise_is_reproducible_by_seed_and_can_be_switched_off() -> None:
    """Same seed, same estimate; another seed differs; no noise means odometry equals the truth."""

    def spin_estimate(imu: ImuParams) -> np.ndarray:
        """Spin for 3 s and return the estimate.

        Args:
            imu: The IMU model.

        Returns:
            The estimate (x, y, yaw, v, w) of the robot.
        """
        fleet = Fleet([(0.0, 0.0, 0.0)], SimConfig(imu=imu))
        fleet.drive(0.3, 0.5, 3.0)
        fleet.drive(0.0, 0.0, 1.0)
        return fleet.output("odometry", 5)[0]

    first = spin_estimate(ImuParams(seed=7))
    assert np.array_equal(first, spin_estimate(ImuParams(seed=7)))
    assert not np.array_equal(first, spin_estimate(ImuParams(seed=8)))
    fleet = Fleet([(0.0, 0.0, 0.0)], quiet_config())
    fleet.drive(0.3, 0.5, 3.0)
    fleet.drive(0.0, 0.0, 1.0)
    truth, odom = fleet.output("ground_truth_pose", 3)[0], fleet.output("odometry", 5)[0]
    assert np.allclose(odom[:3], truth, atol=2e-3)


def test_gyro_alone_drifts_at_the_bias_rate() -> None:
    """Without the IMU yaw correction, a robot at rest sees its yaw drift by bias × time."""
    imu = ImuParams(gyro_bias=2e-3, seed=1, yaw_time_constant=0.0)
    fleet = Fleet([(0.0, 0.0, 0.0)], SimConfig(imu=imu))
    fleet.drive(0.0, 0.0, 10.0)
    assert fleet.output("odometry", 5)[0, 2] == pytest.approx(0.02, abs=0.005)
    assert fleet.output("ground_truth_pose", 3)[0, 2] == 0.0


def test_imu_yaw_holds_the_noisy_estimate_to_the_truth() -> None:
    """With the default noisy gyro, the IMU yaw keeps heading and position on the ground truth.

    A minute of driving and turning: gyro integration alone would be ~0.12 rad off by now.
    """
    fleet = Fleet([(1.0, -2.0, 0.5)], SimConfig(imu=ImuParams(seed=3)))
    for v, w in [(0.5, 0.0), (0.3, 0.8), (0.0, -1.0), (0.5, 0.2)] * 3:
        fleet.drive(v, w, 5.0)
    # Compare at rest: while moving, the 4 ms plant and the 10 ms estimator sample apart.
    fleet.drive(0.0, 0.0, 1.0)
    truth, odom = fleet.output("ground_truth_pose", 3)[0], fleet.output("odometry", 5)[0]
    yaw_error = math.atan2(math.sin(odom[2] - truth[2]), math.cos(odom[2] - truth[2]))
    assert abs(yaw_error) < 3e-3
    assert math.hypot(odom[0] - truth[0], odom[1] - truth[1]) < 0.02


def test_imu_yaw_is_expressed_in_each_robots_odom_frame() -> None:
    """An odom frame that starts at (0, 0, 0) sees the IMU yaw relative to the start heading."""
    config = SimConfig(imu=ImuParams(seed=2), odom_in_world_frame=False)
    fleet = Fleet([(3.0, 1.0, 1.2), (0.0, 0.0, -2.5)], config)
    fleet.drive(0.2, 0.6, 4.0)
    fleet.drive(0.0, 0.0, 1.0)
    truth, odom = fleet.output("ground_truth_pose", 3), fleet.output("odometry", 5)
    for robot, start_yaw in enumerate((1.2, -2.5)):
        relative = truth[robot, 2] - start_yaw
        error = math.atan2(math.sin(odom[robot, 2] - relative), math.cos(odom[robot, 2] - relative))
        assert abs(error) < 3e-3


def test_controller_pure_functions() -> None:
    """Zero stamp means now; wheel speeds invert the forward kinematics."""
    params = DiffDriveParams()
    assert resolve_stamp(0.0, 12.5) == 12.5
    assert resolve_stamp(3.0, 12.5) == 3.0
    body = np.array([[0.4, 0.7], [-0.2, -2.0]])
    wheels = wheel_speeds(body, params)
    back = body_velocity(wheels, params.effective_radius, params.effective_separation)
    assert np.allclose(back, body)
    stale = limit_command(
        np.array([[0.5, 0.0]]), np.array([0.0]), np.array([[0.5, 0.0]]), 0.6, params
    )
    assert stale[0, 0] == pytest.approx(0.5 - 1.0 * params.update_period)
