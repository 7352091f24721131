"""elbow: the 7-axis arm's elbow swivel (arm angle) as a task."""

import numpy as np

from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from pa10drake.pa10 import (
    BASE_FRAME_NAME, NUM_JOINTS, VELOCITY_LIMITS, MakePa10Plant)
from pa10drake.rmrc.cache import (
    DeclarePlantContextScratch, ScratchPlantContext)

# Points on the S2, E1 and W1 axes: the origins of the bodies those joints
# move; the shoulder point is fixed in the base frame (m).
_ELBOW_BODY = "link4"
_WRIST_BODY = "link6"
_SHOULDER = np.array([0.0, 0.0, 0.317])
_UP = np.array([0.0, 0.0, 1.0])
_FORWARD = np.array([1.0, 0.0, 0.0])


def _swivel_and_gradient(e, w):
    """The arm angle ψ of the elbow point ``e`` about the shoulder→wrist
    axis (both relative to the shoulder, base frame) and ∂ψ/∂e, ∂ψ/∂w.

    ψ = atan2(e·b, e·r): r is the base's +z (or +x when the axis is
    vertical) made perpendicular to the axis u = w/|w|, b = u × r; so ψ is
    zero when the elbow lies in the vertical plane through the axis."""
    w_norm = np.linalg.norm(w)
    u = w / w_norm
    a = _UP
    m = a - (a @ u) * u
    if np.linalg.norm(m) < 1e-6:  # the axis vertical: use +x
        a = _FORWARD
        m = a - (a @ u) * u
    m_norm = np.linalg.norm(m)
    r = m / m_norm
    b = np.cross(u, r)
    s, c = e @ b, e @ r
    psi = np.arctan2(s, c)
    norm_sq = s * s + c * c
    dpsi_de = (c * b - s * r) / norm_sq
    # r(u) and b(u) = u × r(u), chained to u(w).
    dm_du = -((a @ u) * np.eye(3) + np.outer(u, a))
    dr_du = (np.eye(3) - np.outer(r, r)) @ dm_du / m_norm
    db_du = -_skew(r) + _skew(u) @ dr_du
    dpsi_du = (c * (e @ db_du) - s * (e @ dr_du)) / norm_sq
    du_dw = (np.eye(3) - np.outer(u, u)) / w_norm
    return psi, dpsi_de, dpsi_du @ du_dw


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]],
                     [-v[1], v[0], 0.0]])


class ElbowSwivel(LeafSystem):
    """Joint velocities that swing the elbow about the shoulder–wrist axis.

    .. pydrake_system::

        name: elbow
        input_ports:
        - th
        output_ports:
        - vel
        - swivel

    ``swivel`` is the arm angle ψ(th) (rad). The reference swings as
    ψ_ref(t) = ψ_center + amplitude · sin(2π t / period); ``vel`` is the
    least-norm joint velocity g (ψ̇_ref + gain (ψ_ref − ψ)) / |g|², g = ∂ψ/∂q
    (from the elbow's and wrist's translational Jacobians), scaled into the
    speed limits. Fed through j_jacob to the mixer's joint rows with jinv's
    strict priority, only its null-space part (the arm's self-motion) acts:
    the elbow swings while the hand holds still. ``plant`` (e.g. a
    Pa10Model's) defaults to a PA10 of its own. ψ_center is discrete
    state: ``center``, or with ``center=None`` ψ(th) when the simulation
    is initialized (on the real arm, where the driver reports it), so the
    swing starts from the arm's posture.
    """

    def __init__(self, *, center=None, amplitude=np.deg2rad(45.0),
                 period=8.0, gain=2.0, plant=None):
        super().__init__()
        self.set_name("elbow")
        if not (period > 0 and gain > 0 and np.isfinite(amplitude)):
            raise ValueError("elbow: period and gain must be > 0 and the "
                             "amplitude finite")
        self._center_index = self.DeclareDiscreteState(BasicVector(
            [0.0 if center is None else float(center)]))
        self._amplitude = float(amplitude)
        self._omega = 2 * np.pi / float(period)
        self._gain = float(gain)
        self._plant = plant = plant if plant is not None else MakePa10Plant()
        # Frame indices, not Frames (see pa10fk: a Frame held here would keep
        # a plant that is in the diagram, and so the diagram, alive).
        self._frame_indices = [
            plant.GetFrameByName(BASE_FRAME_NAME).index(),
            plant.GetBodyByName(_ELBOW_BODY).body_frame().index(),
            plant.GetBodyByName(_WRIST_BODY).body_frame().index()]
        self._th = self.DeclareVectorInputPort("th", NUM_JOINTS)
        if center is None:
            self.DeclareInitializationDiscreteUpdateEvent(self._start_here)
        # Neither the CacheEntry nor a callable referring to self is kept:
        # either would keep this system alive forever (see
        # WeakValueProducer); the index is.
        self._scratch_index = DeclarePlantContextScratch(
            self, plant, "plant context for the arm angle")
        self._vel = self.DeclareVectorOutputPort(
            "vel", NUM_JOINTS, self._calc_vel,
            prerequisites_of_calc={
                self.input_port_ticket(self._th.get_index()),
                self.time_ticket(), self.xd_ticket()})
        self._swivel = self.DeclareVectorOutputPort(
            "swivel", 1, self._calc_swivel,
            prerequisites_of_calc={
                self.input_port_ticket(self._th.get_index())})

    @staticmethod
    def SwivelAngle(q, plant=None) -> float:
        """ψ(q) for joint angles ``q`` (rad), on ``plant`` (default: a PA10
        of its own)."""
        plant = plant if plant is not None else MakePa10Plant()
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q)
        base = plant.GetFrameByName(BASE_FRAME_NAME)
        e, w = (plant.GetBodyByName(body).body_frame().CalcPose(
            context, base).translation() - _SHOULDER
            for body in (_ELBOW_BODY, _WRIST_BODY))
        return float(_swivel_and_gradient(e, w)[0])

    def reference(self, context) -> float:
        """ψ_ref (rad) at the time of ``context``."""
        center = context.get_discrete_state(self._center_index)[0]
        return center + self._amplitude * np.sin(
            self._omega * context.get_time())

    def _start_here(self, context, discrete_state):
        _, _, e, w = self._points(context)
        discrete_state.get_mutable_vector(self._center_index).SetAtIndex(
            0, _swivel_and_gradient(e, w)[0])
        return EventStatus.Succeeded()

    def _points(self, context):
        """The plant Context at th, the base, elbow and wrist frames, and the
        elbow and wrist points relative to the shoulder (base frame, m)."""
        plant_context = ScratchPlantContext(self, self._scratch_index,
                                            context)
        self._plant.SetPositions(plant_context, self._th.Eval(context))
        base, elbow, wrist = frames = [self._plant.get_frame(index)
                                       for index in self._frame_indices]
        e, w = (frame.CalcPose(plant_context, base).translation()
                - _SHOULDER for frame in (elbow, wrist))
        return plant_context, frames, e, w

    def _calc_swivel(self, context, output):
        _, _, e, w = self._points(context)
        output.SetAtIndex(0, _swivel_and_gradient(e, w)[0])

    def _calc_vel(self, context, output):
        plant_context, (base, elbow, wrist), e, w = self._points(context)
        psi, dpsi_de, dpsi_dw = _swivel_and_gradient(e, w)
        J_e, J_w = (self._plant.CalcJacobianTranslationalVelocity(
            plant_context, JacobianWrtVariable.kV, frame, np.zeros(3),
            base, base) for frame in (elbow, wrist))
        g = dpsi_de @ J_e + dpsi_dw @ J_w
        t = context.get_time()
        error = np.angle(np.exp(1j * (self.reference(context) - psi)))
        rate = (self._amplitude * self._omega * np.cos(self._omega * t)
                + self._gain * error)
        norm_sq = g @ g
        v = g * (rate / norm_sq) if norm_sq > 1e-12 else np.zeros(NUM_JOINTS)
        ratio = (np.abs(v) / VELOCITY_LIMITS).max()
        output.SetFromVector(v / ratio if ratio > 1.0 else v)
