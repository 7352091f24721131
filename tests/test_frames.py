"""Wire formats: the 12-value frame and Jacobian sequences."""

import numpy as np
import pytest

from pydrake.math import RigidTransform, RollPitchYaw

from pa10drake.frames import (
    IDENTITY_FRAME, compose_frames, frame_from_transform, pack_sequence,
    transform_from_frame, unpack_sequence, validate_frame)


def test_round_trip_and_units():
    X = RigidTransform(RollPitchYaw(0.3, -0.2, 1.1), [0.1, -0.25, 0.9])
    frame = frame_from_transform(X)
    np.testing.assert_allclose(frame[9:], [100, -250, 900])
    np.testing.assert_allclose(frame[:9], X.rotation().matrix().reshape(-1))
    back = transform_from_frame(frame)
    np.testing.assert_allclose(back.GetAsMatrix4(), X.GetAsMatrix4(),
                               atol=1e-12)


def test_compose_matches_drake():
    X_AB = RigidTransform(RollPitchYaw(0.1, 0.2, 0.3), [1.0, 2.0, 3.0])
    X_BC = RigidTransform(RollPitchYaw(-0.4, 0.5, 2.0), [0.3, -0.1, 0.2])
    np.testing.assert_allclose(
        compose_frames(frame_from_transform(X_AB), frame_from_transform(X_BC)),
        frame_from_transform(X_AB @ X_BC), atol=1e-9)


@pytest.mark.parametrize("frame, words", [
    (np.zeros(11), "expected 12 values"),
    (np.r_[IDENTITY_FRAME, 0.0], "got 13"),
    (np.r_[IDENTITY_FRAME[:11], np.nan], "non-finite value nan at index 11"),
    (np.r_[np.inf, IDENTITY_FRAME[1:]], "non-finite value inf at index 0"),
    (np.r_[[1, 0, 0, 0, 1, 0, 0, 0, 1.01], [0, 0, 0]], "not orthonormal"),
    (np.r_[[1, 0, 0, 0, 1, 0, 0, 0, -1.0], [0, 0, 0]], "reflection"),
    ("abc", "not a sequence of numbers"),
])
def test_bad_frames_are_refused_with_a_reason(frame, words):
    with pytest.raises(ValueError, match=words):
        validate_frame(frame, "tool")
    with pytest.raises(ValueError, match="^tool"):
        transform_from_frame(frame, "tool")


def test_nearly_orthonormal_is_accepted():
    frame = IDENTITY_FRAME.copy()
    frame[0] += 4e-7
    validate_frame(frame)


def test_sequence_pack_unpack():
    rng = np.random.default_rng(0)
    b = rng.normal(size=6)
    A = rng.normal(size=(6, 7))
    seq = pack_sequence(b, A)
    assert seq.shape == (48,)
    assert seq[0] == b[0] and np.all(seq[1:8] == A[0]) and seq[8] == b[1]
    b2, A2 = unpack_sequence(seq)
    np.testing.assert_array_equal(b2, b)
    np.testing.assert_array_equal(A2, A)
    with pytest.raises(ValueError, match="multiple of 8"):
        unpack_sequence(np.zeros(47))
    with pytest.raises(ValueError, match="pack_sequence"):
        pack_sequence(b, A[:, :6])
