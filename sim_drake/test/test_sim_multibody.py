"""The evaluated MultibodyPlant contact model: same ports as the reduced one, measured bias.

These checks pin the numbers the package README reports for the contact model (and why it is not
the default): with the wheel radius 0.0425 m (DESIGN §3) the robot rolls 0.0425 / (0.0425 × 0.95)
= 1.053 times faster than the controller's calibrated kinematics assume, so "0.5 m/s for 4 s"
travels about 2.105 m, just outside 2.0 m ± 5 %.
"""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from sim_drake.diagram import SimConfig, command_vector
from sim_drake.multibody import build_multibody_fleet
from sim_drake.rosbot import ImuParams


def run(v: float, w: float, seconds: float) -> tuple[np.ndarray, np.ndarray, float]:
    """Drive robot 0 of a two-robot multibody fleet, robot 1 idle, then stop for 1 s.

    Args:
        v: Linear command in m/s.
        w: Angular command in rad/s.
        seconds: How long to command.

    Returns:
        Final ground-truth poses (2, 3), odometry of robot 0, and its mean yaw rate after 1 s.
    """
    starts = np.array([[0.0, 0.0, 0.0], [0.0, 1.0, 0.5]])
    diagram = build_multibody_fleet(starts, SimConfig(imu=ImuParams(enabled_noise=False)))
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    rates = []
    for k in range(round((seconds + 1.0) / 0.01)):
        t = k * 0.01
        cmd = (v, w) if t < seconds else (0.0, 0.0)
        diagram.GetInputPort("command").FixValue(
            context, command_vector(np.array([cmd[0], 0.0]), np.array([cmd[1], 0.0]), np.full(2, t))
        )
        simulator.AdvanceTo(t + 0.01)
        if 1.0 <= t < seconds:
            rates.append(diagram.GetOutputPort("ground_truth_velocity").Eval(context)[1])
    poses = diagram.GetOutputPort("ground_truth_pose").Eval(context).reshape(2, 3)
    odometry = diagram.GetOutputPort("odometry").Eval(context)[:5]
    return poses, odometry, float(np.mean(rates)) if rates else 0.0


def test_contact_model_straight_line_rolls_on_the_true_radius() -> None:
    """2 s at 0.5 m/s: ~5.3 % farther than commanded; the idle robot does not move."""
    poses, odometry, _ = run(0.5, 0.0, 2.0)
    commanded = 0.5 * 2.0  # the 0.25 m lost to the ramp up comes back in the ramp down
    assert poses[0, 0] / commanded == pytest.approx(0.0425 / (0.0425 * 0.95), abs=0.01)
    assert abs(poses[0, 1]) < 1e-3
    assert odometry[0] == pytest.approx(commanded, rel=0.01)  # encoders + calibrated radius
    assert math.hypot(poses[1, 0], poses[1, 1] - 1.0) < 1e-3


def test_contact_model_spins_near_the_commanded_rate() -> None:
    """1 rad/s: the skid-steer yaw rate lands within 5 % (measured 1.028 with μ = 1, 'lagged')."""
    poses, _, rate = run(0.0, 1.0, 2.5)
    assert rate == pytest.approx(1.0, rel=0.05)
    assert math.hypot(poses[0, 0], poses[0, 1]) < 0.05


def test_contact_model_robots_driven_into_each_other_do_not_pass_through() -> None:
    """Driven head-on 0.1 m off-centre for 4 s: their body boxes meet and never overlap deeply.

    With the offset the wheels (y in 0.078-0.114 m either side) miss each other; without the body
    boxes' collision geometry these two robots drove through each other (measured: 2.9 m apart,
    sides swapped).
    """
    starts = np.array([[0.0, 0.0, 0.0], [1.0, 0.1, math.pi]])
    diagram = build_multibody_fleet(starts, SimConfig(imu=ImuParams(enabled_noise=False)))
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    monitor = diagram.GetSubsystemByName("contacts")
    for k in range(400):
        t = k * 0.01
        diagram.GetInputPort("command").FixValue(
            context, command_vector(np.full(2, 0.5), np.zeros(2), np.full(2, t))
        )
        simulator.AdvanceTo(t + 0.01)
    poses = diagram.GetOutputPort("ground_truth_pose").Eval(context).reshape(2, 3)
    assert monitor.count >= 1  # they touched
    assert monitor.overall.clearance > -0.02  # every step: less than 2 cm of overlap
    assert poses[0, 0] < 1.0 and poses[1, 0] > 0.0  # neither got through to the other side
