"""The dynamic arm's servo holds like the PA10's: still under gravity, back
after a push, a velocity step followed to first order with the emulated
driver's time constant, and the same hand path as the hardware path."""

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator

from emulated_driver import HardwareWithEmulatedDriver
from pa10drake.driver.emulator import EmulatedPa10
from pa10drake.pa10 import (
    ACCELERATION_LIMITS, NUM_JOINTS, VELOCITY_TRACKING_TIME_CONSTANT)
from pa10drake.scenario import DynamicArm, HardwareArm, LoadScenario
from pa10drake.station import BuildRmrcDiagram

# The posture: the forearm out, the wrist bent.
HOLD_DEG = [-25.0, 30.0, 0.0, 100.0, 0.0, 50.0, 0.0]
# Every joint commanded 0 rad/s and no Cartesian task: nothing but the
# servo holds the arm.
HELD = ("{arm: !DynamicArm {}, initial_joint_angles_deg: %s,"
        " mixer: {cartesian: [0, 0, 0, 0, 0, 0], joint: [1, 1, 1, 1, 1, 1, 1]},"
        " joint_task: !JointVelocities {}, target: !Waypoints {poses: []},"
        " tool: {xyz_mm: [0, 0, 150], rpy_deg: [0, 180, -45], mass_kg: 1.2,"
        " com_mm: [0, 0, 80]}, duration: %g, pushes: %s}")


def hand_path(text, duration):
    """The tool point's path (mm, one row per ms) under scenario ``text``."""
    scenario = LoadScenario(text=text)
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    log = build.loggers["frame"].FindLog(simulator.get_context())
    return log.sample_times(), log.data()[9:].T


def test_held_still_under_gravity_with_a_tool():
    # Was 6.97 mm in 3 s (a PD without a gravity term).
    t, hand = hand_path(HELD % (HOLD_DEG, 3.0, "[]"), 3.0)
    moved = np.linalg.norm(hand - hand[0], axis=1)
    print(f"held still: the hand moved {moved.max():.4f} mm in 3 s")
    assert moved.max() < 0.5


@pytest.mark.parametrize("force", [[12, 0, 0], [0, 12, 0], [0, 0, -12]])
def test_a_constant_push_is_taken_back_within_a_second(force):
    # Was 14.0 mm at once, 13.99 mm a second later (no integral action).
    push = "[{t0_s: 0.5, duration_s: 2.0, force_n: %s}]" % force
    t, hand = hand_path(HELD % (HOLD_DEG, 1.6, push), 1.6)
    before = hand[np.searchsorted(t, 0.5) - 1]
    gap = np.linalg.norm(hand - before, axis=1)
    after = gap[np.searchsorted(t, 1.5)]
    print(f"12 N along {force}: {gap.max():.2f} mm at most, "
          f"{after:.4f} mm a second into it")
    assert gap.max() > 0.5      # it did give
    assert after < 0.5


def fitted_lag(t, v, step):
    """(dead time, time constant) of v = step (1 − exp(−(t − t_d) / τ)),
    fitted on the rise from 10 % to 90 %."""
    rise = (v > 0.1 * step) & (v < 0.9 * step)
    slope, intercept = np.polyfit(t[rise], np.log(1.0 - v[rise] / step), 1)
    tau = -1.0 / slope
    return intercept * tau, tau


@pytest.mark.parametrize("joint", range(NUM_JOINTS))
def test_a_velocity_step_is_followed_to_first_order_as_the_driver_does(joint):
    # A step small enough that the acceleration limits ramp it within a
    # millisecond; the servo's time constant is the emulated driver's.
    step = ACCELERATION_LIMITS[joint] * 1e-3
    velocity = np.zeros(NUM_JOINTS)
    velocity[joint] = step
    scenario = LoadScenario(text=HELD % (HOLD_DEG, 0.2, "[]"))
    scenario.joint_task.velocity = velocity.tolist()
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    plant = build.systems.arm.plant()
    plant_context = plant.GetMyContextFromRoot(simulator.get_context())
    t, v = [], []
    for k in range(151):
        simulator.AdvanceTo(k * 1e-3)
        t.append(k * 1e-3)
        v.append(plant.GetVelocities(plant_context)[joint])
    t, v = np.array(t), np.array(v)
    dead, tau = fitted_lag(t, v, step)
    print(f"joint {joint}: τ {1000 * tau:.1f} ms after {1000 * dead:.1f} ms")
    assert EmulatedPa10().tracking_time_constant == \
        VELOCITY_TRACKING_TIME_CONSTANT
    assert tau == pytest.approx(VELOCITY_TRACKING_TIME_CONSTANT, rel=0.2)
    assert 0.0 <= dead < 0.005
    assert np.max(v) < 1.01 * step      # first order: no overshoot


def path_gap(path, other):
    """For each point of ``path``, its distance (mm) to the polyline
    ``other``."""
    start, seg = other[:-1], np.diff(other, axis=0)
    length2 = np.maximum((seg * seg).sum(axis=1), 1e-18)
    gaps = []
    for point in path:
        s = np.clip(((point - start) * seg).sum(axis=1) / length2, 0, 1)
        gaps.append(np.min(np.linalg.norm(start + s[:, None] * seg - point,
                                          axis=1)))
    return np.array(gaps)


def test_the_dynamic_arm_goes_where_the_hardware_path_goes():
    # The default tour on the dynamic arm and through the real driver core
    # and its emulated arm (stepped with the diagram): the same hand path.
    paths = {}
    for arm in (DynamicArm, HardwareArm):
        scenario = LoadScenario()
        scenario.arm = arm()
        if arm is HardwareArm:
            simulator, build, _ = HardwareWithEmulatedDriver(scenario)
        else:
            build = BuildRmrcDiagram(scenario, log=True)
            simulator = Simulator(build.diagram)
        simulator.AdvanceTo(scenario.duration)
        log = build.loggers["frame"].FindLog(simulator.get_context())
        paths[arm] = log.data()[9:, ::10].T
    gap = np.maximum(path_gap(paths[DynamicArm], paths[HardwareArm]).max(),
                     path_gap(paths[HardwareArm], paths[DynamicArm]).max())
    travelled = np.sum(np.linalg.norm(np.diff(paths[DynamicArm], axis=0),
                                      axis=1))
    print(f"dynamic and hardware paths {gap:.2f} mm apart at most over "
          f"{travelled:.0f} mm")
    assert travelled > 1000.0
    assert gap < 2.0


def test_a_shove_beyond_the_motors_does_not_wind_the_integral_up():
    # 600 N for half a second: more than the shoulder's motors can hold, so
    # the arm gives way. The integral stays within its bound (and holds
    # while a joint's PD asks for the motor's whole torque); once the shove
    # ends the arm goes back to where it was.
    push = "[{t0_s: 0.2, duration_s: 0.5, force_n: [600, 0, 0]}]"
    scenario = LoadScenario(text=HELD % (HOLD_DEG, 3.0, push))
    build = BuildRmrcDiagram(scenario, log=True)
    simulator = Simulator(build.diagram)
    servo = build.systems.arm.GetSubsystemByName("servo")
    servo_context = servo.GetMyContextFromRoot(simulator.get_context())
    limits = servo.integral_limits()
    integrals = []
    for k in range(1, 301):
        simulator.AdvanceTo(0.01 * k)
        integrals.append(servo.integral(servo_context))
    integrals = np.array(integrals)
    log = build.loggers["frame"].FindLog(simulator.get_context())
    t, hand = log.sample_times(), log.data()[9:].T
    gap = np.linalg.norm(hand - hand[0], axis=1)
    print(f"600 N shove: {gap.max():.1f} mm; the integral at most "
          f"{np.max(np.abs(integrals) / limits):.2f} of its bound; back to "
          f"{gap[-1]:.3f} mm")
    assert gap.max() > 100.0
    assert np.all(np.abs(integrals) < 0.9 * limits)  # clipped alone: 1.0
    assert gap[-1] < 0.5
