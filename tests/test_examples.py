"""The examples run as a user runs them."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def run(name, *args):
    return subprocess.run([sys.executable, str(EXAMPLES / name), *args],
                          capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize("name", sorted(p.name for p in EXAMPLES.glob("*.py")))
def test_help(name):
    result = run(name, "--help")
    assert result.returncode == 0, result.stderr
    assert "usage:" in result.stdout


def test_change_speed_slows_the_hand():
    result = run("change_speed.py", "--v-m", "50")
    assert result.returncode == 0, result.stderr
    speeds = [float(s) for s in re.findall(r"is ([\d.]+) mm/s", result.stdout)]
    assert speeds[0] > 100
    assert speeds[1] == pytest.approx(50.0, abs=0.5)


def test_two_bases_reach_the_same_world_pose():
    result = run("two_bases.py", "--duration", "12")
    assert result.returncode == 0, result.stderr
    errors = [float(e) for e in re.findall(r"error ([\d.]+) mm", result.stdout)]
    assert len(errors) == 2 and max(errors) < 1.0
    angles = re.findall(r"joint angles \(deg\) (.*)", result.stdout)
    assert angles[0] != angles[1]


def test_teach_and_replay_follows_the_taught_path(tmp_path):
    out = tmp_path / "taught.yaml"
    result = run("teach_and_replay.py", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert len(re.findall(r"taught pose \d: ", result.stdout)) == 3
    distance, end = map(float, re.search(
        r"at most ([\d.]+) mm from the taught path, ([\d.]+) mm from its "
        r"end", result.stdout).groups())
    assert distance < 2.0 and end < 1.0
    assert out.read_text().startswith("# taught by")
