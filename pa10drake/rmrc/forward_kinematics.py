"""pa10fk: PA10 forward kinematics with a tool."""

import numpy as np

from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import (
    BasicVector, LeafSystem, NumericParameterIndex)

from pa10drake import _kernels
from pa10drake.frames import IDENTITY_FRAME, MM_PER_M, validate_frame
from pa10drake.pa10 import (
    BASE_FRAME_NAME, FLANGE_FRAME_NAME, NUM_JOINTS, MakePa10Plant)
from pa10drake.rmrc.cache import PlantContextAllocator, WeakValueProducer


class _KinematicsValue:
    """Per-Context scratch: the plant Context and the latest results."""

    def __init__(self, plant_context):
        self.plant_context = plant_context
        self.frame = np.zeros(12)
        self.jacob = np.zeros(6 * NUM_JOINTS)


class ForwardKinematics(LeafSystem):
    """Pose and Jacobian of the tool point of a PA10, in its base frame.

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
    default, or ``tool``: 12 values in mm or a RigidTransform in metres),
    set with ``set_tool``; each Context carries its own. ``plant`` (e.g. a
    Pa10Model's, shared with the rest of the diagram; where its base is in
    its world does not matter) defaults to a PA10 of its own. The plant
    Context used for the kinematics lives in a cache entry of this system's
    Context, so Contexts never share it.
    """

    def __init__(self, plant=None, *, tool=IDENTITY_FRAME):
        super().__init__()
        self.set_name("pa10fk")
        self._plant = plant if plant is not None else MakePa10Plant()
        # Frame indices, not Frames: a Frame keeps its plant alive in a way
        # Python's collector cannot follow, so with a plant that is itself in
        # the diagram (the dynamic arm's, shared) nothing would be freed.
        self._flange_index = self._plant.GetFrameByName(
            FLANGE_FRAME_NAME).index()
        self._base_index = self._plant.GetFrameByName(BASE_FRAME_NAME).index()
        if self._plant.num_positions() != NUM_JOINTS:
            raise ValueError(
                f"pa10fk: the plant must have {NUM_JOINTS} positions, has "
                f"{self._plant.num_positions()}")

        self._tool_index = self.DeclareNumericParameter(
            BasicVector(validate_frame(tool, "pa10fk tool")))
        self._th = self.DeclareVectorInputPort("th", NUM_JOINTS)

        # The index, not the CacheEntry: pydrake's CacheEntry keeps its
        # system alive, so one held by the system would never be freed.
        kinematics = self.DeclareCacheEntry(
            description="tool pose and Jacobian",
            value_producer=WeakValueProducer(
                PlantContextAllocator(self._plant, _KinematicsValue),
                self._calc_kinematics),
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
        plant = self._plant
        flange = plant.get_frame(self._flange_index)
        base = plant.get_frame(self._base_index)
        plant.SetPositions(plant_context, q)
        tool = context.get_numeric_parameter(self._tool_index).get_value()
        J_BT = plant.CalcJacobianSpatialVelocity(
            plant_context, JacobianWrtVariable.kV, flange,
            tool[9:] * (1.0 / MM_PER_M), base, base)
        # Tool composition, mm, and Drake's [ω; v] rows to the wire's [v; ω].
        _kernels.tool_kinematics(
            flange.CalcPose(plant_context, base).GetAsMatrix34(),
            J_BT, tool, value.frame, value.jacob)

    def _eval_kinematics(self, context) -> _KinematicsValue:
        return self.get_cache_entry(self._kinematics_index).Eval(context)

    def _calc_frame(self, context, output):
        output.SetFromVector(self._eval_kinematics(context).frame)

    def _calc_jacob(self, context, output):
        output.SetFromVector(self._eval_kinematics(context).jacob)
