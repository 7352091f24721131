"""pa10fk: PA10 forward kinematics with a tool."""

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import (
    BasicVector, LeafSystem, NumericParameterIndex)

from pa10drake import _kernels
from pa10drake.frames import IDENTITY_FRAME, MM_PER_M, validate_frame
from pa10drake.pa10 import FLANGE_FRAME_NAME, NUM_JOINTS, MakePa10Plant
from pa10drake.systems.cache import WeakValueProducer


class _KinematicsValue:
    """Per-Context scratch: the plant Context and the latest results."""

    def __init__(self, plant_context):
        self.plant_context = plant_context
        self.frame = np.zeros(12)
        self.jacob = np.zeros(6 * NUM_JOINTS)


class ForwardKinematics(LeafSystem):
    """Pose and Jacobian of the tool point of a PA10, in its base frame
    (the plant's world frame: the base for the default MakePa10Plant()).

    .. pydrake_system::

        name: pa10fk
        input_ports:
        - th
        output_ports:
        - frame
        - jacob

    ``th`` (7, rad) are the joint angles S1..W2. ``frame`` (12) is the tool
    frame in the base frame: rotation row-major, then position in mm.
    ``jacob`` (42) is the 6x7 Jacobian of the tool point, row-major, linear
    rows first (mm/s per rad/s), then angular rows (rad/s per rad/s),
    expressed in the base frame.

    The tool frame in the flange frame is a numeric parameter (identity by
    default, or ``tool``), set with ``set_tool``; each Context carries its
    own. The plant
    Context used for the kinematics lives in a cache entry of this system's
    Context, so Contexts never share it.
    """

    def __init__(self, plant=None, *, tool=IDENTITY_FRAME):
        super().__init__()
        self.set_name("pa10fk")
        self._plant = plant if plant is not None else MakePa10Plant()
        self._flange = self._plant.GetFrameByName(FLANGE_FRAME_NAME)
        self._world = self._plant.world_frame()
        if self._plant.num_positions() != NUM_JOINTS:
            raise ValueError(
                f"pa10fk: the plant must have {NUM_JOINTS} positions, has "
                f"{self._plant.num_positions()}")

        self._tool_index = self.DeclareNumericParameter(
            BasicVector(validate_frame(tool, "pa10fk tool")))
        self._th = self.DeclareVectorInputPort("th", NUM_JOINTS)

        plant = self._plant

        def allocate():
            return AbstractValue.Make(
                _KinematicsValue(plant.CreateDefaultContext()))

        # The index, not the CacheEntry: pydrake's CacheEntry keeps its
        # system alive, so one held by the system would never be freed.
        kinematics = self.DeclareCacheEntry(
            description="tool pose and Jacobian",
            value_producer=WeakValueProducer(allocate, self._calc_kinematics),
            prerequisites_of_calc={
                self.input_port_ticket(self._th.get_index()),
                self.numeric_parameter_ticket(
                    NumericParameterIndex(self._tool_index)),
            })
        self._kinematics_index = kinematics.cache_index()
        self._frame = self.DeclareVectorOutputPort(
            "frame", 12, self._calc_frame,
            prerequisites_of_calc={kinematics.ticket()})
        self._jacob = self.DeclareVectorOutputPort(
            "jacob", 6 * NUM_JOINTS, self._calc_jacob,
            prerequisites_of_calc={kinematics.ticket()})

    def plant(self):
        """The MultibodyPlant the kinematics are computed on."""
        return self._plant

    def set_tool(self, context, frame):
        """Sets the tool frame in the flange frame (12 values, mm) in
        ``context``. Raises ValueError and keeps the old tool if ``frame`` is
        not a valid frame."""
        values = validate_frame(frame, "pa10fk.set_tool frame")
        context.get_mutable_numeric_parameter(self._tool_index).SetFromVector(
            values)

    def get_tool(self, context) -> np.ndarray:
        """The tool frame in the flange frame (12 values, mm)."""
        return context.get_numeric_parameter(self._tool_index).CopyToVector()

    def _calc_kinematics(self, context, abstract_value):
        value = abstract_value.get_mutable_value()
        q = self._th.Eval(context)
        if not _kernels.all_finite(q):
            raise RuntimeError(
                f"{self.get_name()}: input port 'th' has a non-finite joint "
                f"angle {q.tolist()}")
        plant_context = value.plant_context
        self._plant.SetPositions(plant_context, q)
        tool = context.get_numeric_parameter(self._tool_index).get_value()
        J_BT = self._plant.CalcJacobianSpatialVelocity(
            plant_context, JacobianWrtVariable.kV, self._flange,
            tool[9:] * (1.0 / MM_PER_M), self._world, self._world)
        # Tool composition, mm, and Drake's [ω; v] rows to the wire's [v; ω].
        _kernels.tool_kinematics(
            self._flange.CalcPoseInWorld(plant_context).GetAsMatrix34(),
            J_BT, tool, value.frame, value.jacob)

    def _eval_kinematics(self, context) -> _KinematicsValue:
        return self.get_cache_entry(self._kinematics_index).Eval(context)

    def _calc_frame(self, context, output):
        output.SetFromVector(self._eval_kinematics(context).frame)

    def _calc_jacob(self, context, output):
        output.SetFromVector(self._eval_kinematics(context).jacob)
