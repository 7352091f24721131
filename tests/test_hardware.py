"""pa10vel and the hardware diagram, in-process on memq:// against the real
driver core with its emulator; the two diagrams compared."""

import msgpack
import numpy as np
import pytest

from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from emulated_driver import AddEmulatedDriver, HardwareWithEmulatedDriver
from pa10drake.frames import frame_from_transform
from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.pa10 import VELOCITY_LIMITS
from pa10drake.scenario import LoadScenario
from pa10drake.station import BuildRmrcDiagram, MakeRmrcDiagram
from pa10drake.systems import Pa10Hardware

Q0 = np.deg2rad([0, 30, 0, 90, 0, 60, 0])


def hardware_with_driver(vel=None):
    """pa10vel (and a constant vel source) beside an emulated driver."""
    from pydrake.systems.primitives import ConstantVectorSource
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    hardware = builder.AddSystem(Pa10Hardware(lcm=lcm, wait_timeout=1.0))
    # After pa10vel subscribed: memq:// delivers only to subscribers.
    driver = AddEmulatedDriver(builder, lcm, Q0)
    source = builder.AddSystem(ConstantVectorSource(
        np.zeros(7) if vel is None else vel))
    builder.Connect(source.get_output_port(), hardware.GetInputPort("vel"))
    return builder.Build(), driver, hardware, source


def test_ports_and_name():
    hardware = Pa10Hardware(lcm=DrakeLcm("memq://"))
    assert hardware.get_name() == "pa10vel"
    assert hardware.GetInputPort("vel").size() == 7
    assert hardware.GetOutputPort("th").size() == 7


def test_waits_for_the_first_status_and_says_so():
    builder = DiagramBuilder()
    builder.AddSystem(Pa10Hardware(lcm=DrakeLcm("memq://"), wait_timeout=0.2))
    diagram = builder.Build()
    with pytest.raises(RuntimeError, match="PA10_STATUS"):
        Simulator(diagram).Initialize()


def test_session_starts_at_zero_then_moves_the_arm():
    vel = np.array([0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0])
    diagram, driver, hardware, _ = hardware_with_driver(vel)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(1.0)
    context = simulator.get_context()
    th = hardware.GetOutputPort("th").Eval(
        hardware.GetMyContextFromRoot(context))
    # Adopted (from a zero command), then E2 turned at 0.5 rad/s minus the
    # start-up and the servo's lag.
    assert driver.core.state == lcmt_pa10_status.RUNNING
    moved = th - Q0
    assert 0.4 < moved[4] < 0.5
    np.testing.assert_allclose(np.delete(moved, 4), 0.0, atol=1e-9)
    assert driver.statuses[-1].num_commands_rejected == 0


def test_velocities_beyond_the_driver_limits_are_scaled_and_flagged():
    vel = np.array([2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # S1 limit is 1
    diagram, driver, hardware, _ = hardware_with_driver(vel)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.5)
    context = hardware.GetMyContextFromRoot(simulator.get_context())
    assert hardware.GetOutputPort("scaled").Eval(context)[0] == 1.0
    requested = np.array([s.joint_velocity_requested
                          for s in driver.statuses[-100:]])
    assert np.all(np.abs(requested[:, 0]) <= VELOCITY_LIMITS[0] + 1e-12)
    np.testing.assert_allclose(requested[-1], [1.0, 0, 0, 0, 0, 0, 0])


def test_stale_status_sends_zero():
    vel = np.full(7, 0.2)
    diagram, driver, hardware, _ = hardware_with_driver(vel)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(0.3)
    context = hardware.GetMyContextFromRoot(simulator.get_context())
    assert hardware.GetOutputPort("ready").Eval(context)[0] == 1.0
    # The driver falls silent: its publish event stops reaching the LCM.
    driver._publish = lambda status: None
    simulator.AdvanceTo(0.4)
    assert hardware.GetOutputPort("ready").Eval(context)[0] == 0.0
    received = len(driver.commands)
    simulator.AdvanceTo(0.45)
    sent = driver.commands[received:]
    assert sent and all(not np.any(c.joint_velocity) for c in sent)


def test_hardware_diagram_reaches_a_waypoint_with_the_emulated_driver():
    scenario = LoadScenario("diagrams/hardware.yaml")
    scenario.target.poses = scenario.target.poses[:1]
    # The emulated driver runs beside the hardware diagram, stepped with it.
    simulator, build, driver = HardwareWithEmulatedDriver(scenario)
    simulator.AdvanceTo(8.0)
    context = simulator.get_context()  # loggers find their log from the root
    state = build.loggers["state"].FindLog(context).data()[0]
    assert state.max() == 1.0
    frame = build.loggers["frame"].FindLog(context).data()
    arrival = np.argmax(state > 0.5)
    target = frame_from_transform(scenario.target.poses[0].transform())
    assert np.linalg.norm(frame[9:, arrival] - target[9:]) <= 1.0
    commanded = np.array([s.joint_velocity_commanded for s in driver.statuses])
    assert np.all(np.abs(commanded) <= VELOCITY_LIMITS + 1e-12)
    assert driver.statuses[-1].num_commands_rejected == 0


def test_hardware_and_simulation_diagrams_differ_only_in_the_arm():
    def wiring(diagram):
        edges = set()
        for (dst, dst_port), (src, src_port) in diagram.connection_map().items():
            arm_port = {"th2": "th"}.get(
                src.get_output_port(src_port).get_name(),
                src.get_output_port(src_port).get_name())
            edges.add((src.get_name(), arm_port, dst.get_name(),
                       dst.get_input_port(dst_port).get_name()))
        return {s.get_name() for s in diagram.GetSystems()}, edges

    simulation = MakeRmrcDiagram(LoadScenario("diagrams/simulation.yaml"))
    hardware = MakeRmrcDiagram(LoadScenario("diagrams/hardware.yaml"),
                               lcm=DrakeLcm("memq://"))
    sim_names, sim_edges = wiring(simulation)
    hw_names, hw_edges = wiring(hardware)
    assert sim_names - {"vel_7dof"} == hw_names - {"pa10vel"}
    rename = {"vel_7dof": "pa10vel"}
    assert {(rename.get(a, a), p, rename.get(b, b), q)
            for a, p, b, q in sim_edges} == hw_edges


FIGURE_2_3 = {"move", "frm_ctrl", "coord_trans", "pa10fk", "tr_jacob",
              "mixer", "jinv", "j_jacob", "pa10vel",
              "joint_velocity"}  # the constant joint task, in slider's place


def test_hardware_diagram_without_meshcat_is_figure_2_3():
    # The specification's real-arm figure has neither vel_7dof nor pa10disp.
    # `meshcat: false` builds exactly it; with Meshcat pa10drake adds the
    # display of the measured angles (beyond the figure).
    # The collision guard (on by default) is beyond the figure too;
    # `collision: null` drops it.
    scenario = LoadScenario("diagrams/hardware.yaml")
    scenario.meshcat = False
    scenario.collision = None
    diagram = MakeRmrcDiagram(scenario, lcm=DrakeLcm("memq://"))
    assert {s.get_name() for s in diagram.GetSystems()} == FIGURE_2_3
    guarded = MakeRmrcDiagram(LoadScenario("diagrams/hardware.yaml"),
                              lcm=DrakeLcm("memq://"))
    assert {s.get_name() for s in guarded.GetSystems()} == FIGURE_2_3 | {
        "guard"}
    from pydrake.geometry import Meshcat
    shown = MakeRmrcDiagram(LoadScenario("diagrams/hardware.yaml"), Meshcat(),
                            lcm=DrakeLcm("memq://"))
    # The display draws the model's SceneGraph, posed from the angles.
    assert {s.get_name() for s in shown.GetSystems()} == FIGURE_2_3 | {
        "guard", "scene_graph", "arm_geometry", "pa10disp"}


def test_the_page_shows_the_drivers_state_at_the_base():
    # The ring at the base: green while the driver runs our session, red
    # while it refuses a command (one not finite, injected on the wire),
    # green again after; the words say so, once each.
    import io
    from pydrake.geometry import Meshcat
    from pa10drake.station import ReachableWorkspace
    from pa10drake.status import ArmStatus
    from pa10drake.driver.driver import COMMAND_CHANNEL
    from pa10drake.lcmtypes import lcmt_pa10_command
    from pa10drake.display.limit_markers import (
        DRIVER_COLOURS, DRIVER_REFUSING, DRIVER_RUNNING)
    meshcat = Meshcat()
    scenario = LoadScenario("diagrams/hardware.yaml")
    lcm = DrakeLcm("memq://")
    build = BuildRmrcDiagram(scenario, meshcat, lcm=lcm)
    diagram = build.diagram
    builder = DiagramBuilder()
    builder.AddSystem(diagram)
    AddEmulatedDriver(builder, lcm, scenario.initial_positions())
    simulator = Simulator(builder.Build())
    words = io.StringIO()
    status = ArmStatus(build, simulator.get_context(), scenario,
                       ReachableWorkspace(scenario), out=words)
    simulator.AdvanceTo(0.5)
    status.check(0.5)

    def ring():
        path = "pa10disp/limits/driver"
        visible = msgpack.unpackb(meshcat._GetPackedProperty(
            path, "visible"))["value"]
        return visible, msgpack.unpackb(meshcat._GetPackedProperty(
            path, "color"))["value"]

    def colour(state):
        c = DRIVER_COLOURS[state]
        return pytest.approx([c.r(), c.g(), c.b(), c.a()])

    assert ring() == (True, colour(DRIVER_RUNNING))
    bad = lcmt_pa10_command()
    bad.num_joints = 7
    bad.joint_velocity = [float("nan")] * 7
    bad.seq, bad.session_id = 1, 12345
    lcm.Publish(COMMAND_CHANNEL, bad.encode())
    seen = []
    for k in range(1, 41):
        simulator.AdvanceTo(0.5 + 0.005 * k)
        status.check(0.5 + 0.005 * k)
        seen.append(ring()[1])
    assert colour(DRIVER_REFUSING) in seen, seen
    simulator.AdvanceTo(1.0)
    status.check(1.0)
    assert ring() == (True, colour(DRIVER_RUNNING))
    lines = words.getvalue().splitlines()
    refused = "the driver refuses commands: rejected not finite"
    assert [line.split(": ", 1)[1] for line in lines] == [
        refused, f"over: {refused}"], lines
