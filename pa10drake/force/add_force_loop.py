"""AddForceLoop: the force loop's systems added to a builder from the
scenario's force_sensor and force_task, and what it needs of them."""

import dataclasses

import numpy as np

from drake import lcmt_force_torque
from pydrake.common import RandomDistribution
from pydrake.systems.framework import OutputPort
from pydrake.systems.lcm import LcmSubscriberSystem
from pydrake.systems.primitives import RandomSource

from pa10drake.force.admittance_controller import (
    AdmittanceController, PressingAxis)
from pa10drake.force.force_torque_receiver import ForceTorqueReceiver
from pa10drake.force.protective_stop import ProtectiveStop
from pa10drake.force.task_frame import TaskFrameRotation
from pa10drake.force.wrench_conditioner import WrenchConditioner
from pa10drake.force.wrench_sensor import WrenchSensor
from pa10drake.frames import frame_from_transform
from pa10drake.hardware.pa10vel import SharedMessageSerializer
from pa10drake.rmrc.jacobian_transform import JacobianTransform
from pa10drake.scenario import (
    HardwareArm, PressAndSlide, ScenarioField, ToolLoad)


@dataclasses.dataclass
class ForceSystems:
    """The wrist sensor's systems (see AddRmrc): the sensor (ft_sensor in
    simulation, ft_receiver on the real arm), ft_cond, force_stop, and with
    a force task force_ctrl (else None)."""
    sensor: WrenchSensor | ForceTorqueReceiver
    conditioner: WrenchConditioner
    stop: ProtectiveStop
    controller: AdmittanceController | None




def ForceAxes(task) -> np.ndarray:
    """The mixer's weights of the force rows (the axes of the control frame
    the force loop drives)."""
    with ScenarioField("force_task"):
        if isinstance(task, PressAndSlide):
            axes = np.zeros(6)
            axes[PressingAxis(task.axis)[0]] = 1.0
            return axes
        axes = np.asarray(task.axes, dtype=float)
        if axes.shape != (6,) or not np.all((axes >= 0) & (axes <= 1)):
            raise ValueError(f"axes must be 6 weights in [0, 1], got "
                             f"{task.axes}")
        return axes


def AddTaskFrame(builder, name, rows, coord_trans) -> OutputPort:
    """A hand sequence (``rows``) turned into the tool frame's axes by a
    TaskFrameRotation named ``name``; its output."""
    rotation = builder.AddNamedSystem(name, TaskFrameRotation())
    builder.Connect(rows, rotation.GetInputPort("y_jacob"))
    builder.Connect(coord_trans.GetOutputPort("out"),
                    rotation.GetInputPort("frame"))
    return rotation.GetOutputPort("y_jacob")


def _admittance(task, X_FT, tool_mass, period) -> AdmittanceController:
    """force_ctrl for the scenario's force task (``tool_mass``, kg: the
    tool's, taken off the virtual mass with compensate_tool_inertia)."""
    tool = frame_from_transform(X_FT)
    compensated = tool_mass if task.compensate_tool_inertia else 0.0
    if isinstance(task, PressAndSlide):
        if not (np.isfinite(task.force_n) and task.force_n > 0):
            raise ValueError(f"force_n must be > 0, got {task.force_n}")
        axis, sign = PressingAxis(task.axis)
        # The surface pushes back on the tool against the pressing axis.
        reference = np.zeros(6)
        reference[axis] = -sign * task.force_n
        mass = np.full(6, task.mass)
        damping = np.full(6, task.damping)
        # The integral acts on the pressing axis alone: the others are the
        # target's, and their force errors (friction) are not the loop's.
        if not (np.isfinite(task.integral_gain) and task.integral_gain >= 0):
            raise ValueError(f"integral_gain must be >= 0, got "
                             f"{task.integral_gain}")
        integral_gain = np.zeros(6)
        integral_gain[axis] = task.integral_gain
        return AdmittanceController(
            control_frame=task.frame, tool=tool, mass=mass, damping=damping,
            wrench_ref=reference, max_speed_mm_s=task.max_speed_mm_s,
            max_acceleration_mm_s2=task.max_acceleration_mm_s2,
            approach_axis=task.axis,
            approach_speed=task.approach_speed_mm_s,
            contact_n=task.contact_n, integral_gain=integral_gain,
            tool_mass=compensated, max_approach_mm=task.max_approach_mm,
            retract_mm=task.retract_mm, period=period)
    return AdmittanceController(
        control_frame=task.frame, tool=tool, mass=task.mass,
        damping=task.damping, stiffness=task.stiffness,
        damping_ratio=task.damping_ratio, wrench_ref=task.wrench_ref,
        max_speed_mm_s=task.max_speed_mm_s,
        max_angular_speed=task.max_angular_speed,
        max_acceleration_mm_s2=task.max_acceleration_mm_s2,
        max_angular_acceleration=task.max_angular_acceleration,
        tool_mass=compensated, period=period)


def AddForceLoop(builder, scenario, sensor, model, arm, coord_trans, pa10fk,
                 mixer, X_WB, X_FT, meshcat=None) -> ForceSystems:
    """Adds the force loop for ``scenario`` (its ``force_sensor`` config
    ``sensor``, its ``force_task``) to ``builder``: the wrist sensor (the
    dynamic arm's weld, or LCM from the sensor process on the real arm:
    ``arm`` is the ArmPorts of either), ft_cond, force_stop, and with a
    force task force_ctrl → force_jacob (→ force_frame) → ``mixer``'s force
    input. It reads ``coord_trans``'s hand frame and ``pa10fk``'s Jacobian
    (``X_WB`` the base in the world, ``X_FT`` the tool); force_stop draws
    its state in ``meshcat`` if given. Returns the systems it added; the
    caller routes the command through force_stop's ``vel``."""
    connect = builder.Connect
    period = scenario.time_step
    with ScenarioField("force_sensor"):
        if isinstance(scenario.arm, HardwareArm):
            # Decoded once, copied by sharing (not deepcopy) at every step.
            subscriber = builder.AddNamedSystem(
                "ft_subscriber", LcmSubscriberSystem(
                    sensor.lcm_channel,
                    SharedMessageSerializer(lcmt_force_torque),
                    arm.system.lcm()))
            source = builder.AddSystem(ForceTorqueReceiver(
                poll_period=period))
            connect(subscriber.get_output_port(),
                    source.GetInputPort("lcmt_force_torque"))
        else:
            source = builder.AddSystem(WrenchSensor(
                model.plant, bias=sensor.bias, noise_n=sensor.noise_n,
                noise_nm=sensor.noise_nm))
            connect(arm.system.GetOutputPort("reaction_forces"),
                    source.GetInputPort("reaction_forces"))
            if sensor.noise_n > 0 or sensor.noise_nm > 0:
                noise = builder.AddNamedSystem("ft_noise", RandomSource(
                    RandomDistribution.kGaussian, 6, period))
                connect(noise.get_output_port(), source.GetInputPort("noise"))
        tool_mass, tool_com = ToolLoad(scenario.tool)
        conditioner = builder.AddSystem(WrenchConditioner(
            tool=frame_from_transform(X_FT), mass_kg=tool_mass,
            com_mm=tool_com * 1000.0, filter_hz=sensor.filter_hz,
            deadband_n=sensor.deadband_n, deadband_nm=sensor.deadband_nm,
            timeout_s=sensor.timeout_s, tare_at_s=sensor.tare_at_s,
            period=period))
        stop = builder.AddSystem(ProtectiveStop(
            limit_n=sensor.limit_n, limit_nm=sensor.limit_nm, period=period,
            meshcat=meshcat))
    connect(source.GetOutputPort("wrench"), conditioner.GetInputPort("wrench"))
    connect(source.GetOutputPort("sample_time"),
            conditioner.GetInputPort("sample_time"))
    connect(coord_trans.GetOutputPort("out"), conditioner.GetInputPort("frame"))
    connect(conditioner.GetOutputPort("compensated"),
            stop.GetInputPort("wrench"))
    task = scenario.force_task
    controller = None
    if task is not None:
        with ScenarioField("force_task"):
            controller = builder.AddSystem(_admittance(task, X_FT, tool_mass,
                                                       period))
        for name in ("wrench", "status"):
            connect(conditioner.GetOutputPort(name),
                    controller.GetInputPort(name))
        connect(coord_trans.GetOutputPort("out"),
                controller.GetInputPort("frame"))
        # The force loop's hand velocity as a Jacobian sequence, as
        # tr_jacob makes the trajectory's.
        force_jacob = builder.AddNamedSystem(
            "force_jacob", JacobianTransform(trans=X_WB))
        connect(controller.GetOutputPort("vel"),
                force_jacob.GetInputPort("vel"))
        connect(pa10fk.GetOutputPort("jacob"),
                force_jacob.GetInputPort("jacob"))
        rows = force_jacob.GetOutputPort("y_jacob")
        if task.frame == "tool":
            rows = AddTaskFrame(builder, "force_frame", rows, coord_trans)
        connect(rows, mixer.GetInputPort("force"))
    return ForceSystems(source, conditioner, stop, controller)
