"""The ``pa10drake`` command."""

import argparse
import sys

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


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pa10drake",
        description="Resolved motion rate control for the PA10-7C in Drake.")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    info = commands.add_parser(
        "info", help="print the PA10 model summary: joints, limits, flange "
                     "pose at zero")
    info.set_defaults(run=_info)
    return parser


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args(["info"] + list(argv or sys.argv[1:]))
    return args.run(args)


if __name__ == "__main__":
    sys.exit(main())
