"""The ``pa10drake`` command."""

import argparse
import sys
import time

import numpy as np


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


def _collect_log(diagram, context):
    from pa10drake.station import LOGGED_SIGNALS
    arrays = {}
    loggers = {system.get_name() for system in diagram.GetSystems()}
    for name in LOGGED_SIGNALS:
        if f"log_{name}" not in loggers:  # the guard's, with collision: null
            continue
        log = diagram.GetSubsystemByName(f"log_{name}").FindLog(context)
        arrays["t"] = log.sample_times()
        arrays[name] = log.data().T
    for name in ("state", "min_distance", "active_constraints",
                 "force_status", "stopped"):
        if name in arrays:
            arrays[name] = arrays[name][:, 0]
    return arrays


def _start_meshcat(scenario, args):
    if args.no_meshcat or not scenario.meshcat:
        if args.record:
            raise ValueError("--record needs Meshcat (drop --no-meshcat)")
        return None
    from pydrake.geometry import StartMeshcat
    meshcat = StartMeshcat()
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
    """"waypoint i/n" of move, or "" when the target comes from sliders."""
    from pa10drake.scenario import Waypoints
    if not isinstance(scenario.target, Waypoints):
        return ""
    return (f"waypoint {move.waypoint_index(move_context) + 1}/"
            f"{len(scenario.target.poses)}")


def _run(simulator, scenario, move, move_context):
    """Advances to the scenario's duration, with a progress line when the
    run is slower than real time; returns the wall time."""
    start = time.monotonic()
    last_report = start
    t = 0.0
    interactive = sys.stderr.isatty()
    while t < scenario.duration - 1e-9:
        t = min(t + 0.1, scenario.duration)
        simulator.AdvanceTo(t)
        now = time.monotonic()
        if now - last_report >= 1.0 and now - start > t * 1.05:
            last_report = now
            line = (f"t = {t:6.1f} / {scenario.duration:.1f} s   "
                    f"{_waypoint_text(scenario, move, move_context)}   "
                    f"{t / (now - start):.2f}× real time")
            print(("\r" if interactive else "") + line,
                  end="" if interactive else "\n", file=sys.stderr,
                  flush=True)
    if interactive and last_report > start:
        print(file=sys.stderr)
    return time.monotonic() - start


def _execute(args, scenario, *, command) -> int:
    """Builds the scenario's diagram and runs it: `sim` and `hw` alike."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
    from pa10drake.plotting import PlotLog
    from pa10drake.scenario import HardwareArm, PoseTeleop
    from pa10drake.station import MakeRmrcDiagram

    hardware = isinstance(scenario.arm, HardwareArm)
    meshcat = _start_meshcat(scenario, args)
    want_log = args.log is not None or getattr(args, "plot", None) is not None
    diagram = MakeRmrcDiagram(scenario, meshcat, log=want_log)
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
    try:
        simulator.Initialize()
    except RuntimeError as e:
        if "Timed out" not in str(e):
            raise
        raise ValueError(
            f"no status from the PA10 driver on PA10_STATUS at "
            f"{scenario.arm.lcm.lcm_url} within {scenario.arm.wait_timeout} s; "
            f"is `pa10drake driver --emulate` running?") from None
    context = simulator.get_context()
    move = diagram.GetSubsystemByName(
        "pose_slider" if isinstance(scenario.target, PoseTeleop) else "move")
    move_context = move.GetMyContextFromRoot(context)
    late = _count_late_steps(simulator, scenario) if hardware else None

    wall = _run(simulator, scenario, move, move_context)
    print(f"{command}: {scenario.duration:.1f} s in {wall:.1f} s "
          f"({scenario.duration / wall:.2f}× real time)")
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
        arrays = _collect_log(diagram, context)
        arrivals = int(np.sum(np.diff(arrays["state"]) > 0.5))
        print(f"arrivals: {arrivals}; final "
              f"{_waypoint_text(scenario, move, move_context) or 'target'}")
        if "min_distance" in arrays:
            active = arrays["active_constraints"]
            print(f"clearance: smallest {arrays['min_distance'].min():.1f} "
                  f"mm (safety {scenario.collision.safety_distance_mm:g} "
                  f"mm); guard constraints active in "
                  f"{np.count_nonzero(active > 0)} of {active.size} steps "
                  f"(at most {int(active.max())} at once), arm stopped by "
                  f"the guard in {np.count_nonzero(active < 0)}")
        if args.log is not None:
            np.savez(args.log, **arrays)
            print(f"log: {args.log}")
        if getattr(args, "plot", None) is not None:
            PlotLog(arrays, args.plot, v_m=scenario.frm_ctrl.v_m,
                    safety_distance=None if scenario.collision is None
                    else scenario.collision.safety_distance_mm,
                    title=f"pa10drake {command} "
                          f"{args.scenario or '(default)'}")
            print(f"plot: {args.plot}")
    _wait_for_ctrl_c(meshcat)
    return 0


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
    from pa10drake.scenario import HardwareArm
    scenario = _load_scenario(args)
    # Any scenario runs on the hardware path here (its arm becomes pa10vel).
    if not isinstance(scenario.arm, HardwareArm):
        scenario.arm = HardwareArm()
    if args.lcm_url is not None:
        scenario.arm.lcm.lcm_url = args.lcm_url
    return _execute(args, scenario, command="hw")


def _diagram(args) -> int:
    from pa10drake.diagram_picture import RenderDiagram
    scenario = _load_scenario(args)
    out = RenderDiagram(scenario, args.out, max_depth=args.depth)
    print(f"diagram: {out}")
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
    command.add_argument("--log", metavar="F.npz", default=None,
                         help="write t, th, vel, frame, target, state, "
                              "diagnostics, min_distance and "
                              "active_constraints arrays")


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
    sim.set_defaults(run=_sim)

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
    hw.set_defaults(run=_hw, record=None, plot=None, rate=None)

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
