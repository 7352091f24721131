"""elbow: the 7-axis arm's elbow swivel (arm angle) as a task."""

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from pa10drake.pa10 import NUM_JOINTS, VELOCITY_LIMITS, MakePa10Plant

# Points on the S2, E1 and W1 axes: the bodies those joints move.
_ELBOW_BODY = "link4"
_WRIST_BODY = "link6"
_SHOULDER = np.array([0.0, 0.0, 0.317])
_STEP = 1e-6  # rad, for the gradient by central differences


def _swivel_angle(plant, plant_context, elbow, wrist):
    """The arm angle ψ: the elbow's angle about the shoulder→wrist axis,
    zero when the elbow lies in the vertical plane through that axis (on
    the side of the base's +z)."""
    e = elbow.CalcPoseInWorld(plant_context).translation() - _SHOULDER
    w = wrist.CalcPoseInWorld(plant_context).translation() - _SHOULDER
    u = w / np.linalg.norm(w)
    reference = np.array([0.0, 0.0, 1.0]) - u[2] * u
    if np.linalg.norm(reference) < 1e-6:  # the axis vertical: use +x
        reference = np.array([1.0, 0.0, 0.0]) - u[0] * u
    reference /= np.linalg.norm(reference)
    e_perp = e - (e @ u) * u
    return np.arctan2(u @ np.cross(reference, e_perp), reference @ e_perp)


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
    least-norm joint velocity g (ψ̇_ref + gain (ψ_ref − ψ)) / |g|², g = ∂ψ/∂q,
    scaled into the speed limits. Fed through j_jacob to the mixer's joint
    rows with jinv's strict priority, only its null-space part (the arm's
    self-motion) acts: the elbow swings while the hand holds still.
    """

    def __init__(self, *, center, amplitude=np.deg2rad(45.0), period=8.0,
                 gain=2.0):
        super().__init__()
        self.set_name("elbow")
        if not (period > 0 and gain > 0 and np.isfinite(amplitude)):
            raise ValueError("elbow: period and gain must be > 0 and the "
                             "amplitude finite")
        self._center = float(center)
        self._amplitude = float(amplitude)
        self._omega = 2 * np.pi / float(period)
        self._gain = float(gain)
        self._plant = plant = MakePa10Plant()
        self._elbow = self._plant.GetBodyByName(_ELBOW_BODY).body_frame()
        self._wrist = self._plant.GetBodyByName(_WRIST_BODY).body_frame()
        self._th = self.DeclareVectorInputPort("th", NUM_JOINTS)
        # Neither the CacheEntry nor a callable referring to self is kept:
        # either would keep this system alive forever (see
        # WeakValueProducer); the index is.
        self._scratch_index = self.DeclareCacheEntry(
            description="plant context for the arm angle",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(
                    [plant.CreateDefaultContext()]),
                calc=lambda context, value: None),
            prerequisites_of_calc={self.nothing_ticket()}).cache_index()
        self._vel = self.DeclareVectorOutputPort(
            "vel", NUM_JOINTS, self._calc_vel,
            prerequisites_of_calc={
                self.input_port_ticket(self._th.get_index()),
                self.time_ticket()})
        self._swivel = self.DeclareVectorOutputPort(
            "swivel", 1, self._calc_swivel,
            prerequisites_of_calc={
                self.input_port_ticket(self._th.get_index())})

    @staticmethod
    def SwivelAngle(q) -> float:
        """ψ(q) for joint angles ``q`` (rad)."""
        plant = MakePa10Plant()
        context = plant.CreateDefaultContext()
        plant.SetPositions(context, q)
        return float(_swivel_angle(
            plant, context, plant.GetBodyByName(_ELBOW_BODY).body_frame(),
            plant.GetBodyByName(_WRIST_BODY).body_frame()))

    def reference(self, t) -> float:
        return self._center + self._amplitude * np.sin(self._omega * t)

    def _angle(self, plant_context, q):
        self._plant.SetPositions(plant_context, q)
        return _swivel_angle(self._plant, plant_context, self._elbow,
                             self._wrist)

    def _calc_swivel(self, context, output):
        plant_context = self.get_cache_entry(self._scratch_index).Eval(context)[0]
        output.SetAtIndex(0, self._angle(plant_context, self._th.Eval(context)))

    def _calc_vel(self, context, output):
        plant_context = self.get_cache_entry(self._scratch_index).Eval(context)[0]
        q = self._th.Eval(context)
        psi = self._angle(plant_context, q)
        g = np.zeros(NUM_JOINTS)
        for i in range(NUM_JOINTS):
            dq = np.zeros(NUM_JOINTS)
            dq[i] = _STEP
            g[i] = np.angle(np.exp(1j * (
                self._angle(plant_context, q + dq)
                - self._angle(plant_context, q - dq)))) / (2 * _STEP)
        t = context.get_time()
        error = np.angle(np.exp(1j * (self.reference(t) - psi)))
        rate = (self._amplitude * self._omega * np.cos(self._omega * t)
                + self._gain * error)
        norm_sq = g @ g
        v = g * (rate / norm_sq) if norm_sq > 1e-12 else np.zeros(NUM_JOINTS)
        ratio = (np.abs(v) / VELOCITY_LIMITS).max()
        output.SetFromVector(v / ratio if ratio > 1.0 else v)
