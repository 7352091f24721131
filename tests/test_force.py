"""The wrist force/torque sensor and the force loop (sensor feedback onto
the resolved rates): the dynamic arm with Drake's contact, scripted pushes,
the conditioning, the admittance, the protective stop."""

import numpy as np
import pytest

from drake import lcmt_force_torque
from pydrake.lcm import DrakeLcm
from pydrake.math import RollPitchYaw
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem, LcmSubscriberSystem
from pydrake.systems.primitives import ConstantVectorSource

from pa10drake.frames import frame_from_transform
from pa10drake.pa10 import TOOL_BODY_NAME
from pa10drake.scenario import LoadScenario, Pose, Waypoints
from pa10drake.station import (
    BuildRmrcDiagram, MakeModel, MakeRmrcDiagram, StartHandFrame)
from pa10drake.systems import (
    AdmittanceController, CollisionGuard, ForceTorqueReceiver, JacobianInverse,
    Mixer, ProtectiveStop, TaskFrameRotation, WrenchConditioner)
from pa10drake.rmrc.jacobian_inverse import (
    DIAGNOSTICS_NAMES, default_row_scale)
from pa10drake.force.wrench_conditioner import NOT_FINITE, OK, STALE

# A start with the tool point 12 mm above the default table's top
# (z = 100 mm), pointing down.
NEAR_TABLE_DEG = [0, 45, 0, 100, 0, 35, 0]
TOUCHABLE_TABLE = ("obstacles: [{name: table, shape: !Box {size_mm: "
                   "[1600, 1400, 50]}, pose: {xyz_mm: [700, 300, 75]}, "
                   "touch: true}]")


def GravityWrench(mass, com, R_WS) -> np.ndarray:
    """The reference the compiled tool weight is checked against, written
    out in numpy: a tool of ``mass`` (kg), its centre of gravity at ``com``
    (m, sensor frame), on a sensor turned R_WS in the world, under Drake's
    default gravity: [F_S, com × F_S] in the sensor frame."""
    F_S = R_WS.T @ (mass * np.array([0.0, 0.0, -9.81]))
    return np.concatenate([F_S, np.cross(com, F_S)])


def hold_start_pose(scenario):
    """The target: the hand's start pose (the axes the force loop leaves to
    the trajectory hold still)."""
    X = StartHandFrame(scenario)
    scenario.target = Waypoints(poses=[Pose(
        xyz_mm=list(X.translation() * 1000.0),
        rpy_deg=list(np.rad2deg(RollPitchYaw(X.rotation()).vector())))])
    return scenario


def run(scenario, duration=None):
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.AdvanceTo(duration if duration is not None
                        else scenario.duration)
    return build, simulator, build.LogArrays(simulator.get_context())


def guiding(text):
    return hold_start_pose(LoadScenario(text="{arm: !DynamicArm {}, "
                                        "meshcat: false, " + text + "}"))


def test_admittance_step_response_matches_the_mass_damper_spring_model():
    # 10 N along world x on the (massless) tool from t = 0.5 s: the loop's
    # hand velocity rises to F/D = 100 mm/s with time constant M/D = 0.2 s.
    push = "pushes: [{t0_s: 0.5, duration_s: 2.0, force_n: [10, 0, 0]}]"
    _, _, log = run(guiding(
        "force_task: !HandGuiding {mass: [20, 20, 20, 0.05, 0.05, 0.05], "
        "damping: [100, 100, 100, 2, 2, 2]}, " + push), 2.5)
    t, v = log["t"], log["force_vel"][:, 0]
    steady = v[(t > 2.2) & (t < 2.5)].mean()
    assert steady == pytest.approx(100.0, rel=0.02)
    # The hand itself moves at that speed too (the servo only lags).
    x = log["frame"][:, 9]
    window = (t > 2.2) & (t < 2.5)
    hand_speed = np.polyfit(t[window], x[window], 1)[0]
    assert hand_speed == pytest.approx(100.0, rel=0.02)
    # v = v_ss (1 - exp(-(t - t0 - delay) / tau)): a line in log(v_ss - v).
    rising = (t > 0.55) & (t < 1.3)
    slope, _ = np.polyfit(t[rising], np.log(steady - v[rising]), 1)
    print(f"10 N, M 20, D 100: loop {steady:.2f} mm/s, hand "
          f"{hand_speed:.2f} mm/s, time constant {-1.0 / slope:.4f} s")
    assert -1.0 / slope == pytest.approx(0.2, rel=0.05)

    # With stiffness 500 N/m (critically damped), the hand settles F/K =
    # 20 mm from where the loop started, and returns once the push ends.
    _, _, log = run(guiding(
        "force_task: !HandGuiding {mass: [20, 20, 20, 0.05, 0.05, 0.05], "
        "stiffness: [500, 500, 500, 0, 0, 0], damping_ratio: null, "
        "damping: [200, 200, 200, 2, 2, 2]}, "
        "pushes: [{t0_s: 0.5, duration_s: 2.5, force_n: [10, 0, 0]}]"), 5.0)
    t, x = log["t"], log["frame"][:, 9]
    anchor = x[np.searchsorted(t, 0.3)]  # the loop starts at the tare
    pushed = x[(t > 2.8) & (t < 3.0)].mean() - anchor
    print(f"K 500: {pushed:.2f} mm, back to {abs(x[-1] - anchor):.2f} mm")
    assert pushed == pytest.approx(20.0, rel=0.02)
    assert abs(x[-1] - anchor) < 0.5


def test_gravity_compensation_of_a_1_kg_tool_through_its_orientations():
    # A 1 kg tool, its centre of gravity off the axis, a sensor bias; the
    # tare at rest at 0.3 s, then the hand turned through four orientations:
    # at rest in each the compensated reading is below 0.2 N (and 0.02
    # N·m) while the raw one moves by several newtons.
    scenario = LoadScenario(text=(
        "{arm: !DynamicArm {}, meshcat: false, collision: null, "
        "frm_ctrl: {k_pv: 0.25, tolerance: 2.0}, "
        "tool: {mass_kg: 1.0, com_mm: [10, -5, 60]}, "
        "force_sensor: {bias: [1.5, -2, 0.5, 0.05, -0.03, 0.02]}}"))
    start = StartHandFrame(scenario)
    p = list(start.translation() * 1000.0)
    turns = [[60, 0, 75], [0, 60, 75], [-50, -40, 120], [0, -70, 30]]
    scenario.target = Waypoints(  # held at the start for the tare
        poses=[Pose(xyz_mm=p, rpy_deg=rpy) for rpy in [[0, 0, 75]] + turns],
        dwell_time=0.6)
    build, simulator, log = run(scenario, 11.0)
    context = simulator.get_context()
    move = build.systems.move
    assert move.waypoint_index(move.GetMyContextFromRoot(context)) == \
        len(turns)
    conditioner = build.systems.force.conditioner
    bias = conditioner.get_bias(conditioner.GetMyContextFromRoot(context))
    np.testing.assert_allclose(bias, [1.5, -2, 0.5, 0.05, -0.03, 0.02],
                               atol=0.05)
    # At rest: arrived (state 1) 0.3 s ago and still there.
    arrived = log["state"] > 0.5
    rest = arrived & np.r_[np.zeros(300, bool), arrived[:-300]]
    R_TS = scenario.tool.transform().rotation().inverse().matrix()
    errors, raw = [], []
    for k in np.flatnonzero(rest)[::20]:
        R_WS = log["frame"][k, :9].reshape(3, 3) @ R_TS
        gravity = GravityWrench(1.0, np.array([0.010, -0.005, 0.060]), R_WS)
        errors.append(log["wrench_raw"][k] - bias - gravity)
        raw.append(log["wrench_raw"][k])
    errors, raw = np.array(errors), np.array(raw)
    print(f"1 kg tool at rest: compensated within "
          f"{np.linalg.norm(errors[:, :3], axis=1).max():.3f} N, "
          f"{np.linalg.norm(errors[:, 3:], axis=1).max():.4f} N·m (raw: "
          f"{np.ptp(raw[:, :3], axis=0).max():.1f} N range)")
    assert len(errors) > 40
    assert np.linalg.norm(errors[:, :3], axis=1).max() < 0.2
    assert np.linalg.norm(errors[:, 3:], axis=1).max() < 0.02
    assert np.ptp(raw[:, :3], axis=0).max() > 5.0
    # ft_cond does the same: its conditioned wrench at rest.
    conditioned = log["wrench"][rest & (log["force_status"] == OK)]
    assert np.linalg.norm(conditioned[:, :3], axis=1).max() < 0.2


def test_press_and_slide_on_the_table_holds_10_n_while_sliding_200_mm():
    scenario = LoadScenario(text=(
        "{arm: !DynamicArm {}, meshcat: false, duration: 14.0, "
        f"initial_joint_angles_deg: {NEAR_TABLE_DEG}, "
        "tool: {mass_kg: 0.5, com_mm: [0, 0, 60]}, "
        "frm_ctrl: {k_pv: 0.2}, " + TOUCHABLE_TABLE + ", "
        "force_task: !PressAndSlide {force_n: 10, axis: '-z', "
        "slide_mm: [200, 0, 0], slide_speed_mm_s: 20}}"))
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    context = simulator.get_context()
    plant = build.systems.arm.plant()
    plant_context = plant.GetMyContextFromRoot(context)
    times, normal = [], []
    for t in np.arange(0.01, scenario.duration, 0.01):
        simulator.AdvanceTo(t)
        # The table's push on the tool, from Drake's contact results.
        results = plant.get_contact_results_output_port().Eval(plant_context)
        total = np.zeros(3)
        for i in range(results.num_point_pair_contacts()):
            info = results.point_pair_contact_info(i)
            sign = (1.0 if plant.get_body(info.bodyB_index()).name()
                    == TOOL_BODY_NAME else -1.0)
            total += sign * info.contact_force()
        times.append(t)
        normal.append(total[2])
    times, normal = np.array(times), np.array(normal)
    log = build.LogArrays(context)
    contact = times[np.argmax(normal > 0.5)]
    settled = (times > contact + 1.0)
    assert np.all(np.abs(normal[settled] - 10.0) < 1.0)
    controller = build.systems.force.controller
    t_c = controller.contact_time(controller.GetMyContextFromRoot(context))
    sliding = (times > t_c + 1.0) & (times < t_c + 1.0 + 10.0)
    rms = np.sqrt(np.mean((normal[sliding] - 10.0) ** 2))
    outside = times[(times > contact) & (np.abs(normal - 10.0) >= 1.0)]
    within = outside[-1] + 0.01 if outside.size else contact
    print(f"press and slide: peak {normal.max():.1f} N, within 10 ± 1 N "
          f"from {within - contact:.2f} s after contact on; sliding RMS {rms:.2f} N,"
          f" largest {np.abs(normal[sliding] - 10.0).max():.2f} N off, mean "
          f"{normal[sliding].mean():.2f} N")
    assert rms < 1.0
    t, x = log["t"], log["frame"][:, 9]
    travelled = x[-1] - x[np.searchsorted(t, t_c)]
    assert travelled == pytest.approx(200.0, abs=2.0)
    moving = (t > t_c + 4.0) & (t < t_c + 10.0)
    speed = np.polyfit(t[moving], x[moving], 1)[0]
    print(f"slid {travelled:.1f} mm at {speed:.2f} mm/s; other pairs "
          f">= {log['min_distance'].min():.1f} mm")
    assert speed == pytest.approx(20.0, rel=0.05)
    # The tool touches the table; every other pair keeps the safety distance.
    assert log["min_distance"].min() >= 20.0 - 1e-6
    assert np.all(log["stopped"] == 0)


def test_force_above_the_limit_stops_the_arm_and_latches_until_reset():
    # A 200 N shove (limit 150 N) in the middle of the default tour.
    scenario = LoadScenario(text=(
        "{arm: !DynamicArm {}, meshcat: false, "
        "force_sensor: {limit_n: 150}, "
        "pushes: [{t0_s: 1.0, duration_s: 0.05, force_n: [0, 200, 0]}]}"))
    build, simulator, log = run(scenario, 2.5)
    stop = build.systems.force.stop
    stop_context = stop.GetMyContextFromRoot(simulator.get_context())
    t = log["t"]
    tripped = t[np.argmax(log["stopped"] > 0)]
    assert 1.0 < tripped < 1.01
    assert "force on the tool" in stop.reason(stop_context)
    assert "above the limit 150 N" in stop.reason(stop_context)
    after = t > tripped + 0.002
    assert np.all(log["vel"][after] == 0.0)
    assert np.all(log["stopped"][t > tripped] == 1)
    # The tour still asks for motion; after the reset the arm follows it.
    assert np.linalg.norm(log["vel"][t < 1.0], axis=1).max() > 0.05
    stop.reset(stop_context)
    simulator.AdvanceTo(3.0)
    assert np.linalg.norm(stop.GetOutputPort("vel").Eval(stop_context)) > 0


class SensorOverLcm:
    """ft_receiver → ft_cond → force_ctrl on in-memory LCM: the test
    publishes the sensor's messages."""

    def __init__(self, timeout_s=0.05, period=1e-3):
        self.lcm = DrakeLcm("memq://")
        builder = DiagramBuilder()
        interface = builder.AddSystem(LcmInterfaceSystem(self.lcm))
        subscriber = builder.AddSystem(LcmSubscriberSystem.Make(
            "FT", lcmt_force_torque, interface, use_cpp_serializer=False))
        receiver = builder.AddSystem(ForceTorqueReceiver(poll_period=period))
        self.conditioner = builder.AddSystem(WrenchConditioner(
            timeout_s=timeout_s, tare_at_s=None, filter_hz=0.0,
            period=period))
        self.controller = builder.AddSystem(AdmittanceController(
            control_frame="world", mass=[1.0] * 6, damping=[100.0] * 6,
            period=period))
        frame = builder.AddSystem(ConstantVectorSource(
            frame_from_transform(StartHandFrame(LoadScenario()))))
        builder.Connect(subscriber.get_output_port(),
                        receiver.GetInputPort("lcmt_force_torque"))
        for name in ("wrench", "sample_time"):
            builder.Connect(receiver.GetOutputPort(name),
                            self.conditioner.GetInputPort(name))
        for name in ("wrench", "status"):
            builder.Connect(self.conditioner.GetOutputPort(name),
                            self.controller.GetInputPort(name))
        for system in (self.conditioner, self.controller):
            builder.Connect(frame.get_output_port(),
                            system.GetInputPort("frame"))
        self.diagram = builder.Build()
        self.simulator = Simulator(self.diagram)
        self.stamp = 0

    def publish(self, fx):
        message = lcmt_force_torque()
        self.stamp += 1
        message.timestamp = self.stamp
        message.fx = fx
        self.lcm.Publish("FT", message.encode())

    def step(self, dt=1e-3):
        self.simulator.AdvanceTo(self.simulator.get_context().get_time() + dt)

    def speed(self):
        return np.linalg.norm(self.vel()[:3])

    def vel(self):
        return self.controller.GetOutputPort("vel").Eval(
            self.controller.GetMyContextFromRoot(
                self.simulator.get_context()))

    def status(self):
        return self.conditioner.GetOutputPort("status").Eval(
            self.conditioner.GetMyContextFromRoot(
                self.simulator.get_context()))[0]


def test_stale_and_nan_wrenches_stop_the_force_loop_within_two_periods():
    sensor = SensorOverLcm()
    for _ in range(200):  # 5 N at 1 kHz: the loop moves the hand
        sensor.publish(5.0)
        sensor.step()
    assert sensor.status() == OK
    assert sensor.speed() > 40.0
    # The sensor falls silent: stale once the reading is older than 50 ms,
    # and the loop's output is zero within two periods of that.
    silent_at = sensor.simulator.get_context().get_time()
    while sensor.status() != STALE:
        assert sensor.speed() > 40.0
        sensor.step()
    stale_at = sensor.simulator.get_context().get_time()
    assert stale_at - silent_at == pytest.approx(0.05, abs=2.5e-3)
    sensor.step()
    sensor.step()
    assert np.all(sensor.vel() == 0.0)
    # Back, then a NaN: zero within two periods, and NOT_FINITE.
    for _ in range(100):
        sensor.publish(5.0)
        sensor.step()
    assert sensor.speed() > 20.0
    sensor.publish(np.nan)
    sensor.step()
    sensor.step()
    assert sensor.status() == NOT_FINITE
    sensor.step()
    assert np.all(sensor.vel() == 0.0)
    assert np.all(np.isfinite(sensor.vel()))


def test_bad_values_are_refused_with_the_field_named_and_old_values_kept():
    def refused(text, words):
        with pytest.raises(ValueError, match=words):
            MakeRmrcDiagram(LoadScenario(text=text))

    dynamic = "{arm: !DynamicArm {}, meshcat: false, "
    refused(dynamic + "force_task: !HandGuiding {damping: [0, 1, 1, 1, 1, "
            "1]}}", r"scenario: force_task: force_ctrl: damping must be 6 numbers > 0")
    refused(dynamic + "force_task: !HandGuiding {damping_ratio: [1, 1, 1, 1,"
            " 1, 1]}}", r"force_task: force_ctrl: damping_ratio needs stiffness > 0")
    refused(dynamic + "force_task: !HandGuiding {frame: base}}",
            r"force_ctrl: frame must be one of \('tool', 'world'\)")
    refused(dynamic + "force_task: !PressAndSlide {axis: q}}",
            r"scenario: force_task: axis must be one of x y z -x -y -z")
    refused(dynamic + "force_task: !PressAndSlide {force_n: -1}}",
            r"force_task: force_n must be > 0")
    refused(dynamic + "force_sensor: {filter_hz: -1}}",
            r"scenario: force_sensor: ft_cond: filter_hz must be >= 0, got -1")
    refused(dynamic + "force_sensor: {timeout_s: 0}}",
            r"ft_cond: timeout_s must be > 0")
    refused(dynamic + "force_sensor: {limit_n: 0}}",
            r"scenario: force_sensor: force_stop: limit_n must be > 0")
    refused(dynamic + "force_sensor: {noise_n: -0.1}}",
            r"force_sensor: ft_sensor: noise_n must be >= 0")
    refused(dynamic + "tool: {mass_kg: -1}}",
            r"scenario: tool: mass_kg must be >= 0")
    refused("{force_task: !HandGuiding {}}", r"kinematic arm feels nothing")
    refused("{pushes: [{force_n: [1, 0, 0]}]}", r"pushes: .*DynamicArm")
    refused(dynamic + "pushes: [{duration_s: 0}]}",
            r"scenario: pushes\[0\]: .*duration_s > 0")
    # Services: a refused value keeps the old one.
    conditioner = WrenchConditioner(filter_hz=20.0)
    context = conditioner.CreateDefaultContext()
    with pytest.raises(ValueError, match="ft_cond: deadband_n must be >= 0"):
        conditioner.set_param(context, filter_hz=5.0, deadband_n=-1.0)
    assert conditioner.get_param(context)["filter_hz"] == 20.0
    controller = AdmittanceController()
    context = controller.CreateDefaultContext()
    with pytest.raises(ValueError, match="force_ctrl: mass must be"):
        controller.set_param(context, damping=[50.0] * 6, mass=[1.0] * 5)
    assert np.all(controller.get_param(context)["damping"][:3] == 100.0)
    stop = ProtectiveStop()
    context = stop.CreateDefaultContext()
    with pytest.raises(ValueError, match="force_stop: limit_nm must be > 0"):
        stop.set_limits(context, 50.0, float("nan"))


def test_a_touchable_obstacle_lets_the_tool_touch_it_and_guards_the_rest():
    scenario = LoadScenario(text="{" + TOUCHABLE_TABLE + "}")
    model = MakeModel(scenario)
    everything = CollisionGuard(model.plant, model.scene_graph,
                                JacobianInverse())
    touching = CollisionGuard(model.plant, model.scene_graph,
                              JacobianInverse(),
                              touchable=["obstacle/table"])
    left_out = set(everything.checked_pairs()) - set(touching.checked_pairs())
    assert left_out == {(TOOL_BODY_NAME, "world")}
    assert any("world" in pair for pair in touching.checked_pairs())


def test_the_mixer_hands_axes_to_the_force_rows_in_the_tool_frame():
    # Rows turned into a frame solve the same; per-row weights then pick
    # axes of that frame.
    rng = np.random.default_rng(3)
    J = rng.normal(size=(6, 7)) * 300.0
    v_trajectory, v_force = rng.normal(size=6), rng.normal(size=6)
    R = RollPitchYaw(0.3, -0.7, 1.1).ToRotationMatrix().matrix()
    frame = np.r_[R.reshape(-1), 0, 0, 0]
    turned = []
    for v in (v_trajectory, v_force):
        rotation = TaskFrameRotation()
        context = rotation.CreateDefaultContext()
        rotation.GetInputPort("y_jacob").FixValue(
            context, np.c_[v, J].reshape(-1))
        rotation.GetInputPort("frame").FixValue(context, frame)
        turned.append(rotation.GetOutputPort("y_jacob").Eval(context))
    axes = np.array([0, 0, 1.0, 0, 0, 0])
    mixer = Mixer(cartesian_weight=1 - axes, force_weight=axes)
    assert mixer.get_keys() == ["cartesian", "force", "joint"]
    context = mixer.CreateDefaultContext()
    mixer.GetInputPort("cartesian").FixValue(context, turned[0])
    mixer.GetInputPort("force").FixValue(context, turned[1])
    mixer.GetInputPort("joint").FixValue(context, np.zeros(56))
    out = mixer.GetOutputPort("out").Eval(context)
    assert out.size == 19 * 8
    jinv = JacobianInverse(rows=19, primary_rows=12, row_scale=np.r_[
        default_row_scale(6), default_row_scale(13)])
    jinv_context = jinv.CreateDefaultContext()
    jinv.GetInputPort("y_jacob").FixValue(jinv_context, out)
    qdot = jinv.GetOutputPort("vel").Eval(jinv_context)
    # The hand velocity in the frame: z from the force rows, the rest from
    # the trajectory's.
    blocks = np.kron(np.eye(2), R.T)
    achieved = blocks @ J @ qdot
    wanted = np.where(axes > 0, blocks @ v_force, blocks @ v_trajectory)
    scale = jinv.GetOutputPort("diagnostics").Eval(jinv_context)[
        DIAGNOSTICS_NAMES.index("velocity_scale")]
    np.testing.assert_allclose(achieved, wanted * scale, atol=1e-6)


def conditioner_run(conditioner, readings, frame, sample_times=None):
    """ft_cond stepped through ``readings`` (one per period) at ``frame``;
    its outputs after each step."""
    context = conditioner.CreateDefaultContext()
    conditioner.GetInputPort("frame").FixValue(context, frame)
    outputs = []
    for k, raw in enumerate(readings):
        t = k * 1e-3
        context.SetTime(t)
        conditioner.GetInputPort("wrench").FixValue(context, raw)
        conditioner.GetInputPort("sample_time").FixValue(
            context, [t if sample_times is None else sample_times[k]])
        state = conditioner.EvalUniquePeriodicDiscreteUpdate(context)
        context.SetDiscreteState(state)
        outputs.append({name: conditioner.GetOutputPort(name).Eval(
            context).copy() for name in ("wrench", "compensated", "status")})
    return outputs


def test_conditioning_compensates_filters_and_deadbands_as_specified():
    rng = np.random.default_rng(7)
    tool = frame_from_transform(LoadScenario().tool.transform())
    R_TS = LoadScenario().tool.transform().rotation().inverse().matrix()
    com = np.array([0.012, -0.004, 0.07])
    for _ in range(5):
        R_WT = RollPitchYaw(*rng.uniform(-3, 3, 3)).ToRotationMatrix()
        frame = np.r_[R_WT.matrix().reshape(-1), rng.uniform(-500, 500, 3)]
        external = rng.normal(size=6) * [5, 5, 5, 0.5, 0.5, 0.5]
        bias = rng.normal(size=6)
        weight = GravityWrench(1.3, com, R_WT.matrix() @ R_TS)
        conditioner = WrenchConditioner(
            tool=tool, mass_kg=1.3, com_mm=com * 1000, filter_hz=10.0,
            deadband_n=0.5, deadband_nm=0.05, tare_at_s=0.002)
        # Two steps at rest (the tare at 2 ms takes the bias), then the
        # external wrench on top.
        readings = [weight + bias] * 3 + [weight + bias + external] * 3
        out = conditioner_run(conditioner, readings, frame)
        assert [o["status"][0] for o in out[:2]] == [3, 3]  # TARING
        np.testing.assert_allclose(out[2]["compensated"], 0, atol=1e-12)
        np.testing.assert_allclose(out[3]["compensated"], external,
                                   atol=1e-12)
        # The low-pass: y += alpha (x - y), alpha = 1 - exp(-2 pi f dt).
        alpha = 1 - np.exp(-2 * np.pi * 10.0 * 1e-3)
        filtered = external * (1 - (1 - alpha) ** 3)
        band = np.r_[[0.5] * 3, [0.05] * 3]
        expected = np.sign(filtered) * np.maximum(np.abs(filtered) - band, 0)
        np.testing.assert_allclose(out[5]["wrench"], expected, atol=1e-12)
    # A stale reading: status STALE, wrench zero, compensated held.
    conditioner = WrenchConditioner(filter_hz=0.0, timeout_s=0.002)
    reading = np.array([1.0, 2, 3, 0.1, 0.2, 0.3])
    out = conditioner_run(conditioner, [reading] * 5,
                          frame_from_transform(StartHandFrame(LoadScenario())),
                          sample_times=[0.0] * 5)
    assert [o["status"][0] for o in out] == [OK, OK, OK, STALE, STALE]
    np.testing.assert_allclose(out[2]["wrench"], reading)
    assert np.all(out[4]["wrench"] == 0)
    np.testing.assert_allclose(out[4]["compensated"], reading)


def test_every_scenario_block_of_the_force_guide_builds():
    from pathlib import Path
    from pydrake.geometry import Meshcat
    guide = (Path(__file__).resolve().parent.parent / "docs" / "force.md")
    blocks = [block.split("```")[0] for block in
              guide.read_text().split("```yaml\n")[1:]]
    assert len(blocks) >= 4
    meshcat = Meshcat()
    for block in blocks:
        build = BuildRmrcDiagram(LoadScenario(data=block), meshcat)
        assert build.systems.force is not None, block
        meshcat.DeleteAddedControls()


def test_the_pages_reset_button_clears_a_protective_stop_clicked_after_it():
    from pydrake.geometry import Meshcat
    from pa10drake.force.protective_stop import RESET_BUTTON
    meshcat = Meshcat()
    stop = ProtectiveStop(limit_n=50.0, meshcat=meshcat)
    context = stop.CreateDefaultContext()
    stop.GetInputPort("vel").FixValue(context, np.ones(7))
    wrench = stop.GetInputPort("wrench")

    def step(force):
        wrench.FixValue(context, [force, 0, 0, 0, 0, 0])
        context.SetDiscreteState(
            stop.EvalUniquePeriodicDiscreteUpdate(context))
        return stop.GetOutputPort("vel").Eval(context)

    meshcat._InjectWebsocketMessage(msgpack_click(RESET_BUTTON))
    assert np.all(step(10.0) == 1.0)      # running; an early click ...
    assert np.all(step(80.0) == 0.0)      # trips
    assert np.all(step(10.0) == 0.0)      # ... does not reset it
    assert "above the limit 50 N" in stop.reason(context)
    meshcat._InjectWebsocketMessage(msgpack_click(RESET_BUTTON))
    assert np.all(step(10.0) == 1.0)      # a click after it does
    assert stop.reason(context) == ""


def msgpack_click(name):
    import msgpack
    return msgpack.packb({"type": "button", "name": name})
