"""ft_sensor: the wrist force/torque sensor of the simulated arm."""

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from pa10drake.pa10 import FORCE_SENSOR_JOINT_NAME


def cross(a, b) -> np.ndarray:
    """a × b of two 3-vectors (numpy's cross costs tens of µs on them)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def checked_wrench(values, name) -> np.ndarray:
    """``values`` as 6 finite numbers, or ValueError naming ``name``."""
    wrench = np.asarray(values, dtype=float).reshape(-1)
    if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
        raise ValueError(f"{name} must be 6 finite numbers (fx fy fz N, "
                         f"tx ty tz N·m), got {values}")
    return wrench


class WrenchSensor(LeafSystem):
    """The wrench the tool exerts on the wrist sensor, from the reaction
    Drake computes at the sensor's weld.

    .. pydrake_system::

        name: ft_sensor
        input_ports:
        - reaction_forces
        - noise (optional)
        output_ports:
        - wrench
        - sample_time

    ``reaction_forces`` is the dynamic arm's plant's reaction forces
    output (a SpatialForce per joint: the force on the child body at the
    joint's child frame, expressed in it). The sensor is the weld
    FORCE_SENSOR_JOINT_NAME between the flange and the tool body, its frame
    the flange frame. ``wrench`` (6) = [fx fy fz (N), tx ty tz (N·m)]: the
    wrench the tool exerts on the sensor, about the flange origin, in the
    flange frame, as a real sensor reports it (the tool's weight, contact
    and pushes; minus the reaction on the tool), plus ``bias`` and
    ``noise`` (6, unit white noise, e.g. Drake's RandomSource) scaled by
    ``noise_n`` on the forces and ``noise_nm`` on the torques.
    ``sample_time`` (1, s) is when the reading was taken: now (a reading
    every step). Bias and noise scale are numeric parameters.
    """

    def __init__(self, plant, *, bias=(0.0,) * 6, noise_n=0.0, noise_nm=0.0):
        super().__init__()
        self.set_name("ft_sensor")
        bias = checked_wrench(bias, "ft_sensor: bias")
        for name, value in (("noise_n", noise_n), ("noise_nm", noise_nm)):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"ft_sensor: {name} must be >= 0, got "
                                 f"{value}")
        self._joint = int(plant.GetJointByName(
            FORCE_SENSOR_JOINT_NAME).index())
        self._bias = self.DeclareNumericParameter(BasicVector(bias))
        self._noise_scale = self.DeclareNumericParameter(BasicVector(
            [noise_n] * 3 + [noise_nm] * 3))
        self._reaction = self.DeclareAbstractInputPort(
            "reaction_forces", plant.get_reaction_forces_output_port()
            .Allocate())
        self._noise = self.DeclareVectorInputPort("noise", 6)
        self.DeclareVectorOutputPort("wrench", 6, self._calc_wrench)
        self.DeclareVectorOutputPort(
            "sample_time", 1,
            lambda context, output: output.SetAtIndex(0, context.get_time()),
            prerequisites_of_calc={self.time_ticket()})

    def _calc_wrench(self, context, output):
        F_reaction = self._reaction.Eval(context)[self._joint]
        wrench = np.concatenate([-F_reaction.translational(),
                                 -F_reaction.rotational()])
        wrench += context.get_numeric_parameter(self._bias).get_value()
        if self._noise.HasValue(context):
            wrench += (context.get_numeric_parameter(self._noise_scale)
                       .get_value() * self._noise.Eval(context))
        output.SetFromVector(wrench)
