"""The PA10 model file and pa10.py against the vendor data and a DH model."""

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from dh_model import dh_flange_pose, rotation_angle
from pa10drake.frames import frame_from_transform
from pa10drake.pa10 import (
    FLANGE_FRAME_NAME, JOINT_NAMES, POSITION_LIMITS, VELOCITY_LIMITS,
    MakePa10Plant, ModelFile)

REPO = Path(__file__).resolve().parent.parent


def test_joint_names_limits_and_order():
    plant = MakePa10Plant()
    assert plant.is_finalized()
    assert plant.num_positions() == 7
    for i, name in enumerate(JOINT_NAMES):
        joint = plant.GetJointByName(name)
        # pa10fk writes th straight into the plant's positions.
        assert joint.position_start() == i
        assert joint.position_upper_limits()[0] == pytest.approx(
            POSITION_LIMITS[i])
        assert joint.position_lower_limits()[0] == pytest.approx(
            -POSITION_LIMITS[i])
        assert joint.velocity_upper_limits()[0] == pytest.approx(
            VELOCITY_LIMITS[i])
    np.testing.assert_allclose(
        np.rad2deg(POSITION_LIMITS), [177, 94, 174, 137, 255, 165, 255])
    np.testing.assert_allclose(
        VELOCITY_LIMITS, [1, 1, 1, 2, 2 * np.pi, 2 * np.pi, 2 * np.pi])


def test_joint_axes_roll_pitch_alternate():
    plant = MakePa10Plant()
    expected = ([0, 0, 1], [0, 1, 0]) * 3 + ([0, 0, 1],)
    for name, axis in zip(JOINT_NAMES, expected):
        np.testing.assert_allclose(
            plant.GetJointByName(name).revolute_axis(), axis)


def test_masses_are_the_recorded_ones():
    plant = MakePa10Plant()
    masses = [plant.GetBodyByName(n).default_mass()
              for n in ["base"] + [f"link{i}" for i in range(1, 8)]]
    np.testing.assert_allclose(
        masses, [3.04, 9.78, 8.41, 3.52, 4.31, 3.45, 1.46, 0.24])


def test_flange_at_zero_pose_is_1327_mm_up():
    plant = MakePa10Plant()
    context = plant.CreateDefaultContext()
    frame = frame_from_transform(
        plant.GetFrameByName(FLANGE_FRAME_NAME).CalcPoseInWorld(context))
    np.testing.assert_allclose(frame[9:], [0, 0, 1327.0], atol=1e-9)
    np.testing.assert_allclose(frame[:9], np.eye(3).reshape(-1), atol=1e-12)
    np.testing.assert_allclose(dh_flange_pose(np.zeros(7))[:3, 3],
                               [0, 0, 1327.0], atol=1e-9)


def test_plant_matches_dh_table_at_random_poses():
    plant = MakePa10Plant()
    context = plant.CreateDefaultContext()
    flange = plant.GetFrameByName(FLANGE_FRAME_NAME)
    rng = np.random.default_rng(2)
    for _ in range(300):
        q = rng.uniform(-POSITION_LIMITS, POSITION_LIMITS)
        plant.SetPositions(context, q)
        X = flange.CalcPoseInWorld(context)
        T = dh_flange_pose(q)
        np.testing.assert_allclose(X.translation() * 1000, T[:3, 3],
                                   atol=1e-6)
        assert rotation_angle(X.rotation().matrix().T @ T[:3, :3]) < 1e-9


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """The wheel pip builds of this checkout with this Python."""
    # Built from a copy: pip builds in the source tree, and the checkout may
    # be in use by another run (CI tests two Pythons at once).
    tmp = tmp_path_factory.mktemp("wheel")
    source = tmp / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(
        ".git", ".venv*", "build", "*.egg-info", "*.so", "__pycache__",
        ".hypothesis", ".pytest_cache", "out", ".ci-logs"))
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet",
         "-w", str(tmp), str(source)],
        check=True)
    (built,) = tmp.glob("pa10drake-*.whl")
    return built


def test_model_loads_from_an_installed_wheel(wheel, tmp_path):
    # One wheel for every supported CPython: the kernels use the stable ABI.
    assert "-cp311-abi3-" in wheel.name
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        assert "pa10drake/models/pa10.urdf" in names
        assert "pa10drake/models/package.xml" in names
        # Every room of the package (pyproject's list), with its systems.
        for module in ("rmrc/jacobian_inverse.py", "guard/collision_guard.py",
                       "force/wrench_conditioner.py", "teleop/gamepad_target.py",
                       "display/pa10disp.py", "hardware/pa10vel.py",
                       "systems/__init__.py", "driver/driver.py",
                       "lcmtypes/lcmt_pa10_status.py"):
            assert f"pa10drake/{module}" in names
        # The compiled per-step arithmetic is in the wheel.
        assert "pa10drake/_kernels.abi3.so" in names
        archive.extractall(site)
    script = (
        "import pa10drake, pa10drake.pa10 as m, pa10drake._kernels as k;"
        "p = m.MakePa10Plant();"
        "print(pa10drake.__file__); print(m.ModelFile()); print(p.num_positions());"
        "print(k.__file__); print(k.all_finite(m.POSITION_LIMITS))")
    env = dict(os.environ, PYTHONPATH=str(site))
    out = subprocess.run([sys.executable, "-c", script], cwd=tmp_path,
                         env=env, check=True, capture_output=True,
                         text=True).stdout.split()
    assert out[0].startswith(str(site))
    assert out[1] == str(site / "pa10drake" / "models" / "pa10.urdf")
    assert out[2] == "7"
    assert out[3].startswith(str(site)) and out[4] == "True"


def python_paths(python):
    """(version, purelib) of another interpreter."""
    out = subprocess.run(
        [str(python), "-c", "import sys, sysconfig; print(sys.version.split()[0]);"
         "print(sysconfig.get_paths()['purelib'])"],
        check=True, capture_output=True, text=True).stdout.split()
    return out[0], Path(out[1])


@pytest.mark.skipif(not (os.environ.get("PA10_OTHER_PYTHON")
                         or os.environ.get("CI")),
                    reason="PA10_OTHER_PYTHON (another supported Python with "
                           "Drake, as CI sets) not given")
def test_wheel_built_here_runs_the_loop_on_another_python(wheel, tmp_path):
    """The wheel this Python built, installed into a fresh venv of another
    CPython (CI: 3.13 and 3.11, each the other's) with no compiler on hand,
    runs the default tour the same as this Python does."""
    other = Path(os.environ["PA10_OTHER_PYTHON"])
    version, other_site = python_paths(other)
    assert version.split(".")[:2] != [str(v) for v in sys.version_info[:2]]
    fresh = tmp_path / "fresh"
    subprocess.run([str(other), "-m", "venv", str(fresh)], check=True)
    no_compiler = dict(os.environ, CC="/bin/false", CXX="/bin/false")
    subprocess.run(
        [str(fresh / "bin" / "python"), "-m", "pip", "install", "--quiet",
         "--no-deps", "--no-index", "--only-binary=:all:", str(wheel)],
        check=True, env=no_compiler)
    # Drake, numpy, lcm and the rest from the other Python's own venv (saves
    # a download of Drake); pa10drake itself only from the wheel.
    _, fresh_site = python_paths(fresh / "bin" / "python")
    (fresh_site / "dependencies.pth").write_text(f"{other_site}\n")
    where = subprocess.run(
        [str(fresh / "bin" / "python"), "-c",
         "import pa10drake._kernels as k, sys; print(k.__file__); "
         "print(sys.version.split()[0])"],
        cwd=tmp_path, check=True, capture_output=True, text=True,
        env=no_compiler).stdout.split()
    assert where == [str(fresh_site / "pa10drake" / "_kernels.abi3.so"),
                     version]
    logs = {}
    for name, command in (("other", [str(fresh / "bin" / "pa10drake")]),
                          ("here", [sys.executable, "-m", "pa10drake.cli"])):
        logs[name] = tmp_path / f"{name}.npz"
        subprocess.run(command + ["sim", "--no-meshcat", "--duration", "2",
                                  "--log", str(logs[name])],
                       cwd=tmp_path, check=True, env=no_compiler)
    other_run, here_run = (np.load(logs[n]) for n in ("other", "here"))
    moved = np.abs(here_run["th"][-1] - here_run["th"][0]).max()
    assert moved > 0.05
    np.testing.assert_allclose(other_run["th"], here_run["th"], atol=1e-9)


def test_model_file_is_in_the_checkout():
    assert ModelFile() == REPO / "models" / "pa10.urdf"
