"""``pa10drake driver``: the PA10 driver process.

    pa10drake driver --emulate [--lcm-url U] [--rate HZ] [--timeout-ms MS]
        [--initial-positions-deg Q1 … Q7] [--duration S]
        [--realtime-priority P]

(also ``python -m pa10drake.driver.main``). Reads ``lcmt_pa10_command`` on
PA10_COMMAND, publishes ``lcmt_pa10_status`` on PA10_STATUS every tick, and
on SIGINT/SIGTERM (or after ``--duration``) ramps the arm to zero and exits
0; it exits 1 if it ended in FAULT or could not open LCM or set the
real-time priority, 2 on a usage error (including a missing ``--emulate``).
"""

import argparse
import os
import signal
import sys

import lcm
import numpy as np

from pa10drake.driver.driver import (
    COMMAND_CHANNEL, DEFAULT_RATE, DEFAULT_TIMEOUT, STATUS_CHANNEL,
    DriverCore, LcmDriverLoop)
from pa10drake.driver.emulator import EmulatedPa10
from pa10drake.lcmtypes import lcmt_pa10_status
from pa10drake.pa10 import NUM_JOINTS
from pa10drake.scenario import DEFAULT_LCM_URL

DEFAULT_INITIAL_POSITIONS_DEG = (0.0, 30.0, 0.0, 90.0, 0.0, 60.0, 0.0)
_PROG = "pa10drake driver"


def _parser():
    parser = argparse.ArgumentParser(
        prog=_PROG,
        description="The PA10 driver: a 1 kHz loop that takes joint velocity "
        f"commands on {COMMAND_CHANNEL}, enforces the watchdog, speed, "
        "acceleration and position limits, drives the arm and publishes "
        f"its status on {STATUS_CHANNEL}. Only the emulated arm is "
        "available: the vendor's 1 ms control library is commercial and "
        "not shipped.")
    parser.add_argument(
        "--emulate", action="store_true",
        help="drive the emulated PA10 (required: there is no vendor "
        "backend here)")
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
        default=list(DEFAULT_INITIAL_POSITIONS_DEG), metavar="Q",
        help="the emulated arm's starting joint angles S1..W2 (default "
        + " ".join(f"{q:g}" for q in DEFAULT_INITIAL_POSITIONS_DEG) + ")")
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S",
        help="stop (ramping to zero) after this many seconds (default: run "
        "until SIGINT/SIGTERM)")
    parser.add_argument(
        "--realtime-priority", type=int, default=None, metavar="P",
        help="run the loop under SCHED_FIFO at this priority (1-99; needs "
        "the privilege), which keeps the 1 ms ticks on time on a busy "
        "machine (default: ordinary scheduling)")
    return parser


def main(argv=None) -> int:
    """Runs the driver; returns the process exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    if not args.emulate:
        print(f"{_PROG}: no vendor backend exists here (the PA-10 high-speed "
              "control software is a commercial library that is not "
              "available); run with --emulate to drive the emulated arm",
              file=sys.stderr)
        return 2
    if not args.rate > 0:
        parser.error(f"--rate must be > 0, got {args.rate}")
    if not args.timeout_ms > 0:
        parser.error(f"--timeout-ms must be > 0, got {args.timeout_ms}")
    if args.duration is not None and not args.duration >= 0:
        parser.error(f"--duration must be >= 0, got {args.duration}")
    try:
        backend = EmulatedPa10(np.deg2rad(args.initial_positions_deg))
    except ValueError as e:
        parser.error(str(e))
    try:
        lc = lcm.LCM(args.lcm_url)
    except RuntimeError as e:
        print(f"{_PROG}: cannot open LCM {args.lcm_url}: {e}",
              file=sys.stderr)
        return 1
    if args.realtime_priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO,
                                  os.sched_param(args.realtime_priority))
        except OSError as e:
            print(f"{_PROG}: cannot set SCHED_FIFO priority "
                  f"{args.realtime_priority}: {e}", file=sys.stderr)
            return 1
    core = DriverCore(backend, period=1.0 / args.rate,
                      timeout=args.timeout_ms / 1e3)
    loop = LcmDriverLoop(core, lc)

    def stop(signum, frame):
        core.request_stop(signal.Signals(signum).name)

    previous = {s: signal.signal(s, stop)
                for s in (signal.SIGINT, signal.SIGTERM)}
    print(f"{_PROG}: emulated PA10 on {args.lcm_url}, {args.rate:g} Hz, "
          f"command timeout {args.timeout_ms:g} ms; {COMMAND_CHANNEL} in, "
          f"{STATUS_CHANNEL} out", flush=True)
    try:
        status = loop.run(duration=args.duration)
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        loop.close()
        backend.close()
    print(f"{_PROG}: stopped ({core.stop_reason}): {loop.ticks} ticks, "
          f"{loop.late_ticks} late (> {0.5e3 / args.rate:g} ms), worst "
          f"lateness {loop.worst_lateness * 1e3:.3f} ms; "
          f"{status.num_commands_accepted} commands accepted, "
          f"{status.num_commands_rejected} refused", flush=True)
    if core.state == lcmt_pa10_status.FAULT:
        print(f"{_PROG}: ended in FAULT: {status.message}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
