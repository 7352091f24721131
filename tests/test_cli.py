"""The pa10drake command as a user runs it."""

import subprocess
import sys


def run(*args):
    return subprocess.run([sys.executable, "-m", "pa10drake.cli", *args],
                          capture_output=True, text=True, timeout=300)


def test_help_lists_commands():
    result = run("--help")
    assert result.returncode == 0
    assert "info" in result.stdout


def test_info_prints_joints_and_flange():
    result = run("info")
    assert result.returncode == 0, result.stderr
    for name in ("S1", "S2", "S3", "E1", "E2", "W1", "W2"):
        assert name in result.stdout
    assert "0.0 0.0 1327.0" in result.stdout
