"""``pa10drake driver``: the PA10 driver process.

    pa10drake driver (--emulate | --backend MODULE:CLASS|NAME
                      [--backend-option KEY=VALUE ...])
        [--lcm-url U] [--rate HZ] [--timeout-ms MS]
        [--initial-positions-deg Q1 … Q7] [--duration S]
        [--realtime-priority P]
    pa10drake driver --list-backends
    pa10drake driver --check-backend MODULE:CLASS|NAME
        [--backend-option KEY=VALUE ...] [--check-ticks N]
        [--check-motion [--yes]] [--rate HZ] [--realtime-priority P]

(also ``python -m pa10drake.driver.main``). Reads ``lcmt_pa10_command`` on
PA10_COMMAND, publishes ``lcmt_pa10_status`` on PA10_STATUS every tick, and
on SIGINT/SIGTERM (or after ``--duration``) ramps the arm to zero and exits
0. A fault of the backend latches FAULT: zero is sent from then on, the
fault's words go to stderr at once, and the driver keeps publishing its
status (state FAULT, the words in ``message``) until it is stopped, then
exits 1. It also exits 1 if it could not open LCM, set the real-time
priority, or start the backend (its words on stderr), and 2 on a usage
error (no backend chosen, a backend or option that does not exist).
``--check-backend`` runs the contract checks (pa10drake.driver.conformance)
and exits 0 only if all pass, else 1 naming each that failed.
"""

import argparse
import os
import signal
import sys

import lcm
import numpy as np

from pa10drake.driver.conformance import (
    DEFAULT_TICKS, MOTION_ANGLE, MOTION_JOINT, MOTION_SPEED, Check,
    CheckBackend, LimitChecks)
from pa10drake.driver.driver import (
    COMMAND_CHANNEL, DEFAULT_RATE, DEFAULT_TIMEOUT, STATUS_CHANNEL,
    DriverCore, LcmDriverLoop)
from pa10drake.driver.emulator import EmulatedPa10
from pa10drake.driver.plugins import (
    ENTRY_POINT_GROUP, BackendSpecError, BackendStartError,
    LoadBackendClass, MakeBackend, ParseBackendOptions, RegisteredBackends)
from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.pa10 import JOINT_NAMES, NUM_JOINTS
from pa10drake.scenario import DEFAULT_LCM_URL

DEFAULT_INITIAL_POSITIONS_DEG = (0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0)
_PROG = "pa10drake driver"
_MIN_CHECK_TICKS = 100


def _parser():
    parser = argparse.ArgumentParser(
        prog=_PROG,
        description="The PA10 driver: a 1 kHz loop that takes joint velocity "
        f"commands on {COMMAND_CHANNEL}, enforces the watchdog, speed, "
        "acceleration and position limits, drives the arm through its "
        f"backend and publishes its status on {STATUS_CHANNEL}. The "
        "project ships one backend, the emulated arm (the vendor's 1 ms "
        "control library is commercial and not shipped); yours plugs in "
        "with --backend (docs/real_arm.md, 'Writing a backend').")
    which = parser.add_mutually_exclusive_group()
    which.add_argument(
        "--emulate", action="store_true",
        help="drive the emulated PA10 (pa10drake.driver.emulator)")
    which.add_argument(
        "--backend", metavar="MODULE:CLASS|NAME",
        help="drive the arm through this Pa10Backend: a class imported "
        "from the Python path, or a backend registered under the "
        f"entry-point group {ENTRY_POINT_GROUP} (--list-backends)")
    which.add_argument(
        "--list-backends", action="store_true",
        help=f"list the backends registered under {ENTRY_POINT_GROUP} "
        "(name, target) and exit")
    which.add_argument(
        "--check-backend", metavar="MODULE:CLASS|NAME",
        help="check a backend against the driver's contract (limits, "
        "readings, the time of each read and write against the tick, a "
        "still arm under zero commands, close()), one PASS/FAIL line "
        "each; exit 0 only if all pass. Only zero velocities are sent "
        "unless --check-motion")
    parser.add_argument(
        "--backend-option", action="append", default=[],
        metavar="KEY=VALUE",
        help="a keyword argument (a string) for the backend's constructor; "
        "repeat for more")
    parser.add_argument(
        "--check-ticks", type=int, default=DEFAULT_TICKS, metavar="N",
        help=f"--check-backend: ticks the arm is held still and timed "
        f"(default {DEFAULT_TICKS}, at least {_MIN_CHECK_TICKS})")
    parser.add_argument(
        "--check-motion", action="store_true",
        help=f"--check-backend: also move {JOINT_NAMES[MOTION_JOINT]} by "
        f"{np.rad2deg(MOTION_ANGLE):g} degree at {MOTION_SPEED:g} rad/s "
        "(away from its nearer limit) and back, through the driver's "
        "safety logic, after you type yes")
    parser.add_argument(
        "--yes", action="store_true",
        help="--check-motion: move without asking")
    parser.add_argument(
        "--lcm-url", default=DEFAULT_LCM_URL,
        help=f"LCM provider URL (default {DEFAULT_LCM_URL})")
    parser.add_argument(
        "--rate", type=float, default=DEFAULT_RATE, metavar="HZ",
        help=f"loop rate (default {DEFAULT_RATE:g})")
    parser.add_argument(
        "--timeout-ms", type=float, default=DEFAULT_TIMEOUT * 1e3,
        metavar="MS",
        help="command timeout of the watchdog (default "
        f"{DEFAULT_TIMEOUT * 1e3:g})")
    parser.add_argument(
        "--initial-positions-deg", type=float, nargs=NUM_JOINTS,
        default=None, metavar="Q",
        help="--emulate only: the emulated arm's starting joint angles "
        "S1..W2 (default "
        + " ".join(f"{q:g}" for q in DEFAULT_INITIAL_POSITIONS_DEG) + ")")
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S",
        help="stop (ramping to zero) after this many seconds (default: run "
        "until SIGINT/SIGTERM)")
    parser.add_argument(
        "--realtime-priority", type=int, default=None, metavar="P",
        help="run the loop (or the checks) under SCHED_FIFO at this "
        "priority (1-99; needs the privilege), which keeps the 1 ms ticks "
        "on time on a busy machine (default: ordinary scheduling)")
    return parser


def _usage_errors(args):
    """What is wrong with the combination of options, in words."""
    errors = []
    if not (args.emulate or args.backend or args.list_backends
            or args.check_backend):
        errors.append("choose the arm: --emulate (the emulated PA10; no "
                      "vendor backend ships with pa10drake, the vendor's "
                      "1 ms library being commercial) or --backend "
                      "MODULE:CLASS|NAME for yours (--list-backends lists "
                      "the registered ones)")
    if args.initial_positions_deg is not None and not args.emulate:
        errors.append("--initial-positions-deg applies only to --emulate "
                      "(the emulated arm's start; a real arm is where it "
                      "is)")
    if args.backend_option and not (args.backend or args.check_backend):
        errors.append("--backend-option needs --backend or --check-backend")
    if not args.check_backend:
        for given, name in ((args.check_motion, "--check-motion"),
                            (args.yes, "--yes"),
                            (args.check_ticks != DEFAULT_TICKS,
                             "--check-ticks")):
            if given:
                errors.append(f"{name} needs --check-backend")
    if args.yes and not args.check_motion:
        errors.append("--yes answers --check-motion's question; give "
                      "--check-motion too")
    if args.check_ticks < _MIN_CHECK_TICKS:
        errors.append(f"--check-ticks must be >= {_MIN_CHECK_TICKS}, got "
                      f"{args.check_ticks}")
    if not args.rate > 0:
        errors.append(f"--rate must be > 0, got {args.rate}")
    if not args.timeout_ms > 0:
        errors.append(f"--timeout-ms must be > 0, got {args.timeout_ms}")
    if args.duration is not None and not args.duration >= 0:
        errors.append(f"--duration must be >= 0, got {args.duration}")
    return errors


def _list_backends():
    registered = RegisteredBackends()
    if not registered:
        print(f"no backends registered under {ENTRY_POINT_GROUP}")
        return 0
    width = max(len(name) for name in registered)
    for name, target in registered.items():
        print(f"{name:<{width}}  {target}")
    return 0


def _backend_words(spec):
    """The backend as the driver's lines name it."""
    target = RegisteredBackends().get(spec) if ":" not in spec else None
    return f"backend {spec}" + (f" ({target})" if target else "")


def _make_backend(spec, options):
    """Constructs the named backend (BackendSpecError, BackendStartError)."""
    return MakeBackend(LoadBackendClass(spec), options, spec=spec)


def _set_realtime_priority(priority):
    """None, or why SCHED_FIFO at ``priority`` could not be set."""
    if priority is None:
        return None
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as e:
        return f"cannot set SCHED_FIFO priority {priority}: {e}"
    return None


def _confirm_motion():
    """Asks on stdin; returns None if the answer was yes, else why not."""
    print(f"--check-motion moves {JOINT_NAMES[MOTION_JOINT]} by "
          f"{np.rad2deg(MOTION_ANGLE):g} degree at {MOTION_SPEED:g} rad/s "
          "and back. Keep the emergency stop within reach. Type yes to "
          "move the arm: ", end="", flush=True)
    answer = sys.stdin.readline()
    if answer.strip() == "yes":
        return None
    return (f"not run: the answer was {answer.strip()!r}, not 'yes'"
            if answer else "not run: no answer on stdin (type yes, or pass "
            "--yes)")


def _check(args, options) -> int:
    spec = args.check_backend
    error = _set_realtime_priority(args.realtime_priority)
    if error:
        print(f"{_PROG}: {error}", file=sys.stderr)
        return 1
    refusal = None
    if args.check_motion and not args.yes:
        refusal = _confirm_motion()
    words = _backend_words(spec)
    print(f"{_PROG}: checking {words}: {args.check_ticks} ticks at "
          f"{args.rate:g} Hz, zero velocities"
          + (f", then {JOINT_NAMES[MOTION_JOINT]} moved"
             if args.check_motion and refusal is None else ""), flush=True)
    backend = _make_backend(spec, options)
    results = CheckBackend(
        backend, ticks=args.check_ticks, period=1.0 / args.rate,
        motion=args.check_motion and refusal is None,
        report=lambda line: print(line, flush=True))
    if refusal is not None:
        results.append(Check("motion", False, refusal))
        print(results[-1].line(), flush=True)
    failed = [check.name for check in results if not check.passed]
    if failed:
        print(f"{_PROG}: {words} failed {len(failed)} of {len(results)} "
              f"checks: {', '.join(failed)}", file=sys.stderr)
        return 1
    print(f"{_PROG}: {words} passed all {len(results)} checks")
    return 0


class _FaultAnnouncingLoop(LcmDriverLoop):
    """The LCM loop, saying on stderr when the backend's fault latches."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._announced = False

    def step(self) -> lcmt_pa10_status:
        status = super().step()
        if status.state == lcmt_pa10_status.FAULT and not self._announced:
            self._announced = True
            print(f"{_PROG}: FAULT (latched, zero velocity sent from now "
                  f"on; restart the driver to clear it): {status.message}",
                  file=sys.stderr, flush=True)
        return status


def _drive(args, lc, backend, words) -> int:
    """Runs the loop on ``lc`` (an lcm.LCM) with a constructed backend;
    closes the backend at the end."""
    try:
        problems = [c for c in LimitChecks(backend) if not c.passed]
        if problems:
            print(f"{_PROG}: {words} does not fit the driver: "
                  + "; ".join(c.line() for c in problems)
                  + f" (`{_PROG} --check-backend` checks the whole contract)",
                  file=sys.stderr)
            return 1
        try:
            core = DriverCore(backend, period=1.0 / args.rate,
                              timeout=args.timeout_ms / 1e3)
        except Exception as e:  # Whatever the backend's properties raise.
            print(f"{_PROG}: {words} does not fit the driver: "
                  f"{type(e).__name__}: {e}", file=sys.stderr)
            return 1
        loop = _FaultAnnouncingLoop(core, lc)

        def stop(signum, frame):
            core.request_stop(signal.Signals(signum).name)

        previous = {s: signal.signal(s, stop)
                    for s in (signal.SIGINT, signal.SIGTERM)}
        print(f"{_PROG}: {words} on {args.lcm_url}, {args.rate:g} Hz, "
              f"command timeout {args.timeout_ms:g} ms; {COMMAND_CHANNEL} "
              f"in, {STATUS_CHANNEL} out", flush=True)
        try:
            status = loop.run(duration=args.duration)
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)
            loop.close()
    finally:
        try:
            backend.close()
        except Exception as e:  # Whatever the backend raises: say it.
            print(f"{_PROG}: {words}: close() raised {type(e).__name__}: "
                  f"{e}", file=sys.stderr)
    print(f"{_PROG}: stopped ({core.stop_reason}): {loop.ticks} ticks, "
          f"{loop.late_ticks} late (> {0.5e3 / args.rate:g} ms), worst "
          f"lateness {loop.worst_lateness * 1e3:.3f} ms; "
          f"{status.num_commands_accepted} commands accepted, "
          f"{status.num_commands_rejected} refused", flush=True)
    if core.state == lcmt_pa10_status.FAULT:
        print(f"{_PROG}: ended in FAULT: {status.message}", file=sys.stderr)
        return 1
    return 0


def _usage_error(parser, message) -> int:
    """Prints the usage and what was wrong, as argparse does; returns 2."""
    parser.print_usage(sys.stderr)
    print(f"{_PROG}: error: {message}", file=sys.stderr)
    return 2


def main(argv=None) -> int:
    """Runs the driver (or lists or checks backends); returns the process
    exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    errors = _usage_errors(args)
    if errors:
        return _usage_error(parser, "; ".join(errors))
    if args.list_backends:
        return _list_backends()
    try:
        options = ParseBackendOptions(args.backend_option)
        if args.check_backend:
            return _check(args, options)
        # Before the arm is touched: LCM and the priority, which can fail.
        try:
            lc = lcm.LCM(args.lcm_url)
        except RuntimeError as e:
            print(f"{_PROG}: cannot open LCM {args.lcm_url}: {e}",
                  file=sys.stderr)
            return 1
        error = _set_realtime_priority(args.realtime_priority)
        if error:
            print(f"{_PROG}: {error}", file=sys.stderr)
            return 1
        if args.emulate:
            try:
                backend = EmulatedPa10(np.deg2rad(
                    args.initial_positions_deg
                    if args.initial_positions_deg is not None
                    else DEFAULT_INITIAL_POSITIONS_DEG))
            except ValueError as e:
                return _usage_error(parser, str(e))
            return _drive(args, lc, backend, "emulated PA10")
        backend = _make_backend(args.backend, options)
        return _drive(args, lc, backend, _backend_words(args.backend))
    except BackendSpecError as e:
        return _usage_error(parser, str(e))
    except BackendStartError as e:
        print(f"{_PROG}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
