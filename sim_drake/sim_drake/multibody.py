"""The ROSbot as a Drake MultibodyPlant with four wheels and ground contact (the evaluated model).

Each robot is one model instance: a free box body (DESIGN §3 mass and inertia; its 0.197 x 0.150 x
0.080 m box is collision geometry, so robots driven into each other touch and Drake's contact stops
them — the box floats 2.5 mm above the ground and never touches it)
and four wheel bodies on revolute joints (radius 0.0425 m, width 0.036 m, 0.074 kg; track 0.192 m,
wheelbase 0.106 m) whose cylinders touch a ground half-space with Coulomb friction. Each wheel joint
has an actuator with the 1.5 N·m effort limit and an implicit PD velocity servo (p = 0) tracking the
controller's wheel speed for its side (Drake does not enforce the 24 rad/s joint velocity limit; the
controller only asks for more above 0.97 m/s). The same ``DiffDriveController`` and
``OdometryEstimator`` as the reduced model close the loop, and the diagram exports the same ports as
:func:`sim_drake.diagram.build_fleet_diagram`, so the node can run either model
(``model:=multibody``) and ``benchmarks/bench_sim.py`` measures both on the same checks. The package
README records the measurements and why the reduced model is the default.
"""

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Box, Cylinder, HalfSpace, ProximityProperties
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.plant import (
    AddMultibodyPlant,
    CoulombFriction,
    MultibodyPlant,
    MultibodyPlantConfig,
)
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    ModelInstanceIndex,
    PdControllerGains,
    RevoluteJoint,
    RigidBody,
    RotationalInertia,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import BasicVector, Context, Diagram, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, MatrixGain

from sim_drake.controller import DiffDriveController
from sim_drake.diagram import SimConfig, finish_fleet_diagram
from sim_drake.rosbot import RosbotGeometry

# Wheel order inside a robot (= actuator order): front-left, rear-left, front-right, rear-right.
_WHEELS = (("fl", 1, 1), ("rl", -1, 1), ("fr", 1, -1), ("rr", -1, -1))


@dataclass(frozen=True)
class ContactParams:
    """Contact and servo settings of the multibody model.

    Attributes:
        friction: Coulomb friction coefficient (static = dynamic) of wheel on ground.
        servo_damping: Velocity gain of each wheel actuator's PD servo in N·m·s/rad.
        contact_approximation: Drake discrete contact approximation ("lagged", "sap", ...).
    """

    friction: float = 1.0
    servo_damping: float = 1.0
    contact_approximation: str = "lagged"


def _friction(mu: float) -> ProximityProperties:
    """Proximity properties with Coulomb friction ``mu``.

    Args:
        mu: Static and dynamic friction coefficient.

    Returns:
        The properties.
    """
    props = ProximityProperties()
    props.AddProperty("material", "coulomb_friction", CoulombFriction(mu, mu))
    return props


def _add_robot(
    plant: MultibodyPlant,
    index: int,
    start: np.ndarray,
    geometry: RosbotGeometry,
    contact: ContactParams,
) -> tuple[ModelInstanceIndex, RigidBody, list[RevoluteJoint]]:
    """Add one ROSbot model instance, resting on the ground at ``start``.

    Args:
        plant: The plant (not finalized).
        index: Robot index, used in the instance name.
        start: (x, y, yaw) start pose.
        geometry: Robot geometry, masses and joint limits.
        contact: Contact and servo settings.

    Returns:
        The model instance, its base body and its wheel joints in ``_WHEELS`` order.
    """
    instance = plant.AddModelInstance(f"rosbot_{index}")
    inertia = RotationalInertia(*geometry.body_inertia)
    body = plant.AddRigidBody(
        "base_link",
        instance,
        SpatialInertia.MakeFromCentralInertia(geometry.body_mass, np.zeros(3), inertia),
    )
    plant.RegisterCollisionGeometry(
        body, RigidTransform(), Box(*geometry.body_size), "body", _friction(contact.friction)
    )
    r, width, axis = geometry.wheel_radius, geometry.wheel_width, np.array([0.0, 1.0, 0.0])
    wheel_inertia = SpatialInertia(
        geometry.wheel_mass, np.zeros(3), UnitInertia.SolidCylinder(r, width, axis)
    )
    # Drake cylinders lie along z; the wheel axle is y.
    axle = RigidTransform(RotationMatrix.MakeXRotation(np.pi / 2))
    joints = []
    for name, sx, sy in _WHEELS:
        wheel = plant.AddRigidBody(f"wheel_{name}", instance, wheel_inertia)
        mount = plant.AddFrame(
            FixedOffsetFrame(
                f"wheel_{name}_mount",
                body.body_frame(),
                RigidTransform([sx * geometry.wheelbase / 2, sy * geometry.track / 2, 0.0]),
            )
        )
        joint = plant.AddJoint(
            RevoluteJoint(f"wheel_{name}_joint", mount, wheel.body_frame(), axis)
        )
        plant.RegisterCollisionGeometry(
            wheel, axle, Cylinder(r, width), f"wheel_{name}", _friction(contact.friction)
        )
        actuator = plant.AddJointActuator(f"wheel_{name}_motor", joint, geometry.wheel_max_torque)
        actuator.set_controller_gains(PdControllerGains(p=0.0, d=contact.servo_damping))
        joints.append(joint)
    pose = RigidTransform(RollPitchYaw(0.0, 0.0, start[2]), [start[0], start[1], r])
    plant.SetDefaultFloatingBaseBodyPose(body, pose)
    return instance, body, joints


class MultibodyTruth(LeafSystem):
    """Reads the plant's state into the fleet's planar ground-truth and encoder outputs.

    Ports:
        plant_state (input): the plant's full state [q; v].
        body_poses, body_spatial_velocities (abstract inputs): from the plant.
        pose (output, 3N), velocity (output, 2N), wheel_speeds (output, 2N).
    """

    def __init__(
        self, plant: MultibodyPlant, bodies: list[RigidBody], wheels: list[list[RevoluteJoint]]
    ) -> None:
        """Declare the ports and remember where each robot's values are.

        Args:
            plant: The finalized plant.
            bodies: Base body of each robot.
            wheels: Wheel joints of each robot in ``_WHEELS`` order.
        """
        super().__init__()
        self._n = len(bodies)
        self._body_indices = [int(b.index()) for b in bodies]
        offset = plant.num_positions()
        self._wheel_rows = np.array([[offset + j.velocity_start() for j in js] for js in wheels])
        self._state = self.DeclareVectorInputPort("plant_state", plant.num_multibody_states())
        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate()
        )
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", plant.get_body_spatial_velocities_output_port().Allocate()
        )
        self.DeclareVectorOutputPort("pose", 3 * self._n, self._calc_pose)
        self.DeclareVectorOutputPort("velocity", 2 * self._n, self._calc_velocity)
        self.DeclareVectorOutputPort("wheel_speeds", 2 * self._n, self._calc_wheels)

    def _calc_pose(self, context: Context, output: BasicVector) -> None:
        """Planar (x, y, yaw) of every base body.

        Args:
            context: The system's context.
            output: The output vector to fill.
        """
        poses = self._poses.Eval(context)
        values = []
        for i in self._body_indices:
            x, y, _ = poses[i].translation()
            values += [x, y, RollPitchYaw(poses[i].rotation()).yaw_angle()]
        output.SetFromVector(values)

    def _calc_velocity(self, context: Context, output: BasicVector) -> None:
        """Forward speed (in the body frame) and yaw rate of every base body.

        Args:
            context: The system's context.
            output: The output vector to fill.
        """
        poses, velocities = self._poses.Eval(context), self._velocities.Eval(context)
        values = []
        for i in self._body_indices:
            forward = poses[i].rotation().col(0)
            values += [forward @ velocities[i].translational(), velocities[i].rotational()[2]]
        output.SetFromVector(values)

    def _calc_wheels(self, context: Context, output: BasicVector) -> None:
        """Mean left and mean right wheel speed of every robot (what its encoders report).

        Args:
            context: The system's context.
            output: The output vector to fill.
        """
        rates = self._state.Eval(context)[self._wheel_rows]  # (N, 4): fl, rl, fr, rr
        output.SetFromVector(np.stack([rates[:, :2].mean(1), rates[:, 2:].mean(1)], 1).ravel())


def _setpoint_gain(index: int, num_robots: int) -> np.ndarray:
    """Matrix from the controller's 2N wheel speeds to one robot's desired state [q_d; v_d].

    Args:
        index: The robot.
        num_robots: Number of robots N.

    Returns:
        An (8, 2N) matrix: q_d = 0 (p gain is 0), v_d = (ωL, ωL, ωR, ωR).
    """
    gain = np.zeros((8, 2 * num_robots))
    gain[4, 2 * index] = gain[5, 2 * index] = 1.0
    gain[6, 2 * index + 1] = gain[7, 2 * index + 1] = 1.0
    return gain


def build_multibody_fleet(
    start_poses: np.ndarray, config: SimConfig, contact: ContactParams | None = None
) -> Diagram:
    """Build the contact-model diagram with the same exported ports as the reduced one.

    Args:
        start_poses: (x, y, yaw) per robot in the world frame, shape (N, 3).
        config: Simulation configuration (its ``time_step`` is the plant's discrete step).
        contact: Contact and servo settings (defaults: friction 1, damping 1, "lagged").

    Returns:
        The diagram.
    """
    contact = contact or ContactParams()
    start_poses = np.asarray(start_poses, dtype=float).reshape(-1, 3)
    n = len(start_poses)
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(
        MultibodyPlantConfig(
            time_step=config.time_step,
            contact_model="point",
            discrete_contact_approximation=contact.contact_approximation,
        ),
        builder,
    )
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), HalfSpace(), "ground", _friction(contact.friction)
    )
    robots = [
        _add_robot(plant, i, start, config.geometry, contact) for i, start in enumerate(start_poses)
    ]
    plant.Finalize()
    controller = builder.AddNamedSystem(
        "diff_drive_controller", DiffDriveController(n, config.controller)
    )
    for i, (instance, _, _) in enumerate(robots):
        gain = builder.AddSystem(MatrixGain(_setpoint_gain(i, n)))
        builder.Connect(controller.GetOutputPort("wheel_speed_command"), gain.get_input_port())
        builder.Connect(gain.get_output_port(), plant.get_desired_state_input_port(instance))
    zeros = builder.AddSystem(ConstantVectorSource(np.zeros(plant.num_actuated_dofs())))
    builder.Connect(zeros.get_output_port(), plant.get_actuation_input_port())
    truth = builder.AddNamedSystem(
        "truth", MultibodyTruth(plant, [b for _, b, _ in robots], [j for _, _, j in robots])
    )
    builder.Connect(plant.get_state_output_port(), truth.GetInputPort("plant_state"))
    builder.Connect(plant.get_body_poses_output_port(), truth.GetInputPort("body_poses"))
    builder.Connect(
        plant.get_body_spatial_velocities_output_port(),
        truth.GetInputPort("body_spatial_velocities"),
    )
    return finish_fleet_diagram(
        builder, controller, truth, start_poses, config, "rosbot_fleet_multibody"
    )
