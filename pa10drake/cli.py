"""The ``pa10drake`` command."""

import argparse
import os
import signal
import sys
import threading
import time

import numpy as np

from pa10drake.log_contract import LogHelp


def _info(args) -> int:
    from pa10drake.pa10 import (
        JOINT_NAMES, POSITION_LIMITS, VELOCITY_LIMITS, ModelFile)
    from pa10drake.systems import ForwardKinematics

    fk = ForwardKinematics()
    context = fk.CreateDefaultContext()
    fk.GetInputPort("th").FixValue(context, np.zeros(len(JOINT_NAMES)))
    frame = fk.GetOutputPort("frame").Eval(context)
    print(f"PA10-7C model: {ModelFile()}")
    print(f"{'joint':6} {'limit (deg)':>12} {'speed (rad/s)':>14}")
    for name, q_max, v_max in zip(JOINT_NAMES, POSITION_LIMITS,
                                  VELOCITY_LIMITS):
        print(f"{name:6} {np.rad2deg(q_max):>12.1f} {v_max:>14.3f}")
    mass = fk.plant().CalcTotalMass(fk.plant().CreateDefaultContext())
    print(f"total mass {mass:.2f} kg")
    print("flange at q = 0 (mm): " + " ".join(f"{v:.1f}" for v in frame[9:]))
    return 0


def _load_scenario(args):
    from pa10drake.scenario import LoadScenario
    scenario = LoadScenario(args.scenario, text=args.scenario_text)
    if args.duration is not None:
        if not args.duration > 0:
            raise ValueError(f"--duration must be > 0, got {args.duration}")
        scenario.duration = args.duration
    if not scenario.duration > 0:
        raise ValueError(f"scenario: duration must be > 0, got "
                         f"{scenario.duration}")
    return scenario


LOOPBACK_HOSTS = ("localhost", "127.0.0.1", "::1")


def _teleoperated(scenario) -> bool:
    """Whether a person drives the arm from the page (sliders or pad)."""
    from pa10drake.scenario import GamepadTeleop, JointTeleop, PoseTeleop
    return isinstance(scenario.target, (PoseTeleop, GamepadTeleop)) or \
        isinstance(scenario.joint_task, JointTeleop)


def _start_meshcat(scenario, args):
    if args.no_meshcat or not scenario.meshcat:
        if args.record:
            raise ValueError("--record needs Meshcat (drop --no-meshcat)")
        return None
    from pydrake.geometry import Meshcat, MeshcatParams
    from pa10drake.scenario import HardwareArm
    host = args.meshcat_host
    if host not in LOOPBACK_HOSTS:
        # The page's controls move the arm: on the real arm, opening them to
        # the network takes a second yes.
        teleop = _teleoperated(scenario)
        if isinstance(scenario.arm, HardwareArm) and teleop and \
                not args.allow_remote_teleop:
            raise ValueError(
                f"--meshcat-host {host} opens the page, and its teleop "
                f"controls of the real arm, to the network; add "
                f"--allow-remote-teleop to mean it")
        print(f"warning: Meshcat listens on {host}: anyone who reaches its "
              f"port can open the page"
              + (" and move the real arm" if isinstance(
                  scenario.arm, HardwareArm) and teleop else ""),
              file=sys.stderr, flush=True)
    meshcat = Meshcat(MeshcatParams(host=host))
    # Look at the arm from the front-left, a little above its base.
    p_WB = np.asarray(scenario.base_in_world.xyz_mm) / 1000.0
    meshcat.SetCameraPose(camera_in_world=p_WB + [1.6, -1.6, 1.1],
                          target_in_world=p_WB + [0.2, 0.2, 0.5])
    print(f"Meshcat: {meshcat.web_url()}", flush=True)
    return meshcat


def _wait_for_ctrl_c(meshcat):
    # Keep the page alive for a person at a terminal; scripts and CI (no
    # terminal on stdin) get their exit.
    if meshcat is None or not sys.stdin.isatty():
        return
    print(f"serving {meshcat.web_url()}; Ctrl-C to quit", flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print()


def _waypoint_text(scenario, move, move_context):
    """"waypoint i/n" of move ("path pose i/n" of a path), or "" when the
    target comes from sliders or the force task."""
    from pa10drake.scenario import PressAndSlide, Waypoints
    from pa10drake.teach.path_target import PathTarget
    if isinstance(move, PathTarget):
        return move.ProgressText(move_context)
    if not isinstance(scenario.target, Waypoints) or isinstance(
            scenario.force_task, PressAndSlide) or not scenario.target.poses:
        return ""
    return (f"waypoint {move.waypoint_index(move_context) + 1}/"
            f"{len(scenario.target.poses)}")


class _Every:
    """``checker`` checked at every ``n``-th call of ``check``."""

    def __init__(self, checker, n):
        self._checker = checker
        self._n = n
        self._calls = 0

    def check(self, t):
        if self._calls % self._n == 0:
            self._checker.check(t)
        self._calls += 1


class _StopRequest:
    """Ctrl-C (or SIGTERM) during a run: the first ends the run as its
    duration would (a force task backs off first, the log and summary are
    written), the second quits at once."""

    def __init__(self):
        self.reason = None

    def __enter__(self):
        self._previous = {}
        if threading.current_thread() is threading.main_thread():
            for signum in (signal.SIGINT, signal.SIGTERM):
                self._previous[signum] = signal.signal(signum, self._handle)
        return self

    def __exit__(self, *exc):
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)

    def _handle(self, signum, frame):
        if self.reason is not None:
            raise KeyboardInterrupt
        self.reason = signal.Signals(signum).name
        print(f"\n{self.reason}: ending the run (again to quit at once)",
              file=sys.stderr, flush=True)


# With a person at the controls a simulation more than this behind real time
# (s) gives up the lag instead of running ahead to catch up.
LAG_DROPPED_AFTER = 0.02


def _run(simulator, scenario, move, move_context, events=(), *,
         drop_lag=False, stop=None):
    """Advances to the scenario's duration (or until ``stop``, a
    _StopRequest, has a reason), with a progress line each second the run
    went slower than real time, and the ``events`` (checked every 10 ms;
    their ``check(t)`` prints what changed). With ``drop_lag`` (a person at
    the controls) a run that falls behind real time restarts the simulator's pacing from where it is, so
    an input held for T s of wall time moves the arm for at most T s of
    simulated time."""
    start = time.monotonic()
    last_report = (start, 0.0)  # wall and simulated time of the last look
    reported = False
    paced_from = (start, 0.0)  # wall and simulated time the pacing counts from
    t = 0.0
    interactive = sys.stderr.isatty()
    step = 0.1 if not events and not drop_lag else 0.01
    while t < scenario.duration - 1e-9 and (stop is None
                                            or stop.reason is None):
        t = min(t + step, scenario.duration)
        simulator.AdvanceTo(t)
        for checker in events:
            checker.check(t)
        now = time.monotonic()
        if drop_lag and (now - paced_from[0]) - (t - paced_from[1]) > \
                LAG_DROPPED_AFTER:
            simulator.ResetStatistics()
            paced_from = (now, t)
        if now - last_report[0] >= 1.0:
            rate = (t - last_report[1]) / (now - last_report[0])
            last_report = (now, t)
            if rate < 0.95:
                reported = True
                line = (f"t = {t:6.1f} / {scenario.duration:.1f} s   "
                        f"{_waypoint_text(scenario, move, move_context)}   "
                        f"{rate:.2f}× real time")
                print(("\r" if interactive else "") + line,
                      end="" if interactive else "\n", file=sys.stderr,
                      flush=True)
    if interactive and reported:
        print(file=sys.stderr)


def _execute(args, scenario, *, command) -> int:
    """Builds the scenario's diagram and runs it: `sim` and `hw` alike."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
    from pa10drake.force.report import ForceEvents, ResetCommand, Retract
    from pa10drake.scenario import HardwareArm, PressAndSlide
    from pa10drake.station import BuildRmrcDiagram, ReachableWorkspace
    from pa10drake.status import ArmStatus
    from pa10drake.teach.teach_controls import TeachControls
    from pa10drake.terminal import TerminalCommands

    hardware = isinstance(scenario.arm, HardwareArm)
    if scenario.teach is not None and args.teach is None:
        print(f"{command}: the scenario's teach: settings record only with "
              f"--teach OUT.yaml", file=sys.stderr, flush=True)
    if args.teach is not None:
        folder = os.path.dirname(os.path.abspath(args.teach))
        if not (os.path.isdir(folder) and os.access(folder, os.W_OK)):
            raise ValueError(f"--teach {args.teach}: cannot write there (no "
                             f"such folder, or not writable)")
    meshcat = _start_meshcat(scenario, args)
    want_log = args.log is not None or getattr(args, "plot", None) is not None
    build = BuildRmrcDiagram(scenario, meshcat, log=want_log,
                             teach=args.teach is not None)
    diagram = build.diagram
    simulator = Simulator(diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    # The real arm runs at real time; a simulation at --rate, else at real
    # time with Meshcat unless the scenario sets a rate, flat out headless.
    configured = scenario.simulator_config.target_realtime_rate
    rate = 1.0 if hardware else args.rate if args.rate is not None else (
        (configured or 1.0) if meshcat is not None else 0.0)
    simulator.set_target_realtime_rate(rate)
    if getattr(args, "record", None):
        meshcat.StartRecording(frames_per_second=32.0,
                               set_visualizations_while_recording=True)
    if hardware:
        print(f"waiting for the PA10 driver on {scenario.arm.lcm.lcm_url} "
              f"...", flush=True)
    _initialize(simulator, scenario)
    context = simulator.get_context()
    move = build.systems.move
    move_context = move.GetMyContextFromRoot(context)
    if hardware:
        _say_measured_start(diagram, context, scenario)
    late = _count_late_steps(simulator, scenario) if hardware else None
    sensing = scenario.force_sensor is not None or \
        scenario.force_task is not None
    status = ArmStatus(build, context, scenario,
                       ReachableWorkspace(scenario), meshcat)
    # A check evaluates the whole command chain (about 0.5 ms): on the real
    # arm, which must keep real time, every 100 ms.
    events = [_Every(status, 10) if hardware else status]
    commands = {}
    if sensing:
        events.append(ForceEvents(build, context, scenario))
        commands.update(ResetCommand(build, context))
    teaching = None
    if args.teach is not None:
        teaching = TeachControls(build, context, meshcat)
        events.append(teaching)
        commands.update(teaching.commands())
    if commands:
        events.append(TerminalCommands(commands))

    start = time.monotonic()
    try:
        with _StopRequest() as stop:
            print(f"{command}: running {scenario.duration:g} s; Ctrl-C ends "
                  f"the run, keeping its log", file=sys.stderr, flush=True)
            _run(simulator, scenario, move, move_context, events,
                 drop_lag=_teleoperated(scenario) and not hardware, stop=stop)
            if isinstance(scenario.force_task, PressAndSlide):
                Retract(simulator, build, context, scenario, events)
            if hardware:
                _send_zero(build, context, scenario)
    finally:
        # What was taught is kept even when the run fails or is quit.
        if teaching is not None:
            _write_taught(args, scenario, teaching.Finish(), command,
                          failed=sys.exc_info()[0] is not None)
    wall = time.monotonic() - start
    simulated = context.get_time()
    print(f"{command}: {simulated:.1f} s in {wall:.1f} s "
          f"({simulated / wall:.2f}× real time)"
          + (f", ended by {stop.reason}" if stop.reason else ""))
    if late is not None:
        print(f"late steps (more than one command period, "
              f"{scenario.arm.command_period * 1e3:.0f} ms, behind real "
              f"time): {late['late']} of {late['steps']}")
    if getattr(args, "record", None):
        meshcat.StopRecording()
        meshcat.PublishRecording()
        with open(args.record, "w") as f:
            f.write(meshcat.StaticHtml())
        print(f"replay: {args.record}")

    if want_log:
        _write_log(args, scenario, build, context, command)
    _wait_for_ctrl_c(meshcat)
    return 0


def _write_taught(args, scenario, record, command, failed=False):
    """--teach's file: the scenario that replays what was taught (up to
    where the run failed or was quit, when ``failed``)."""
    from pa10drake.teach.taught_scenario import (
        TaughtScenario, WriteTaughtScenario)
    taught, words = TaughtScenario(scenario, record)
    if taught is None:
        print(f"{command}: nothing taught (no pose recorded and no path); "
              f"{args.teach} not written", file=sys.stderr, flush=True)
        return
    if args.taught_arm is not None:
        taught.arm = args.taught_arm  # the scenario file's, not hw's
    header = (f"Taught with `pa10drake {command} "
              f"{args.scenario or '(default)'} --teach {args.teach}` on "
              f"{time.strftime('%Y-%m-%d %H:%M')}: {words}"
              + (" (the run ended early: what was taught up to then)"
                 if failed else "") + ".\n"
              f"Replay: pa10drake sim {args.teach} (or hw).")
    WriteTaughtScenario(args.teach, taught, header)
    print(f"taught: {words}; written to {args.teach} (replay: pa10drake sim "
          f"{args.teach})", flush=True)


def _write_log(args, scenario, build, context, command):
    """The run's summary lines (arrivals, each capability's), then the
    --log npz and the --plot picture."""
    from pa10drake.force.report import PrintForceSummary
    from pa10drake.guard.report import PrintGuardSummary
    from pa10drake.plotting import PlotLog
    arrays = build.LogArrays(context)
    arrivals = int(np.sum(np.diff(arrays["state"]) > 0.5))
    move = build.systems.move
    waypoint = _waypoint_text(scenario, move,
                              move.GetMyContextFromRoot(context))
    print(f"arrivals: {arrivals}; final {waypoint or 'target'}")
    if "min_distance" in arrays:
        PrintGuardSummary(arrays, scenario)
    if "force_status" in arrays:
        PrintForceSummary(arrays, scenario)
    if args.log is not None:
        np.savez(args.log, **arrays)
        print(f"log: {args.log}")
    if getattr(args, "plot", None) is not None:
        PlotLog(arrays, args.plot, v_m=scenario.frm_ctrl.v_m,
                safety_distance=None if scenario.collision is None
                else scenario.collision.safety_distance_mm,
                title=f"pa10drake {command} {args.scenario or '(default)'}",
                **_target_poses(build, context))
        print(f"plot: {args.plot}")


def _target_poses(build, context) -> dict:
    """PlotLog's ``taught`` and ``taught_path``: the poses of a waypoints or
    path target."""
    from pa10drake.rmrc import MoveCommand
    from pa10drake.teach.path_target import PathTarget
    move = build.systems.move
    move_context = move.GetMyContextFromRoot(context)
    if isinstance(move, PathTarget):
        return dict(taught=move.path(move_context).frames, taught_path=True)
    if isinstance(move, MoveCommand):
        return dict(taught=move.waypoints(move_context))
    return {}


def _initialize(simulator, scenario):
    """Simulator.Initialize(); on the real arm a driver that never answers
    is said in words."""
    try:
        simulator.Initialize()
    except RuntimeError as e:
        if "Timed out" not in str(e):
            raise
        raise ValueError(
            f"no status from the PA10 driver on PA10_STATUS at "
            f"{scenario.arm.lcm.lcm_url} within {scenario.arm.wait_timeout} s; "
            f"is `pa10drake driver` (--emulate or --backend) running?"
        ) from None


# The real arm's start further than this (degrees) from the scenario's
# initial_joint_angles_deg on any joint is said.
START_DIFFERENCE_DEG = 2.0


def _say_measured_start(diagram, context, scenario):
    """One line when the driver's arm starts elsewhere than the scenario's
    angles: which joints, by how much."""
    from pa10drake.pa10 import JOINT_NAMES
    measured = diagram.GetOutputPort("th").Eval(
        diagram.GetMyContextFromRoot(context))
    difference = np.rad2deg(measured - scenario.initial_positions())
    far = np.flatnonzero(np.abs(difference) > START_DIFFERENCE_DEG)
    if not far.size:
        return
    which = ", ".join(f"{JOINT_NAMES[i]} {difference[i]:+.1f}°" for i in far)
    print(f"the arm starts away from the scenario's initial_joint_angles_deg"
          f" (measured minus scenario): {which}; targets that wait for a "
          f"person or the sensor start where it is", flush=True)


def _send_zero(build, context, scenario):
    """The run's last command to the driver: zero, so that it ramps the arm
    to rest now rather than when its watchdog finds the commands stale."""
    from pa10drake.driver.driver import COMMAND_CHANNEL
    from pa10drake.lcmtypes import lcmt_pa10_command
    from pa10drake.pa10 import NUM_JOINTS
    arm = build.systems.arm
    t = context.get_time()
    command = lcmt_pa10_command()
    command.utime = int(t * 1e6)
    # After the sender's last publish tick, round(t / period) + 1.
    command.seq = int(round(t / scenario.arm.command_period)) + 2
    command.session_id = arm.session_id()
    command.num_joints = NUM_JOINTS
    command.joint_velocity = [0.0] * NUM_JOINTS
    arm.lcm().Publish(COMMAND_CHANNEL, command.encode(), t)


def _count_late_steps(simulator, scenario):
    """Counts, through a simulator monitor, the steps taken more than one
    command period behind the wall clock."""
    from pydrake.systems.framework import EventStatus
    counts = {"late": 0, "steps": 0}
    start = time.monotonic()

    def monitor(context):
        counts["steps"] += 1
        if time.monotonic() - start - context.get_time() > \
                scenario.arm.command_period:
            counts["late"] += 1
        return EventStatus.DidNothing()

    simulator.set_monitor(monitor)
    return counts


def _sim(args) -> int:
    from pa10drake.scenario import HardwareArm
    scenario = _load_scenario(args)
    if isinstance(scenario.arm, HardwareArm):
        raise ValueError("this scenario drives the real arm; run it with "
                         "`pa10drake hw`")
    if args.rate is not None and not args.rate >= 0:
        raise ValueError(f"--rate must be >= 0, got {args.rate}")
    return _execute(args, scenario, command="sim")


def _hw(args) -> int:
    from pa10drake.scenario import GamepadTeleop, HardwareArm
    from pa10drake.scenario import DynamicArm
    scenario = _load_scenario(args)
    # A scenario taught here replays in simulation too: the file's arm, or
    # the simulated arm that holds like the PA10 for a real-arm file.
    args.taught_arm = DynamicArm() if isinstance(
        scenario.arm, HardwareArm) else scenario.arm
    # Any scenario runs on the hardware path here (its arm becomes pa10vel).
    if not isinstance(scenario.arm, HardwareArm):
        scenario.arm = HardwareArm()
    if isinstance(scenario.target, GamepadTeleop) and \
            not scenario.target.deadman and not args.allow_no_deadman:
        raise ValueError(
            "target: !GamepadTeleop {deadman: false} drives the real arm "
            "with no dead-man button: the hand moves whenever a stick is "
            "off centre, with nobody holding anything; set deadman: true, "
            "or add --allow-no-deadman to mean it")
    if args.lcm_url is not None:
        scenario.arm.lcm.lcm_url = args.lcm_url
    return _execute(args, scenario, command="hw")


def _diagram(args) -> int:
    from pa10drake.diagram_picture import RenderDiagram
    scenario = _load_scenario(args)
    out = RenderDiagram(scenario, args.out, max_depth=args.depth)
    print(f"diagram: {out}")
    return 0


def _where(args) -> int:
    from pa10drake.initial_pose import WhereReport
    print(WhereReport(_load_scenario(args)))
    return 0


def _add_scenario_arguments(command, *, default_scenario):
    command.add_argument("scenario", nargs="?", default=None,
                         help=f"scenario YAML (default: {default_scenario})")
    command.add_argument(
        "--scenario-text", metavar="YAML", default=None,
        help="YAML merged over the scenario, in Drake's manner, e.g. "
             "'{arm: !DynamicArm {}, frm_ctrl: {v_m: 100}}'")


def _add_run_arguments(command, *, default_scenario):
    """The arguments `sim` and `hw` share."""
    _add_scenario_arguments(command, default_scenario=default_scenario)
    command.add_argument("--duration", type=float, default=None,
                         help="seconds to run (default: the scenario's)")
    command.add_argument("--no-meshcat", action="store_true",
                         help="run without the Meshcat display")
    command.add_argument(
        "--meshcat-host", default="localhost", metavar="HOST",
        help="the interface Meshcat listens on (default localhost: only "
             "this machine can open the page; '*' or an address opens it, "
             "and its controls, to the network)")
    command.add_argument(
        "--allow-remote-teleop", action="store_true",
        help="with `hw`, a teleop scenario and a --meshcat-host other than "
             "localhost: yes, let the network's browsers drive the real arm")
    command.add_argument("--log", metavar="F.npz", default=None,
                         help=LogHelp())
    command.add_argument(
        "--teach", metavar="OUT.yaml", default=None,
        help="record what the arm is shown, and write OUT.yaml, a scenario "
             "that replays it: a pose each time you ask (the page's "
             "button, the pad's A, Enter here; the page's drop button, X "
             "or `undo` drops the last), and with the scenario's teach: "
             "{path_every_mm, path_every_deg} the hand's path "
             "(docs/teach.md)")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pa10drake",
        description="Resolved motion rate control for the PA10-7C in Drake. "
                    "Without a command, runs `sim` on the default scenario.")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")

    sim = commands.add_parser(
        "sim", help="run the simulation diagram (figure 2-1)",
        description="Run the RMRC simulation diagram on a scenario.")
    _add_run_arguments(sim, default_scenario="the embedded default tour, "
                       "as diagrams/simulation.yaml")
    sim.add_argument("--plot", metavar="F.png", default=None,
                     help="plot joint angles, speeds, hand error and speed")
    sim.add_argument("--record", metavar="F.html", default=None,
                     help="save the run as one self-contained Meshcat replay")
    sim.add_argument("--rate", type=float, default=None,
                     help="target real-time rate (default 1 with Meshcat, "
                          "as fast as possible without; 0 = as fast as "
                          "possible)")
    sim.set_defaults(run=_sim, taught_arm=None)

    hw = commands.add_parser(
        "hw", help="run the same diagram on the real arm (figure 2-3)",
        description="Run the RMRC diagram with pa10vel in place of the "
                    "simulator: joint velocities to the PA10 driver over "
                    "LCM, measured angles back. Start `pa10drake driver` "
                    "first. Runs at real time.")
    _add_run_arguments(hw, default_scenario="the default tour on the "
                       "hardware path, as diagrams/hardware.yaml")
    hw.add_argument("--lcm-url", default=None,
                    help="LCM URL (default: the scenario's; ttl=0)")
    hw.add_argument(
        "--allow-no-deadman", action="store_true",
        help="yes, drive the real arm from the gamepad with deadman: false "
             "(no dead-man button)")
    hw.set_defaults(run=_hw, record=None, plot=None, rate=None)

    commands.add_parser(
        "ft-sensor", add_help=False,
        help="run the emulated wrist force/torque sensor process "
             "(`pa10drake ft-sensor --help`)",
        description="The emulated wrist force/torque sensor: lcmt_force_"
                    "torque from the driver's measured angles.")
    commands.add_parser(
        "driver", add_help=False,
        help="run the PA10 driver process (`pa10drake driver --help`)",
        description="The PA10 driver: the 1 kHz loop and all safety.")

    diagram = commands.add_parser(
        "diagram", help="draw the diagram's wiring (SVG, PNG or DOT)",
        description="Draw the wiring of the scenario's diagram, subsystems "
                    "named by their seed names (the specification's "
                    "figure 2-1).")
    _add_scenario_arguments(diagram, default_scenario="the default tour")
    diagram.add_argument("--out", required=True, metavar="F.svg",
                         help="output file: .svg or .png (needs graphviz's "
                              "dot) or .dot")
    diagram.add_argument("--depth", type=int, default=1,
                         help="levels of nested diagrams to open (default 1)")
    diagram.set_defaults(run=_diagram, duration=None)

    where = commands.add_parser(
        "where", help="print where the scenario starts: the tool's pose, "
                      "every checked pair's clearance",
        description="Print the scenario's start: its joint angles (solved "
                    "from initial_hand_pose if it has one), the tool frame "
                    "in the world, the clearance of every pair the "
                    "collision guard checks, nearest first, and how far "
                    "the tool point is from each obstacle it may touch.")
    _add_scenario_arguments(where, default_scenario="the default tour")
    where.set_defaults(run=_where, duration=None)

    info = commands.add_parser(
        "info", help="print the PA10 model summary: joints, limits, flange "
                     "pose at zero")
    info.set_defaults(run=_info)
    return parser


def main(argv=None) -> int:
    parser = _parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["driver"]:
        # The driver process parses its own options.
        from pa10drake.driver.main import main as driver_main
        return driver_main(argv[1:])
    if argv[:1] == ["ft-sensor"]:
        from pa10drake.force.emulated_sensor import main as sensor_main
        return sensor_main(argv[1:])
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["sim"] + argv)
    try:
        return args.run(args)
    except ValueError as e:
        print(f"pa10drake: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
