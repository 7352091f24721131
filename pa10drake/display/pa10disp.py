"""pa10disp: the PA10 drawn in Meshcat."""

from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from pa10drake.frames import IDENTITY_FRAME, transform_from_frame
from pa10drake.pa10 import BASE_FRAME_NAME, MakePa10Model
from pa10drake.display.markers import Pa10Markers
from pa10drake.rmrc.forward_kinematics import ForwardKinematics
from pa10drake.display.limit_markers import LimitMarkers


class Pa10Display(Diagram):
    """The PA10 in Meshcat, posed by joint angles, with target and tool
    frames and a trail of the tool point.

    .. pydrake_system::

        name: pa10disp
        input_ports:
        - th
        - vel (optional)
        - target (optional)
        - closest_pair (optional)
        - driver_state (optional)
        - query_object (with a shared model)

    ``th`` (7, rad) poses a PA10 drawn by Drake's MeshcatVisualizer in
    ``meshcat`` (any Meshcat the caller owns), base at ``base_in_world``.
    By default the display holds a PA10 model of its own (MultibodyPlant
    and SceneGraph). With ``model`` (a Pa10Model welded at
    ``base_in_world``, the diagram's shared one) the SceneGraph is the
    diagram's: it is posed outside, and ``query_object`` takes its query
    output; ``th`` then only places the tool's marks. ``target`` (12, world
    frame, mm) is drawn as a triad when connected; ``closest_pair`` (7, mm;
    the collision guard's, with its ``safety_distance`` and
    ``influence_distance``) as a line between the nearest points while
    within the influence distance (see Pa10Markers). The tool frame
    (``tool`` in the flange frame) is drawn as a triad and its point leaves
    a fading trail. ``vel`` (7, rad/s, the command reaching the arm) and
    ``driver_state`` (pa10vel's) go to LimitMarkers: bands on the joints
    held at a position limit (less ``held_margin``) or running at a speed
    limit, a ring at the base for the driver's state. With ``workspace``
    (a station.Workspace) a target out of reach is marked red.
    """

    def __init__(self, meshcat, *, base_in_world=IDENTITY_FRAME,
                 tool=IDENTITY_FRAME, prefix="pa10disp",
                 publish_period=1 / 64, model=None, safety_distance=20.0,
                 influence_distance=100.0, held_margin=0.0, workspace=None):
        super().__init__()
        builder = DiagramBuilder()
        X_WB = transform_from_frame(base_in_world, "pa10disp base_in_world")
        params = MeshcatVisualizerParams()
        params.role = Role.kIllustration
        params.prefix = f"{prefix}/arm"
        params.publish_period = publish_period
        visualizer = builder.AddNamedSystem(
            "visualizer", MeshcatVisualizer(meshcat, params))
        if model is None:
            model = MakePa10Model(base_in_world=X_WB)
            # The plant only turns joint angles into geometry poses; it is
            # not part of the diagram, so it adds no state to step.
            scene_graph = builder.AddSystem(model.scene_graph)
            to_pose = builder.AddNamedSystem(
                "to_pose", MultibodyPositionToGeometryPose(model.plant))
            builder.Connect(to_pose.get_output_port(),
                            scene_graph.get_source_pose_port(
                                model.plant.get_source_id()))
            builder.Connect(scene_graph.get_query_output_port(),
                            visualizer.query_object_input_port())
            th = builder.ExportInput(to_pose.get_input_port(), "th")
        else:
            model_base = model.plant.GetFrameByName(
                BASE_FRAME_NAME).CalcPoseInWorld(
                    model.plant.CreateDefaultContext())
            if not model_base.IsNearlyEqualTo(X_WB, 1e-9):
                raise ValueError("pa10disp: the model's base is not at "
                                 "base_in_world")
            builder.ExportInput(visualizer.query_object_input_port(),
                                "query_object")
            th = None
        fk = builder.AddNamedSystem("tool_fk", ForwardKinematics(
            model.plant, tool=tool))
        markers = builder.AddSystem(Pa10Markers(
            meshcat, base_in_world=base_in_world, prefix=prefix,
            publish_period=2 * publish_period,
            safety_distance=safety_distance,
            influence_distance=influence_distance, workspace=workspace))
        builder.Connect(fk.GetOutputPort("frame"),
                        markers.GetInputPort("tool_frame"))
        if th is None:
            builder.ExportInput(fk.GetInputPort("th"), "th")
        else:
            builder.ConnectInput(th, fk.GetInputPort("th"))
        limits = builder.AddSystem(LimitMarkers(
            meshcat, model.plant, model.scene_graph.model_inspector(),
            prefix=prefix, held_margin=held_margin,
            publish_period=2 * publish_period))
        builder.ConnectInput("th", limits.GetInputPort("th"))
        builder.ExportInput(limits.GetInputPort("vel"), "vel")
        builder.ExportInput(limits.GetInputPort("driver_state"),
                            "driver_state")
        builder.ExportInput(markers.GetInputPort("target"), "target")
        builder.ExportInput(markers.GetInputPort("closest_pair"),
                            "closest_pair")
        builder.BuildInto(self)
        self.set_name("pa10disp")
