#!/usr/bin/env python3
"""Does the hardware diagram hold real time? Runs `pa10drake driver
--emulate` and `pa10drake hw` (the default tour, looped) for 60 s inside a
network namespace of its own, and prints what both report: the diagram's
real-time rate and late steps (a step more than one command period behind
the wall clock), the driver's late ticks and commands accepted."""

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

TOUR = """
arm: !HardwareArm {}
target: !Waypoints {loop: true}
duration: %(duration)s
"""


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=60.0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        scenario = Path(tmp) / "loop.yaml"
        scenario.write_text(TOUR % {"duration": args.duration})
        cli = f"{sys.executable} -m pa10drake.cli"
        script = (
            "ip link set lo up && ip route add 224.0.0.0/4 dev lo && "
            f"{cli} driver --emulate --duration {args.duration + 6} & "
            f"sleep 1; {cli} hw {scenario} --no-meshcat; wait")
        result = subprocess.run(["unshare", "-n", "sh", "-c", script],
                                capture_output=True, text=True)
    for line in (result.stdout + result.stderr).splitlines():
        if any(word in line for word in ("real time", "late", "stopped")):
            print(line)
    return result.returncode


if __name__ == "__main__":
    sys.exit(main())
