"""vel_7dof: the 7-axis arm simulator, kinematic or dynamic."""

import numpy as np

from pydrake.lcm import DrakeLcm
from pydrake.multibody.plant import ExternallyAppliedSpatialForceMultiplexer
from pydrake.multibody.tree import PdControllerGains
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Demultiplexer
from pydrake.visualization import ApplyVisualizationConfig, VisualizationConfig

from pa10drake.pa10 import (
    ACCELERATION_LIMITS, JOINT_NAMES, NUM_JOINTS, POSITION_LIMITS,
    VELOCITY_LIMITS, MakePa10Model)
from pa10drake.rmrc.joint_integrator import JointIntegrator
from pa10drake.rmrc.velocity_servo import VelocityServo

MODES = ("kinematic", "dynamic")

# Dynamic mode: the servo's PD bandwidth (rad/s; critically damped per
# joint) and the command shaping that keeps the arm inside the limits.
SERVO_BANDWIDTH = 2 * np.pi * 8.0
DYNAMIC_SPEED_MARGIN = 0.9
DYNAMIC_POSITION_MARGIN = np.deg2rad(0.5)
# Meshcat's mouse spring (Drake 1.56 and later): ctrl-drag pulls a body with
# its mass times this stiffness (1/s², Drake's default) times the drag.
MOUSE_SPRING_AVAILABLE = hasattr(VisualizationConfig(),
                                 "mouse_interaction_stiffness")
MOUSE_STIFFNESS = 100.0


class ArmSimulator(Diagram):
    """The arm under joint velocity commands: vel → th, th2.

    .. pydrake_system::

        name: vel_7dof
        input_ports:
        - vel
        - geometry_query (dynamic mode, plant with geometry)
        - applied_spatial_force (dynamic mode)
        output_ports:
        - th
        - th2
        - geometry_pose (dynamic mode, plant with geometry)
        - query_object (dynamic mode with scene_graph)
        - reaction_forces (dynamic mode)

    ``th`` and ``th2`` carry the same joint angles (rad), as in the
    specification (one for the display, one for pa10fk). In dynamic mode
    with a plant registered with a SceneGraph (a Pa10Model's),
    ``geometry_pose`` is the plant's, for that SceneGraph, and
    ``geometry_query`` must get that SceneGraph's query output (the plant's
    contacts). Given that ``scene_graph``, the arm holds it itself (the
    plant's geometry wired inside) and offers its ``query_object`` instead
    of those two ports; with ``meshcat`` too, where Drake has Meshcat's
    mouse spring (1.56 and later), ctrl-drag on the page pulls the plant's
    bodies with the body's mass times ``mouse_stiffness`` (1/s²; 0: off)
    times the drag, added to the pushes on
    ``applied_spatial_force`` (with ``pushes``; without, that input is
    not there). ``applied_spatial_force`` and
    ``reaction_forces`` are the
    plant's own (Drake's ExternallyAppliedSpatialForce list in, the joints'
    reaction SpatialForce list out, indexed by JointIndex): pushes in, the
    wrist force/torque sensor's weld out.

    * ``mode="kinematic"``: exact discrete integration of the commanded
      velocities every ``time_step``, each clipped to the PA10's speed limit
      and the angle clamped to its software limit.
    * ``mode="dynamic"``: a discrete MultibodyPlant of the PA10 (the model's
      masses, gravity, reflected motor inertia, effort limits) servoed as
      the PA10's velocity servo: the command followed to first order with
      the emulated driver's time constant (VelocityServo), inverse dynamics
      of that as feed-forward, Drake's PD-controlled actuators with
      integral action holding the joints to it (docs/model.md). It holds
      still under gravity and takes back a push. The command is shaped
      so the lagging arm stays within the limits: speed at 90% of the limit,
      acceleration-limited, braking before a software limit that is moved
      0.5° inward.

    Both modes start at ``initial_positions`` (default zero). In dynamic
    mode ``plant`` is the MultibodyPlant to step: a Pa10Model's made with
    ``time_step`` and ``servoed=True`` (shared with the rest of the diagram),
    or by default one of its own; this system sets its servo gains and
    default positions.
    """

    def __init__(self, mode="kinematic", initial_positions=None,
                 time_step=1e-3, *, plant=None, scene_graph=None,
                 meshcat=None, mouse_stiffness=MOUSE_STIFFNESS, pushes=True):
        super().__init__()
        if mode not in MODES:
            raise ValueError(f"vel_7dof: mode must be one of {MODES}, got "
                             f"{mode!r}")
        self._mode = mode
        builder = DiagramBuilder()
        if mode == "kinematic":
            integrator = builder.AddSystem(JointIntegrator(
                initial_positions=initial_positions, period=time_step))
            builder.ExportInput(integrator.GetInputPort("vel"), "vel")
            position = integrator.GetOutputPort("position")
            self._plant = None
        else:
            integrator = builder.AddSystem(JointIntegrator(
                initial_positions=initial_positions, period=time_step,
                position_limits=POSITION_LIMITS - DYNAMIC_POSITION_MARGIN,
                velocity_limits=DYNAMIC_SPEED_MARGIN * VELOCITY_LIMITS,
                acceleration_limits=ACCELERATION_LIMITS))
            builder.ExportInput(integrator.GetInputPort("vel"), "vel")
            q0 = integrator.checked_positions(
                np.zeros(NUM_JOINTS) if initial_positions is None
                else initial_positions)
            plant = builder.AddSystem(_servoed_plant(plant, time_step, q0))
            self._servo = _add_servo(builder, plant, integrator, q0,
                                     time_step)
            split = builder.AddNamedSystem(
                "measured", Demultiplexer([NUM_JOINTS, NUM_JOINTS]))
            builder.Connect(plant.get_state_output_port(),
                            split.get_input_port())
            position = split.get_output_port(0)
            builder.ExportOutput(plant.get_reaction_forces_output_port(),
                                 "reaction_forces")
            applied = plant.get_applied_spatial_force_input_port()
            if scene_graph is not None:
                _add_scene_graph(builder, plant, scene_graph)
                if meshcat is not None and mouse_stiffness > 0 and \
                        MOUSE_SPRING_AVAILABLE:
                    applied = _add_mouse_spring(builder, plant, scene_graph,
                                                meshcat, mouse_stiffness,
                                                pushes)
            if applied is not None:
                builder.ExportInput(applied, "applied_spatial_force")
            if scene_graph is None and plant.geometry_source_is_registered():
                builder.ExportOutput(plant.get_geometry_pose_output_port(),
                                     "geometry_pose")
                builder.ExportInput(plant.get_geometry_query_input_port(),
                                    "geometry_query")
            self._plant = plant
        self._integrator = integrator
        builder.ExportOutput(position, "th")
        builder.ExportOutput(position, "th2")
        builder.BuildInto(self)
        self.set_name("vel_7dof")

    def mode(self) -> str:
        return self._mode

    def plant(self):
        """The servoed MultibodyPlant (dynamic mode), else None."""
        return self._plant

    def set_positions(self, context, q):
        """Puts the arm at rest at angles ``q`` in this system's ``context``
        (both the command and, in dynamic mode, the plant)."""
        self._integrator.set_positions(
            self.GetMutableSubsystemContext(self._integrator, context), q)
        if self._plant is not None:
            self._servo.set_positions(
                self.GetMutableSubsystemContext(self._servo, context), q)
            plant_context = self.GetMutableSubsystemContext(self._plant,
                                                            context)
            self._plant.SetPositions(plant_context, np.asarray(q, float))
            self._plant.SetVelocities(plant_context, np.zeros(NUM_JOINTS))


def _add_scene_graph(builder, plant, scene_graph):
    """``plant``'s SceneGraph inside the arm: posed by the plant, its
    contacts the plant's; its query output exported."""
    builder.AddNamedSystem("scene_graph", scene_graph)
    builder.Connect(plant.get_geometry_pose_output_port(),
                    scene_graph.get_source_pose_port(plant.get_source_id()))
    builder.Connect(scene_graph.get_query_output_port(),
                    plant.get_geometry_query_input_port())
    builder.ExportOutput(scene_graph.get_query_output_port(), "query_object")


def _add_mouse_spring(builder, plant, scene_graph, meshcat, stiffness,
                      pushes):
    """Meshcat's mouse spring on ``plant`` (Drake's, through its
    visualization config with nothing else published); with ``pushes``
    beside an input for them, both reaching the plant through a
    multiplexer. Returns that input (None without pushes)."""
    config = VisualizationConfig(
        mouse_interaction_stiffness=stiffness, publish_illustration=False,
        publish_proximity=False, publish_contacts=False,
        publish_inertia=False, enable_alpha_sliders=False)
    # The config's LCM buses stay in memory: nothing is published.
    ApplyVisualizationConfig(config, builder, plant=plant,
                             scene_graph=scene_graph, meshcat=meshcat,
                             lcm=DrakeLcm("memq://"))
    if not pushes:
        return None
    spring = builder.GetSubsystemByName("meshcat_mouse_spring")
    builder.Disconnect(spring.get_output_port(),
                       plant.get_applied_spatial_force_input_port())
    both = builder.AddNamedSystem(
        "pushes_and_mouse", ExternallyAppliedSpatialForceMultiplexer(2))
    builder.Connect(spring.get_output_port(), both.get_input_port(0))
    builder.Connect(both.get_output_port(),
                    plant.get_applied_spatial_force_input_port())
    return both.get_input_port(1)


def _add_servo(builder, plant, integrator, q0, time_step):
    """The PA10's velocity servo on ``plant``: the joints' PD held to
    the VelocityServo's reference (the integrator's command followed to
    first order, with integral action), inverse dynamics of the reference's
    acceleration (gravity included) as the feed-forward. Returns the
    VelocityServo."""
    actuators = [plant.GetJointActuatorByName(f"{name}_motor")
                 for name in JOINT_NAMES]
    stiffness = np.array([actuator.get_controller_gains().p
                          for actuator in actuators])
    effort = np.array([actuator.effort_limit() for actuator in actuators])
    servo = builder.AddSystem(VelocityServo(
        initial_positions=q0, integral_limits=effort / stiffness,
        period=time_step))
    builder.Connect(integrator.GetOutputPort("state"),
                    servo.GetInputPort("command"))
    builder.Connect(plant.get_state_output_port(),
                    servo.GetInputPort("measured_state"))
    builder.Connect(servo.GetOutputPort("desired_state"),
                    plant.get_desired_state_input_port(
                        plant.GetModelInstanceByName("pa10")))
    feed_forward = builder.AddNamedSystem(
        "feed_forward", InverseDynamics(
            plant, InverseDynamics.InverseDynamicsMode.kInverseDynamics))
    builder.Connect(plant.get_state_output_port(),
                    feed_forward.get_input_port_estimated_state())
    builder.Connect(servo.GetOutputPort("desired_acceleration"),
                    feed_forward.get_input_port_desired_acceleration())
    # The PA10's actuation matrix is the identity: the generalized forces
    # are the motors' torques.
    builder.Connect(feed_forward.get_output_port_generalized_force(),
                    plant.get_actuation_input_port())
    return servo


def _servoed_plant(plant, time_step, q0):
    """``plant`` (or a new servoed PA10) with critically damped PD gains at
    SERVO_BANDWIDTH per joint, from the mass matrix's diagonal at the start
    posture (it includes the reflected rotor inertia), resting at ``q0``."""
    if plant is None:
        plant = MakePa10Model(time_step=time_step, servoed=True,
                              geometry=False).plant
    actuators = [plant.GetJointActuatorByName(f"{name}_motor")
                 for name in JOINT_NAMES]
    if plant.time_step() != time_step or not all(
            actuator.has_controller() for actuator in actuators):
        raise ValueError(
            f"vel_7dof: the dynamic arm's plant must be discrete with "
            f"time_step {time_step} and PD-controlled actuators "
            f"(MakePa10Model(time_step=..., servoed=True)); it has time_step "
            f"{plant.time_step()}")
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q0)
    inertia = np.diag(plant.CalcMassMatrix(context))
    for actuator, m in zip(actuators, inertia):
        # Drake reads the gains every step, so they may follow Finalize.
        actuator.set_controller_gains(PdControllerGains(
            p=m * SERVO_BANDWIDTH ** 2, d=2 * m * SERVO_BANDWIDTH))
    plant.SetDefaultPositions(q0)
    return plant
