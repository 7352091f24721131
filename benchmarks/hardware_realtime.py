#!/usr/bin/env python3
"""Does the hardware diagram hold real time? Runs `pa10drake driver
--emulate` and `pa10drake hw` for 60 s inside a network namespace of its
own, for two cases, and prints what both report: the diagram's real-time
rate and late steps (a step more than one command period behind the wall
clock), the driver's late ticks and commands accepted, and the CPU time
`pa10drake hw` took per second of the run (a share of one core: what the
diagram costs, less sensitive to other load than the late steps, though
start-up and the wait for the driver are in it).

* tour: the default tour, looped (no sensor, no force loop);
* force: press and slide on the real arm (diagrams/hardware_press.yaml)
  with the emulated wrist sensor process (`pa10drake ft-sensor`, 1 kHz of
  lcmt_force_torque) beside it: the force loop (ft_receiver, ft_cond,
  force_stop, force_ctrl) in every 1 ms step.

Three processes on a machine of two cores: run it on a quiet one."""

import argparse
import platform
import re
import subprocess
import sys
import tempfile
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TOUR = """
arm: !HardwareArm {}
target: !Waypoints {loop: true}
duration: %(duration)s
"""
PRESS = ROOT / "diagrams" / "hardware_press.yaml"
PRESS_START = "0 45 0 100 0 35 0"
CASES = ("tour", "force")
# Runs its arguments (hw) and prints the CPU time they took.
HW_CPU = ("import resource, subprocess, sys; "
          "code = subprocess.call(sys.argv[1:]); "
          "usage = resource.getrusage(resource.RUSAGE_CHILDREN); "
          "print(f\"hw CPU: {usage.ru_utime + usage.ru_stime:.2f} s\"); "
          "sys.exit(code)")


def run_case(case, duration, tmp):
    """The two (three) processes' output lines for ``case``."""
    cli = f"{sys.executable} -m pa10drake.cli"
    # The driver and the sensor outlive hw (killed when it ends), which may
    # take longer than its duration.
    driver = f"{cli} driver --emulate --duration {duration + 60}"
    if case == "tour":
        scenario = Path(tmp) / "loop.yaml"
        scenario.write_text(TOUR % {"duration": duration})
        sensor = ""
    else:
        scenario = PRESS
        driver += f" --initial-positions-deg {PRESS_START}"
        sensor = (f"{cli} ft-sensor {scenario} --duration {duration + 60} "
                  f"> /dev/null & SENSOR=$!; ")
    script = (
        "ip link set lo up && ip route add 224.0.0.0/4 dev lo && "
        f"{driver} & DRIVER=$!; {sensor}"
        f"sleep 1; {sys.executable} -c '{HW_CPU}' "
        f"{cli} hw {scenario} --no-meshcat --duration {duration}; "
        "kill $DRIVER $SENSOR 2>/dev/null; wait")
    result = subprocess.run(["unshare", "-n", "sh", "-c", script],
                            capture_output=True, text=True)
    return result.returncode, (result.stdout + result.stderr).splitlines()


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=60.0)
    parser.add_argument("--case", choices=CASES, action="append",
                        help="run only this case (repeatable; default both)")
    args = parser.parse_args()
    print(f"Drake {metadata.version('drake')}, Python "
          f"{platform.python_version()}, {args.duration:g} s per case")
    summary = []
    returncode = 0
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.case or CASES:
            code, lines = run_case(case, args.duration, tmp)
            returncode = returncode or code
            print(f"== {case}")
            for line in lines:
                if any(words in line for words in (
                        "× real time)", "late steps", "driver: stopped",
                        "Error")):
                    print("  " + line.strip())
            text = "\n".join(lines)
            rate = re.search(r"\(([\d.]+)× real time\)", text)
            late = re.search(r"behind real time\): (\d+) of (\d+)", text)
            cpu = re.search(r"hw CPU: ([\d.]+) s", text)
            seconds = float(cpu.group(1)) if cpu else float("nan")
            summary.append((case, rate.group(1) if rate else "?",
                            f"{late.group(1)} of {late.group(2)}"
                            if late else "?", seconds / args.duration))
    print(f"{'case':8} {'rate':>6}  {'hw CPU':>11}  late steps")
    for case, rate, late, cpu in summary:
        print(f"{case:8} {rate:>5}×  {cpu:6.0%} core  {late}")
    return returncode


if __name__ == "__main__":
    sys.exit(main())
