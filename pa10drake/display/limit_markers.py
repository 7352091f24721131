"""What holds the arm back, drawn on it in Meshcat: joints at their position
or speed limit, and on the real arm the driver's state."""

import numpy as np

from pydrake.geometry import Capsule, Cylinder, Rgba, Sphere
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import LeafSystem

from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.pa10 import (
    BASE_FRAME_NAME, JOINT_NAMES, NUM_JOINTS, POSITION_LIMITS,
    VELOCITY_LIMITS)
from pa10drake.rmrc.cache import (
    DeclarePlantContextScratch, ScratchPlantContext)

# A joint within this of the bound it is held to counts as at its limit
# (jinv with joint limits approaches limit − margin exponentially).
LIMIT_TOLERANCE = np.deg2rad(0.1)
# A command within this fraction of a speed limit runs at it (jinv scales
# the whole command until the fastest joint is exactly at its limit).
SPEED_TOLERANCE = 1e-6
BAND_CLEARANCE = 0.02  # m beyond the housing's collision shape
BAND_LENGTH = 0.07  # m along the joint axis

FREE, SPEED_LIMITED, AT_LIMIT = 0, 1, 2
JOINT_COLOURS = {SPEED_LIMITED: Rgba(1.0, 0.65, 0.0, 0.85),
                 AT_LIMIT: Rgba(0.9, 0.05, 0.05, 0.85)}
# The driver's state, as driver_state reads: [fresh, state, fault_code].
DRIVER_OFF, DRIVER_RUNNING, DRIVER_STOPPING, DRIVER_REFUSING = range(4)
DRIVER_COLOURS = {DRIVER_OFF: Rgba(0.5, 0.5, 0.5, 0.8),
                  DRIVER_RUNNING: Rgba(0.1, 0.75, 0.2, 0.8),
                  DRIVER_STOPPING: Rgba(1.0, 0.65, 0.0, 0.8),
                  DRIVER_REFUSING: Rgba(0.9, 0.05, 0.05, 0.8)}


def JointStates(th, vel, held_margin=0.0) -> np.ndarray:
    """Per joint AT_LIMIT (|th| within LIMIT_TOLERANCE of its limit less
    ``held_margin``), else SPEED_LIMITED (|vel| at its speed limit), else
    FREE."""
    th, vel = np.abs(th), np.abs(vel)
    states = np.full(NUM_JOINTS, FREE)
    states[vel >= VELOCITY_LIMITS * (1 - SPEED_TOLERANCE)] = SPEED_LIMITED
    states[th >= POSITION_LIMITS - held_margin - LIMIT_TOLERANCE] = AT_LIMIT
    return states


def DriverState(driver_state) -> int:
    """DRIVER_OFF (no fresh status, or a driver waiting or idle),
    DRIVER_RUNNING, DRIVER_STOPPING, or DRIVER_REFUSING (it refused the last
    command or latched a fault) from [fresh, state, fault_code]."""
    fresh, state, fault = driver_state
    if not fresh:
        return DRIVER_OFF
    if fault != lcmt_pa10_status.FAULT_NONE or (
            state == lcmt_pa10_status.FAULT):
        return DRIVER_REFUSING
    if state == lcmt_pa10_status.STOPPING:
        return DRIVER_STOPPING
    if state == lcmt_pa10_status.RUNNING:
        return DRIVER_RUNNING
    return DRIVER_OFF


class LimitMarkers(LeafSystem):
    """Bands on the arm where a limit holds it back.

    .. pydrake_system::

        name: limit_markers
        input_ports:
        - th
        - vel (optional)
        - driver_state (optional)

    Around each joint's axis, at its housing, a band (``prefix``/limits/S1
    .. W2): hidden while the joint is free, amber while its command ``vel``
    (7, rad/s: what reaches the arm) runs at its speed limit (the speed
    limits scaled the command down to it), red while ``th`` (7, rad) holds
    it at its position limit (less ``held_margin``, rad: jinv's joint-limit
    margin when it keeps to them). With ``driver_state`` ([fresh, state,
    fault_code] from pa10vel) connected, a ring around the base
    (``prefix``/limits/driver) shows the driver: green running a session,
    amber stopping, red refusing commands (the last one refused, or a
    latched fault), grey not running (no fresh status, waiting or idle).
    Drawn in a periodic publish event; a band's colour is sent only when its
    state changes. ``plant`` is the PA10 of the display's model and
    ``inspector`` its SceneGraph's model inspector (for the housings' sizes).
    """

    def __init__(self, meshcat, plant, inspector, *, prefix="pa10disp",
                 held_margin=0.0, publish_period=1 / 32):
        super().__init__()
        self.set_name("limit_markers")
        self._meshcat = meshcat
        self._path = f"{prefix}/limits"
        self._plant = plant
        self._held_margin = float(held_margin)
        self._th = self.DeclareVectorInputPort("th", NUM_JOINTS)
        self._vel = self.DeclareVectorInputPort("vel", NUM_JOINTS)
        self._driver = self.DeclareVectorInputPort("driver_state", 3)
        # Per joint: its child frame's index and the band's pose in it (the
        # band's axis, z, along the joint's).
        self._bands = []
        for name in JOINT_NAMES:
            joint = plant.GetJointByName(name)
            radius = _housing_radius(plant, inspector, joint.child_body())
            meshcat.SetObject(f"{self._path}/{name}", Cylinder(
                radius + BAND_CLEARANCE, BAND_LENGTH),
                JOINT_COLOURS[AT_LIMIT])
            self._bands.append((joint.frame_on_child().index(), RigidTransform(
                RotationMatrix.MakeFromOneVector(joint.revolute_axis(), 2))))
        self._base_index = plant.GetFrameByName(BASE_FRAME_NAME).index()
        base_radius = _housing_radius(
            plant, inspector, plant.GetBodyByName(BASE_FRAME_NAME))
        meshcat.SetObject(f"{self._path}/driver", Cylinder(
            base_radius + 2 * BAND_CLEARANCE, BAND_LENGTH / 2),
            DRIVER_COLOURS[DRIVER_OFF])
        meshcat.SetProperty(self._path, "visible", True)
        for name in [*JOINT_NAMES, "driver"]:
            meshcat.SetProperty(f"{self._path}/{name}", "visible", False)
        # Per path the state last drawn: drawing scratch, like the trail of
        # Pa10Markers (there is one Meshcat whatever the Context).
        self._shown = {}
        self._scratch_index = DeclarePlantContextScratch(
            self, plant, "plant context for the bands' poses")
        self.DeclarePeriodicPublishEvent(publish_period, 0.0, self._draw)
        self.DeclareInitializationPublishEvent(self._start)

    def _start(self, context):
        self._shown = {}
        self._draw(context)

    def _draw(self, context):
        t = context.get_time()
        plant = self._plant
        plant_context = ScratchPlantContext(self, self._scratch_index,
                                            context)
        th = self._th.Eval(context)
        plant.SetPositions(plant_context, th)
        vel = (self._vel.Eval(context) if self._vel.HasValue(context)
               else np.zeros(NUM_JOINTS))
        states = JointStates(th, vel, self._held_margin)
        for name, state, (frame_index, X_MB) in zip(JOINT_NAMES, states,
                                                    self._bands):
            path = f"{self._path}/{name}"
            if state != FREE:
                self._meshcat.SetTransform(path, plant.get_frame(
                    frame_index).CalcPoseInWorld(plant_context) @ X_MB, t)
            self._show(path, state, JOINT_COLOURS, t)
        path = f"{self._path}/driver"
        if self._driver.HasValue(context):
            self._meshcat.SetTransform(path, plant.get_frame(
                self._base_index).CalcPoseInWorld(plant_context), t)
            self._show(path, DriverState(self._driver.Eval(context)),
                       DRIVER_COLOURS, t)
        else:
            self._show(path, None, DRIVER_COLOURS, t)

    def _show(self, path, state, colours, t):
        """Shows ``path`` in the colour of ``state`` (hidden for a state
        without one), sending only changes."""
        if self._shown.get(path, "unsent") == state:
            return
        self._shown[path] = state
        colour = colours.get(state)
        self._meshcat.SetProperty(path, "visible", colour is not None, t)
        if colour is not None:
            self._meshcat.SetProperty(
                path, "color", [colour.r(), colour.g(), colour.b(),
                                colour.a()], t)


def _housing_radius(plant, inspector, body) -> float:
    """The largest radius among the body's capsules, cylinders and spheres
    (its collision shapes), 0.05 m without any."""
    radii = [0.05]
    for geometry in plant.GetCollisionGeometriesForBody(body):
        shape = inspector.GetShape(geometry)
        if isinstance(shape, (Capsule, Cylinder, Sphere)):
            radii.append(shape.radius())
    return max(radii)
