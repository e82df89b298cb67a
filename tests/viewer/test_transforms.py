"""Board tilt from gravity, as docs/protocol.md defines pitch and roll."""
from __future__ import annotations

import math

import numpy as np
import pytest

from viewer.transforms import board_rotation, gravity_from_pitch_roll, pitch_roll, tilt_matrix


@pytest.mark.parametrize("pitch,roll", [(0.0, 0.0), (0.3, 0.0), (0.0, -0.4), (0.5, 0.7), (-1.2, 0.2)])
def test_pitch_roll_round_trip_and_rotation_maps_gravity_down(pitch, roll):
    g = gravity_from_pitch_roll(pitch, roll)
    assert np.linalg.norm(g) == pytest.approx(1.0)
    assert pitch_roll(g) == pytest.approx((pitch, roll), abs=1e-12)
    np.testing.assert_allclose(board_rotation(pitch, roll) @ g, [0, 0, -1], atol=1e-12)


def test_positive_pitch_lowers_plus_x_end():
    m = tilt_matrix(gravity_from_pitch_roll(math.radians(20), 0.0), pivot=np.array([1.0, 2.0, 3.0]))
    plus_x = m @ np.array([2.0, 2.0, 3.0, 1.0])
    assert plus_x[2] < 3.0
    np.testing.assert_allclose(m @ np.array([1.0, 2.0, 3.0, 1.0]), [1, 2, 3, 1], atol=1e-12)  # the pivot stays


def test_degenerate_gravity_leaves_the_level_untilted():
    np.testing.assert_allclose(tilt_matrix(np.zeros(3), np.zeros(3)), np.eye(4))
    np.testing.assert_allclose(tilt_matrix(np.array([np.nan, 0, 0]), np.zeros(3)), np.eye(4))
