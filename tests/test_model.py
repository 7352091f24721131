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


def test_model_loads_from_an_installed_wheel(tmp_path):
    # Built from a copy: pip builds in the source tree, and the checkout may
    # be in use by another run (CI tests two Pythons at once).
    source = tmp_path / "source"
    shutil.copytree(REPO, source, ignore=shutil.ignore_patterns(
        ".git", ".venv*", "build", "*.egg-info", "*.so", "__pycache__",
        ".hypothesis", ".pytest_cache", "out"))
    wheel_dir = tmp_path / "wheel"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet",
         "-w", str(wheel_dir), str(source)],
        check=True)
    (wheel,) = wheel_dir.glob("pa10drake-*.whl")
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
        assert "pa10drake/models/pa10.urdf" in names
        assert "pa10drake/models/package.xml" in names
        for module in ("systems/hardware.py", "driver/driver.py",
                       "lcmtypes/lcmt_pa10_status.py"):
            assert f"pa10drake/{module}" in names
        # The compiled per-step arithmetic is in the wheel.
        assert any(n.startswith("pa10drake/_kernels.") and n.endswith(".so")
                   for n in names)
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


def test_model_file_is_in_the_checkout():
    assert ModelFile() == REPO / "models" / "pa10.urdf"
