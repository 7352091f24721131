"""pa10disp: the PA10 drawn in Meshcat."""

from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, Role
from pydrake.geometry import SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.rendering import MultibodyPositionToGeometryPose

from pa10drake.frames import IDENTITY_FRAME, transform_from_frame
from pa10drake.pa10 import AddPa10
from pa10drake.systems.display_markers import Pa10Markers
from pa10drake.systems.forward_kinematics import ForwardKinematics


class Pa10Display(Diagram):
    """The PA10 in Meshcat, posed by joint angles, with target and tool
    frames and a trail of the tool point.

    .. pydrake_system::

        name: pa10disp
        input_ports:
        - th
        - target (optional)

    ``th`` (7, rad) poses a PA10 model (its own MultibodyPlant and
    SceneGraph, base at ``base_in_world``) drawn by Drake's
    MeshcatVisualizer in ``meshcat`` (any Meshcat the caller owns).
    ``target`` (12, world frame, mm) is drawn as a triad when connected. The
    tool frame (``tool`` in the flange frame) is drawn as a triad and its
    point leaves a fading trail.
    """

    def __init__(self, meshcat, *, base_in_world=IDENTITY_FRAME,
                 tool=IDENTITY_FRAME, prefix="pa10disp",
                 publish_period=1 / 64):
        super().__init__()
        builder = DiagramBuilder()
        scene_graph = builder.AddSystem(SceneGraph())
        # The plant only turns joint angles into geometry poses; it is not
        # part of the diagram, so it adds no state to integrate.
        self._plant = MultibodyPlant(time_step=0.0)
        self._plant.RegisterAsSourceForSceneGraph(scene_graph)
        AddPa10(self._plant, X_WB=transform_from_frame(base_in_world))
        self._plant.Finalize()
        to_pose = builder.AddNamedSystem(
            "to_pose", MultibodyPositionToGeometryPose(self._plant))
        builder.Connect(to_pose.get_output_port(),
                        scene_graph.get_source_pose_port(
                            self._plant.get_source_id()))
        params = MeshcatVisualizerParams()
        params.role = Role.kIllustration
        params.prefix = f"{prefix}/arm"
        params.publish_period = publish_period
        MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, params)
        fk = builder.AddNamedSystem("tool_fk", ForwardKinematics(tool=tool))
        markers = builder.AddSystem(Pa10Markers(
            meshcat, base_in_world=base_in_world, prefix=prefix,
            publish_period=2 * publish_period))
        builder.Connect(fk.GetOutputPort("frame"),
                        markers.GetInputPort("tool_frame"))
        th = builder.ExportInput(to_pose.get_input_port(), "th")
        builder.ConnectInput(th, fk.GetInputPort("th"))
        builder.ExportInput(markers.GetInputPort("target"), "target")
        builder.BuildInto(self)
        self.set_name("pa10disp")
