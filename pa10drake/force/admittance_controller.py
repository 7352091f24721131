"""force_ctrl: the force loop, an admittance on the hand's six axes."""

import numpy as np

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake import _kernels
from pa10drake.frames import IDENTITY_FRAME, transform_from_frame
from pa10drake.force.wrench_conditioner import OK
from pa10drake.force.wrench_sensor import checked_wrench
from pa10drake.parameter_table import Parameter, ParameterTable

FRAMES = ("tool", "world")
AXES = {"x": 0, "y": 1, "z": 2}


def PressingAxis(name) -> tuple[int, float]:
    """The index (x 0, y 1, z 2) and sign of the pressing axis ``name``:
    x, y, z, -x, -y or -z (+x etc. too). ValueError naming it otherwise."""
    text = str(name)
    if text.lstrip("+-") not in AXES or len(text) > 2:
        raise ValueError(f"axis must be one of x y z -x -y -z, got {name!r}")
    return AXES[text[-1]], -1.0 if text[0] == "-" else 1.0

# The numeric parameter vector, the compiled step's too.
PARAMETERS = ParameterTable("force_ctrl", "AD", [
    Parameter("mass", "kg, kg·m²", (5.0,) * 3 + (0.05,) * 3, "> 0", size=6),
    Parameter("damping", "N·s/m, N·m·s/rad", (100.0,) * 3 + (2.0,) * 3,
              "> 0", size=6),
    Parameter("stiffness", "N/m, N·m/rad", (0.0,) * 6, ">= 0", size=6),
    Parameter("wrench_ref", "N, N·m", (0.0,) * 6, "finite", size=6),
    Parameter("max_speed_mm_s", "mm/s", 200.0, "> 0"),
    Parameter("max_angular_speed", "rad/s", 1.0, "> 0"),
    Parameter("max_acceleration_mm_s2", "mm/s²", 2000.0, "> 0"),
    Parameter("max_angular_acceleration", "rad/s²", 10.0, "> 0"),
    Parameter("approach_axis", "", -1.0, "0 x, 1 y, 2 z (< 0: none)"),
    Parameter("approach_sign", "", 1.0, "+1 or -1"),
    Parameter("approach_speed", "mm/s", 0.0, ">= 0"),
    Parameter("contact_n", "N", 2.0, ">= 0"),
    Parameter("integral_gain", "1/s", (0.0,) * 6, ">= 0", size=6),
    Parameter("tool_mass", "kg", 0.0, ">= 0"),
])
_REFERENCE = PARAMETERS.index("wrench_ref")
_APPROACH_AXIS = PARAMETERS.index("approach_axis")
_APPROACH_SIGN = PARAMETERS.index("approach_sign")
# The task's phase (the ``phase`` output), in words for the terminal.
(WAITING, APPROACHING, RUNNING, HOLDING, NO_CONTACT, RETRACTING, RETRACTED,
 ENDED) = range(8)
PHASE_WORDS = {
    WAITING: "waits for the sensor's readings to be OK; the arm holds",
    APPROACHING: "approaching the surface along {axis} (at most {max:g} mm)",
    RUNNING: "pressing; the force loop runs",
    HOLDING: "holds while the sensor's readings are not OK",
    NO_CONTACT: "no contact within {max:g} mm; the arm holds",
    RETRACTING: "backing off {retract:g} mm along the pressing axis",
    RETRACTED: "backed off {retract:g} mm; done",
    ENDED: "done (nothing pressed, nothing to back off)",
}
# The end parameters' layout: the approach's limit (mm), the back-off's
# length (mm) and speed (mm/s).
_MAX_APPROACH, _RETRACT, _RETRACT_SPEED = range(3)
# The phase group: the phase, then where the back-off began (3, world, mm).
_PHASE, _RETRACT_FROM = 0, slice(1, 4)
# The memory (a discrete state group): the admittance's velocity (6, m/s and
# rad/s, control frame), the anchor (12, the hand frame where the loop
# started, world, mm), anchored (1), the integral of the force error (6,
# N·s, N·m·s). The contact time and the output velocity are groups of their
# own, the output ports' (no callback).
_MEMORY_SIZE = 25


def DampingFromRatio(mass, stiffness, damping_ratio) -> np.ndarray:
    """D = 2 ζ sqrt(K M) per axis; ValueError where K = 0."""
    mass, stiffness, ratio = (np.asarray(v, dtype=float)
                              for v in (mass, stiffness, damping_ratio))
    if ratio.shape != (6,) or not np.all(np.isfinite(ratio) & (ratio > 0)):
        raise ValueError(f"damping_ratio must be 6 numbers > 0, got "
                         f"{damping_ratio}")
    if np.any(stiffness <= 0):
        raise ValueError(f"damping_ratio needs stiffness > 0 on every axis "
                         f"(else give damping), got stiffness "
                         f"{stiffness.tolist()}")
    return 2.0 * ratio * np.sqrt(stiffness * mass)


class AdmittanceController(LeafSystem):
    """Turns the external wrench on the tool, less a reference, into a hand
    velocity: per axis of the control frame M dv/dt + D v + K x = F − F_ref.

    .. pydrake_system::

        name: force_ctrl
        input_ports:
        - wrench
        - status
        - frame
        output_ports:
        - vel
        - wrench
        - wrench_ref
        - contact_time
        - phase

    ``wrench`` (6) is ft_cond's: the external wrench on the tool about the
    flange origin, in the flange (sensor) frame, N and N·m; ``status`` its
    status (anything but OK stops the loop: ``vel`` zero and the
    admittance's velocity reset, so that it resumes from rest); ``frame``
    (12, mm) the tool frame in the world. The loop runs in ``control_frame``
    "tool" (the tool frame's axes, turning with it) or "world", at the tool
    point: the output ``wrench`` (6) is the measured wrench moved there and
    expressed in that frame, ``wrench_ref`` (6) the reference in it. x is
    the hand's displacement from the pose where the loop started (the
    anchor, taken at the first update with the reading OK), in the control
    frame (m, and the rotation vector in rad). Every ``period`` the
    velocity v advances exactly over the step for the wrench and x held
    (v → (F − F_ref − K x) / D with time constant M / D), then its change
    is capped by the accelerations and it by the speeds (linear and angular
    parts as vectors). ``vel`` (6) is v in the world frame in the specification's
    units: [mm/s; rad/s], discrete state of the same update (one compiled
    call, _kernels.admittance_step).

    With ``approach_axis`` (one of x y z -x -y -z of the control frame:
    the direction the tool presses in) the loop first moves along it at
    ``approach_speed`` (mm/s) until the surface pushes back with
    ``contact_n`` (N); ``contact_time`` (1, s) latches that time (NaN
    before), and the admittance takes over. An approach that has gone
    ``max_approach_mm`` from the anchor without contact gives up: ``vel``
    is zero from then on (NO_CONTACT).

    ``phase`` (1) says where the task is: WAITING (no OK reading yet: the
    loop has not started), APPROACHING, RUNNING, HOLDING (the reading is
    not OK: ``vel`` zero), NO_CONTACT, RETRACTING, RETRACTED, ENDED
    (PHASE_WORDS). ``retract(context)`` ends the task: the tool backs off
    ``retract_mm`` against the pressing direction at ``retract_speed``
    (mm/s; default the approach speed), the force no longer followed, then
    ``vel`` is zero (RETRACTED); ENDED at once, ``vel`` zero, if the loop
    never started, there is no pressing axis or ``retract_mm`` is 0.

    Two optional terms, both off (0) by default. ``integral_gain`` (6,
    1/s): per axis the integral of the force error, F − F_ref − K x over
    time, times the gain is added to the error, which removes a steady
    error (a pressing force that friction or a moving surface leaves
    short); it holds while the loop holds, out of contact (approaching)
    and while the step's velocity is at a cap (anti-windup). ``tool_mass``
    (kg): the sensor feels the tool's inertia as part of the push (the
    admittance's mass is M + m), so that much is taken off the linear axes'
    masses, which must stay above it (the scenario's
    ``compensate_tool_inertia``).

    Masses (kg, kg·m²), dampings (N·s/m, N·m·s/rad), stiffnesses (N/m,
    N·m/rad), the reference (N, N·m), the caps (mm/s, rad/s, mm/s²,
    rad/s²), the integral gains and the tool's mass are numeric parameters
    (``set_param``), refused with the field named when bad;
    ``damping_ratio`` gives D = 2 ζ sqrt(K M) instead.
    """

    def __init__(self, *, control_frame="tool", tool=IDENTITY_FRAME,
                 mass=PARAMETERS.default("mass"),
                 damping=PARAMETERS.default("damping"),
                 stiffness=PARAMETERS.default("stiffness"),
                 damping_ratio=None,
                 wrench_ref=PARAMETERS.default("wrench_ref"),
                 max_speed_mm_s=PARAMETERS.default("max_speed_mm_s"),
                 max_angular_speed=PARAMETERS.default("max_angular_speed"),
                 max_acceleration_mm_s2=PARAMETERS.default(
                     "max_acceleration_mm_s2"),
                 max_angular_acceleration=PARAMETERS.default(
                     "max_angular_acceleration"),
                 approach_axis=None,
                 approach_speed=PARAMETERS.default("approach_speed"),
                 contact_n=PARAMETERS.default("contact_n"),
                 integral_gain=PARAMETERS.default("integral_gain"),
                 tool_mass=PARAMETERS.default("tool_mass"),
                 max_approach_mm=100.0, retract_mm=0.0, retract_speed=None,
                 period=1e-3):
        super().__init__()
        self.set_name("force_ctrl")
        if control_frame not in FRAMES:
            raise ValueError(f"force_ctrl: frame must be one of {FRAMES}, "
                             f"got {control_frame!r}")
        if not (np.isfinite(period) and period > 0):
            raise ValueError(f"force_ctrl: period must be > 0, got {period}")
        self._tool_frame = control_frame == "tool"
        self._period = float(period)
        X_ST = transform_from_frame(tool, "force_ctrl tool")
        self._R_TS = X_ST.rotation().inverse().matrix().reshape(-1)
        self._p_ST = X_ST.translation()  # the tool point, sensor frame (m)
        if damping_ratio is not None:
            try:
                damping = DampingFromRatio(mass, stiffness, damping_ratio)
            except ValueError as e:
                raise ValueError(f"force_ctrl: {e}") from None
        axis, sign = -1, 1.0
        if approach_axis is not None:
            try:
                axis, sign = PressingAxis(approach_axis)
            except ValueError as e:
                raise ValueError(f"force_ctrl: {e}") from None
        values = PARAMETERS.vector(approach_axis=axis, approach_sign=sign)
        self._params = self.DeclareNumericParameter(BasicVector(
            self._checked(values, mass=mass, damping=damping,
                          stiffness=stiffness, wrench_ref=wrench_ref,
                          max_speed_mm_s=max_speed_mm_s,
                          max_angular_speed=max_angular_speed,
                          max_acceleration_mm_s2=max_acceleration_mm_s2,
                          max_angular_acceleration=max_angular_acceleration,
                          approach_speed=approach_speed,
                          contact_n=contact_n, integral_gain=integral_gain,
                          tool_mass=tool_mass)))
        retract_speed = approach_speed if retract_speed is None \
            else retract_speed
        for name, value in (("max_approach_mm", max_approach_mm),
                            ("retract_mm", retract_mm),
                            ("retract_speed", retract_speed)):
            if not (np.isfinite(value) and value >= 0) or (
                    value == 0 and name != "retract_mm"
                    and (name == "max_approach_mm" or retract_mm > 0)):
                raise ValueError(f"force_ctrl: {name} must be "
                                 f"{'>= 0' if name == 'retract_mm' else '> 0'}"
                                 f", got {value}")
        self._end_params = self.DeclareNumericParameter(BasicVector(
            [max_approach_mm, retract_mm, retract_speed]))
        self._groups = [self.DeclareDiscreteState(BasicVector(initial))
                        for initial in (np.zeros(_MEMORY_SIZE), [np.nan],
                                        np.zeros(6))]
        self._phase = self.DeclareDiscreteState(BasicVector(np.zeros(4)))
        self._wrench = self.DeclareVectorInputPort("wrench", 6)
        self._status = self.DeclareVectorInputPort("status", 1)
        self._frame = self.DeclareVectorInputPort("frame", 12)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareStateOutputPort("vel", self._groups[2])
        self.DeclareVectorOutputPort("wrench", 6, self._calc_wrench)
        self.DeclareVectorOutputPort(
            "wrench_ref", 6, lambda context, output: output.SetFromVector(
                context.get_numeric_parameter(self._params).get_value()[
                    _REFERENCE]),
            prerequisites_of_calc={self.all_parameters_ticket()})
        self.DeclareStateOutputPort("contact_time", self._groups[1])
        self.DeclareVectorOutputPort(
            "phase", 1, lambda context, output: output.SetAtIndex(
                0, context.get_discrete_state(self._phase)[_PHASE]),
            prerequisites_of_calc={self.xd_ticket()})

    @staticmethod
    def _checked(values, **fields) -> np.ndarray:
        values = np.array(values, dtype=float)
        for name, value in fields.items():
            if name in ("mass", "damping", "stiffness", "wrench_ref",
                        "integral_gain"):
                vector = np.asarray(value, dtype=float).reshape(-1)
                if name == "wrench_ref":
                    vector = checked_wrench(value, "force_ctrl: wrench_ref")
                elif vector.shape != (6,) or not np.all(np.isfinite(vector)) \
                        or np.any(vector < 0) or (
                            PARAMETERS.bound(name) == "> 0"
                            and np.any(vector == 0)):
                    raise ValueError(
                        f"force_ctrl: {name} must be 6 numbers "
                        f"{PARAMETERS.bound(name)}, got {value}")
                values[PARAMETERS.index(name)] = vector
                continue
            if name not in PARAMETERS or name.startswith("approach_") and \
                    name != "approach_speed":
                raise ValueError(f"force_ctrl: unknown parameter {name!r}")
            values[PARAMETERS.index(name)] = PARAMETERS.check(name, value)
        tool_mass = values[PARAMETERS.index("tool_mass")]
        if tool_mass > 0 and np.any(
                values[PARAMETERS.index("mass")][:3] <= tool_mass):
            raise ValueError(
                f"force_ctrl: the linear masses must be above the tool's "
                f"mass {tool_mass:g} kg that compensate_tool_inertia takes "
                f"off them, got {values[PARAMETERS.index('mass')][:3]}")
        return values

    def set_param(self, context, **fields):
        """Sets any of mass, damping, stiffness, wrench_ref, integral_gain
        (6 each), max_speed_mm_s, max_angular_speed, max_acceleration_mm_s2,
        max_angular_acceleration, approach_speed, contact_n, tool_mass in
        ``context``;
        ValueError naming the field (every value kept) when one is bad."""
        parameter = context.get_mutable_numeric_parameter(self._params)
        parameter.SetFromVector(self._checked(parameter.CopyToVector(),
                                              **fields))

    def get_param(self, context) -> dict:
        values = PARAMETERS.read(
            context.get_numeric_parameter(self._params).CopyToVector())
        del values["approach_axis"], values["approach_sign"]
        return values

    def contact_time(self, context) -> float:
        """When the approach met the surface (s), NaN before."""
        return context.get_discrete_state(self._groups[1]).GetAtIndex(0)

    def phase(self, context) -> int:
        """The task's phase in ``context`` (WAITING … RETRACTED)."""
        return int(context.get_discrete_state(self._phase)[_PHASE])

    def PhaseText(self, context) -> str:
        """The phase in words."""
        params = context.get_numeric_parameter(self._params).get_value()
        end = context.get_numeric_parameter(self._end_params).get_value()
        axis = "xyz"[int(params[_APPROACH_AXIS])]
        return PHASE_WORDS[self.phase(context)].format(
            axis=("-" if params[_APPROACH_SIGN] < 0 else "+") + axis,
            max=end[_MAX_APPROACH], retract=end[_RETRACT])

    def retract(self, context) -> None:
        """Ends the task in ``context``: the tool backs off ``retract_mm``
        from where it is against the pressing direction, then holds."""
        if self.phase(context) in (RETRACTING, RETRACTED, ENDED):
            return
        phase = context.get_mutable_discrete_state(
            self._phase).get_mutable_value()
        params = context.get_numeric_parameter(self._params).get_value()
        end = context.get_numeric_parameter(self._end_params).get_value()
        memory = context.get_discrete_state(self._groups[0]).get_value()
        if params[_APPROACH_AXIS] < 0 or not memory[18] or \
                end[_RETRACT] == 0:
            phase[_PHASE] = ENDED
            context.get_mutable_discrete_state(self._groups[2]).SetZero()
            return
        phase[_PHASE] = RETRACTING
        phase[_RETRACT_FROM] = self._frame.Eval(context)[9:]

    def _axis_in_world(self, params, frame):
        """The pressing direction (unit, world) at the hand ``frame``."""
        direction = np.zeros(3)
        direction[int(params[_APPROACH_AXIS])] = params[_APPROACH_SIGN]
        return frame[:9].reshape(3, 3) @ direction if self._tool_frame \
            else direction

    def _calc_wrench(self, context, output):
        # The compiled step's rule: about the tool point, in the control
        # frame.
        wrench = np.zeros(6)
        _kernels.tool_point_wrench(
            self._wrench.Eval(context), self._frame.Eval(context),
            self._R_TS, self._p_ST, self._tool_frame, wrench)
        output.SetFromVector(wrench)

    def _update(self, context, discrete_state):
        phase = discrete_state.get_mutable_value(self._phase)
        vel = discrete_state.get_mutable_value(self._groups[2])
        if phase[_PHASE] in (NO_CONTACT, RETRACTED, ENDED):
            vel[:] = 0.0
            return EventStatus.Succeeded()
        params = context.get_numeric_parameter(self._params).get_value()
        end = context.get_numeric_parameter(self._end_params).get_value()
        frame = self._frame.Eval(context)
        if phase[_PHASE] == RETRACTING:
            away = -self._axis_in_world(params, frame)
            if away @ (frame[9:] - phase[_RETRACT_FROM]) >= end[_RETRACT]:
                phase[_PHASE] = RETRACTED
                vel[:] = 0.0
            else:
                vel[:] = np.r_[away * end[_RETRACT_SPEED], 0.0, 0.0, 0.0]
            return EventStatus.Succeeded()
        # The compiled step (_kernels.admittance_step) does what the
        # docstring says; every group starts as the context's.
        status = self._status.Eval(context)[0]
        memory, contact_time = (discrete_state.get_mutable_value(group)
                                for group in self._groups[:2])
        _kernels.admittance_step(
            self._wrench.Eval(context), status, frame, self._R_TS,
            self._p_ST, params, self._tool_frame, self._period,
            context.get_time(), memory, contact_time, vel)
        if not memory[18]:
            phase[_PHASE] = WAITING
        elif params[_APPROACH_AXIS] >= 0 and np.isnan(contact_time[0]):
            travelled = self._axis_in_world(params, frame) @ (
                frame[9:] - memory[15:18])
            if travelled >= end[_MAX_APPROACH]:
                phase[_PHASE] = NO_CONTACT
                vel[:] = 0.0
            else:
                phase[_PHASE] = APPROACHING if status == OK else HOLDING
        else:
            phase[_PHASE] = RUNNING if status == OK else HOLDING
        return EventStatus.Succeeded()
