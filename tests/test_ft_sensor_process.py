"""The emulated wrist force/torque sensor, `pa10drake.force.emulated_sensor`.

The model is checked in-process; the process across LCM in a network
namespace (multicast on its own loopback, nothing leaves it): the test's
script plays the driver, publishing lcmt_pa10_status for postures whose
tool point it knows from the independent DH model, and records the
sensors' lcmt_force_torque."""

import json
import shlex
import subprocess
import sys
import textwrap

import lcm
import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from dh_model import dh_flange_pose
from test_hardware_processes import _can_unshare
from pa10drake.force.emulated_sensor import (
    GRAVITY, EmulatedFtSensor, LcmFtSensorLoop)
from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.scenario import LoadScenario

STIFFNESS = 20000.0
BASE_POSE = dict(xyz_mm=[400.0, 200.0, 100.0], rpy_deg=[0.0, 0.0, 30.0])
TOOL_POSE = dict(xyz_mm=[0.0, 0.0, 150.0], rpy_deg=[0.0, 180.0, -45.0])
TOOL_MASS = 1.5
TOOL_COM_MM = [10.0, -20.0, 60.0]
BIAS = [0.5, -0.25, 1.0, 0.01, 0.02, -0.03]
# Free: the tool point 337 mm up. Pressing: a tilted flange, the tool point
# 88 mm up, where the test puts the table's (tilted) top face 1 mm above it.
POSTURE_FREE = np.deg2rad([0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0])
POSTURE_PRESSING = np.deg2rad([10.0, 50.0, 5.0, 95.0, 10.0, 35.0, 20.0])
DEPTH = 0.001
TABLE_RPY_DEG = [4.0, -3.0, 20.0]
TABLE_SIZE_MM = [1200.0, 1000.0, 50.0]
# Where the tool point is on the table's top face, in the table's frame (m):
# off the face's centre.
TOOL_ON_FACE = np.array([0.1, -0.05])
NOISE_N, NOISE_NM = 2.0, 0.1
NOISE_SAMPLES = 2000
NAN_AFTER = 1.0


def _transform(pose):
    return RigidTransform(RollPitchYaw(np.deg2rad(pose["rpy_deg"])),
                          np.asarray(pose["xyz_mm"]) / 1000.0)


def flange_in_world(q):
    """X_WS by the DH model (no URDF, no Drake kinematics)."""
    T = dh_flange_pose(q)
    T[:3, 3] /= 1000.0
    return _transform(BASE_POSE) @ RigidTransform(T)


def tool_point_in_world(q):
    return flange_in_world(q) @ (np.asarray(TOOL_POSE["xyz_mm"]) / 1000.0)


def table_pose():
    """The table's pose (its centre) that puts its top face DEPTH above
    the pressing posture's tool point, and the face's normal."""
    R_WO = RollPitchYaw(np.deg2rad(TABLE_RPY_DEG)).ToRotationMatrix()
    normal = R_WO.matrix()[:, 2]
    half_thickness = TABLE_SIZE_MM[2] / 2000.0
    face_point = tool_point_in_world(POSTURE_PRESSING) + DEPTH * normal
    centre = (face_point - R_WO @ np.append(TOOL_ON_FACE, 0.0)
              - half_thickness * normal)
    return centre, normal


def scenario_text(channel, *, mass_kg=TOOL_MASS, com_mm=TOOL_COM_MM,
                  bias=BIAS, noise_n=0.0, noise_nm=0.0, table=True):
    centre, _ = table_pose()
    obstacles = [dict(
        name="table", shape="TABLE_SHAPE",
        pose=dict(xyz_mm=(centre * 1000.0).tolist(), rpy_deg=TABLE_RPY_DEG),
        touch=True)] if table else []
    scenario = dict(
        arm="HARDWARE_ARM", base_in_world=BASE_POSE,
        tool=dict(TOOL_POSE, mass_kg=mass_kg, com_mm=com_mm),
        obstacles=obstacles,
        force_sensor=dict(bias=bias, noise_n=noise_n, noise_nm=noise_nm,
                          lcm_channel=channel))
    # JSON is YAML; the tags are spliced in.
    return (json.dumps(scenario)
            .replace('"HARDWARE_ARM"', "!HardwareArm {}")
            .replace('"TABLE_SHAPE"',
                     f"!Box {{size_mm: {json.dumps(TABLE_SIZE_MM)}}}"))


def expected_reading(q, contact_force_W=np.zeros(3)):
    """The reading by the module's convention, from the DH model."""
    R_SW = flange_in_world(q).rotation().inverse()
    weight_S = R_SW @ np.array([0.0, 0.0, -GRAVITY * TOOL_MASS])
    contact_S = R_SW @ contact_force_W
    p_ST = np.asarray(TOOL_POSE["xyz_mm"]) / 1000.0
    c_S = np.asarray(TOOL_COM_MM) / 1000.0
    return np.concatenate([
        weight_S + contact_S,
        np.cross(c_S, weight_S) + np.cross(p_ST, contact_S)]) + BIAS


def encoded_status(q, num_joints=7):
    """An lcmt_pa10_status at rest at joint angles ``q``, encoded."""
    status = lcmt_pa10_status()
    status.num_joints = num_joints
    for name in ("joint_velocity_estimated", "joint_velocity_requested",
                 "joint_velocity_commanded", "velocity_limit",
                 "acceleration_limit"):
        setattr(status, name, [0.0] * num_joints)
    status.joint_position_measured = list(q)
    status.state = lcmt_pa10_status.IDLE
    return status.encode()


# The model, in-process.

def _model(**kwargs):
    return EmulatedFtSensor(LoadScenario(text=scenario_text("FT")),
                            stiffness=STIFFNESS, **kwargs)


def test_model_reads_weight_free_and_weight_plus_contact_pressing():
    model = _model()
    _, normal = table_pose()
    np.testing.assert_allclose(model.wrench(POSTURE_FREE),
                               expected_reading(POSTURE_FREE), atol=1e-9)
    np.testing.assert_allclose(
        model.wrench(POSTURE_PRESSING),
        expected_reading(POSTURE_PRESSING, STIFFNESS * DEPTH * normal),
        atol=1e-9)


def test_model_contact_is_only_on_the_top_face():
    (plane,) = _model().contact_planes
    X_WP = plane.X_WP
    half_x, half_y = plane.half_extents
    assert plane.depth(X_WP @ [0.0, 0.0, 0.001]) == 0.0  # above
    assert plane.depth(X_WP @ [0.0, 0.0, -0.002]) == pytest.approx(0.002)
    assert plane.depth(X_WP @ [half_x + 0.001, 0.0, -0.002]) == 0.0  # beside
    assert plane.depth(X_WP @ [0.0, half_y + 0.001, -0.002]) == 0.0
    assert plane.depth(X_WP @ [0.0, 0.0, -0.051]) == 0.0  # under the box


def test_model_damping_pushes_harder_going_in_and_never_pulls():
    damping = 5000.0
    damped = _model(damping=damping)
    weight_only = expected_reading(POSTURE_PRESSING)

    def contact_force(v):
        return np.linalg.norm(damped.wrench(POSTURE_PRESSING, v)[:3]
                              - weight_only[:3])

    assert contact_force(None) == pytest.approx(STIFFNESS * DEPTH)
    assert contact_force(np.zeros(7)) == pytest.approx(STIFFNESS * DEPTH)
    # The gradient of the depth in the joint angles (by the DH model), and
    # the joint velocities that take the tool point deeper at 0.1 m/s.
    step = 1e-6
    d_tool = (np.array([tool_point_in_world(POSTURE_PRESSING + step * e)
                        for e in np.eye(7)])
              - tool_point_in_world(POSTURE_PRESSING)) / step
    depth_gradient = d_tool @ -table_pose()[1]
    deeper = 0.1 * depth_gradient / (depth_gradient @ depth_gradient)
    assert contact_force(deeper) == pytest.approx(
        STIFFNESS * DEPTH + damping * 0.1, rel=1e-4)
    # Withdrawing at 1 m/s the damping outweighs the spring: no force.
    assert contact_force(-10.0 * deeper) == pytest.approx(0.0, abs=1e-9)


def test_loop_publishes_nothing_before_a_valid_status():
    lc = lcm.LCM("memq://")
    received = []
    lc.subscribe("FT", lambda channel, data: received.append(data))
    model = _model()
    waiting = LcmFtSensorLoop(model, lc)
    lc.publish("PA10_STATUS", b"not a status")
    lc.publish("PA10_STATUS", encoded_status(POSTURE_FREE[:6], 6))
    waiting.run(duration=0.02)
    waiting.close()
    assert (waiting.bad_statuses, waiting.statuses, received) == (2, 0, [])

    publishing = LcmFtSensorLoop(model, lc)
    lc.publish("PA10_STATUS", encoded_status(POSTURE_FREE))
    publishing.run(duration=0.02)
    publishing.close()
    assert publishing.statuses == 1
    assert len(received) == publishing.published > 0


# The process, across LCM.

# Plays the driver: starts the sensors, publishes each phase's status every
# 2 ms until every sensor has sent the phase's count of readings, then
# signals them, waits for their exit, and listens on for a while.
RECORDER = textwrap.dedent("""
    import json, select, signal, subprocess, sys, time
    import lcm
    from drake import lcmt_force_torque

    config = json.load(open(sys.argv[1]))
    lc = lcm.LCM(config["lcm_url"])
    give_up = time.monotonic() + config["timeout_s"]
    phase = None
    readings = {channel: [] for channel in config["sensors"]}

    def on_reading(channel, data):
        m = lcmt_force_torque.decode(data)
        readings[channel].append(
            [phase, m.timestamp, m.fx, m.fy, m.fz, m.tx, m.ty, m.tz])

    for channel in readings:
        lc.subscribe(channel, on_reading)
    sensors = {
        channel: subprocess.Popen(
            [sys.executable, "-m", "pa10drake.force.emulated_sensor"] + args,
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        for channel, (args, _) in config["sensors"].items()}

    def in_phase(channel):
        return sum(1 for r in readings[channel] if r[0] == phase)

    def pump(status, done):
        next_status = time.monotonic()
        while not done() and time.monotonic() < give_up:
            if time.monotonic() >= next_status:
                lc.publish("PA10_STATUS", status)
                next_status += 0.002
            if select.select([lc.fileno()], [], [], 0.001)[0]:
                lc.handle_timeout(0)

    for phase, status, counts in config["phases"]:
        pump(bytes.fromhex(status),
             lambda: all(in_phase(c) >= n for c, n in counts.items()))
    timed_out = time.monotonic() >= give_up
    phase = "stopping"
    for channel, (_, signal_name) in config["sensors"].items():
        sensors[channel].send_signal(getattr(signal, signal_name))
    outputs = {channel: process.communicate(timeout=10)[0]
               for channel, process in sensors.items()}
    while lc.handle_timeout(100) > 0:  # what was sent before the exits
        pass
    phase = "after exit"
    listen_until = time.monotonic() + 0.3  # the last phase's status still
    pump(bytes.fromhex(status), lambda: time.monotonic() > listen_until)
    json.dump(dict(
        readings=readings, outputs=outputs, timed_out=timed_out,
        exit_codes={c: p.returncode for c, p in sensors.items()}),
        open(sys.argv[2], "w"))
""")

EXACT, NOISY, NAN = "FT_EXACT", "FT_NOISY", "FT_NAN"
READINGS_PER_PHASE = 200
NAN_READINGS = 400  # at 200 Hz: at least 2 s, so some come after NAN_AFTER


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """What the recorder saw: readings per channel as rows [phase,
    timestamp, fx fy fz tx ty tz], the sensors' outputs and exit codes."""
    if not _can_unshare():
        pytest.skip("cannot create a network namespace here (unshare -n "
                    "needs root or user namespaces)")
    directory = tmp_path_factory.mktemp("ft_sensor")
    config = dict(
        lcm_url="udpm://239.255.76.67:7667?ttl=0",
        timeout_s=20.0,
        sensors={
            EXACT: (["--scenario-text", scenario_text(EXACT),
                     "--rate-hz", "500", "--stiffness", str(STIFFNESS)],
                    "SIGTERM"),
            NOISY: (["--scenario-text", scenario_text(
                NOISY, mass_kg=0.0, bias=[0.0] * 6, noise_n=NOISE_N,
                noise_nm=NOISE_NM, table=False), "--seed", "7"], "SIGTERM"),
            NAN: (["--scenario-text", scenario_text(NAN), "--rate-hz", "200",
                   "--nan-after", str(NAN_AFTER)], "SIGINT"),
        },
        phases=[
            ("free", encoded_status(POSTURE_FREE).hex(),
             {EXACT: READINGS_PER_PHASE}),
            ("pressing", encoded_status(POSTURE_PRESSING).hex(),
             {EXACT: READINGS_PER_PHASE, NOISY: NOISE_SAMPLES,
              NAN: NAN_READINGS}),
        ])
    (directory / "config.json").write_text(json.dumps(config))
    (directory / "recorder.py").write_text(RECORDER)
    result = subprocess.run(
        ["unshare", "-n", "sh", "-c",
         "ip link set lo up && ip route add 224.0.0.0/4 dev lo && "
         f"exec {shlex.quote(sys.executable)} {directory}/recorder.py "
         f"{directory}/config.json {directory}/recording.json"],
        capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr
    recorded = json.loads((directory / "recording.json").read_text())
    assert not recorded["timed_out"], recorded["outputs"]
    return recorded


def _last_readings(recording, channel, phase, count=50):
    rows = [r for r in recording["readings"][channel] if r[0] == phase]
    return np.array([r[2:] for r in rows[-count:]])


def test_free_it_reads_the_tools_weight(recording):
    readings = _last_readings(recording, EXACT, "free")
    np.testing.assert_allclose(
        readings, np.tile(expected_reading(POSTURE_FREE), (50, 1)),
        atol=1e-6)


def test_pressing_1mm_in_it_reads_weight_and_the_normal_force(recording):
    _, normal = table_pose()
    contact_W = STIFFNESS * DEPTH * normal
    readings = _last_readings(recording, EXACT, "pressing")
    np.testing.assert_allclose(
        readings,
        np.tile(expected_reading(POSTURE_PRESSING, contact_W), (50, 1)),
        atol=1e-6)
    # In the world: 20 N along the table's normal, besides the weight.
    R_WS = flange_in_world(POSTURE_PRESSING).rotation()
    force_W = R_WS @ (readings[-1, :3] - BIAS[:3])
    np.testing.assert_allclose(
        force_W - [0.0, 0.0, -GRAVITY * TOOL_MASS], 20.0 * normal,
        atol=1e-6)


def test_timestamps_start_at_1_or_later_and_increase(recording):
    for channel, rows in recording["readings"].items():
        timestamps = np.array([r[1] for r in rows])
        assert timestamps[0] >= 1, channel
        assert np.all(np.diff(timestamps) > 0), channel


def test_a_signal_stops_it_with_exit_code_0(recording):
    assert recording["exit_codes"] == {EXACT: 0, NOISY: 0, NAN: 0}
    assert not [r for rows in recording["readings"].values() for r in rows
                if r[0] == "after exit"]
    outputs = recording["outputs"]
    print(outputs[EXACT])
    assert "contact planes: table top at z" in outputs[EXACT]
    assert "waiting for the first PA10_STATUS" in outputs[EXACT]
    assert "stopped (SIGTERM)" in outputs[EXACT]
    assert "stopped (SIGINT)" in outputs[NAN]


def test_noise_has_the_requested_standard_deviation(recording):
    samples = np.array([r[2:] for r in recording["readings"][NOISY]
                        ][:NOISE_SAMPLES])
    assert samples.shape == (NOISE_SAMPLES, 6)
    deviations = samples.std(axis=0)
    print(f"standard deviations {deviations}")
    np.testing.assert_allclose(deviations, [NOISE_N] * 3 + [NOISE_NM] * 3,
                               rtol=0.1)
    # Zero mean (no bias, no load), within 5 standard errors.
    assert np.all(np.abs(samples.mean(axis=0))
                  < 5 * deviations / np.sqrt(NOISE_SAMPLES))


def test_after_nan_after_fx_is_nan(recording):
    rows = np.array([r[1:] for r in recording["readings"][NAN]])
    late = rows[:, 0] >= NAN_AFTER * 1e3
    assert late.any()
    assert np.all(np.isnan(rows[late, 1]))
    assert np.all(np.isfinite(rows[~late, 1]))
    assert np.all(np.isfinite(rows[:, 2:]))
