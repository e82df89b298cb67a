"""Kinematics of rig.trajectory: rates against finite differences, gravity, specific force."""
import math

import numpy as np
import pytest

from rig.imu_model import ACCEL_COUNTS_PER_G, GYRO_COUNTS_PER_DPS, SensorErrors, raw_counts
from rig.trajectory import Keyframe, Shake, Trajectory, gravity_from_euler, rotation_matrices


def _tour(interpolation):
    d = math.radians
    return Trajectory([
        Keyframe(0.0),
        Keyframe(1.0, pitch=d(35), roll=d(-10)),
        Keyframe(2.5, pitch=d(-20), roll=d(40), yaw=d(90)),
        Keyframe(4.0, pitch=d(10), roll=d(5), yaw=d(-30)),
    ], interpolation)


def _rate_from_rotations(r0, r1, dt):
    """Body rate from two rotations: log map of R0^T R1 over dt (NumPy reference)."""
    rel = np.einsum("nji,njk->nik", r0, r1)
    angle = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    vee = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]], axis=1)
    scale = np.where(angle > 1e-12, angle / (2 * np.sin(np.maximum(angle, 1e-12))), 0.5)
    return vee * scale[:, None] / dt


@pytest.mark.parametrize("interpolation", ["linear", "smooth"])
def test_angular_rate_matches_finite_differences_of_orientation(interpolation):
    traj = _tour(interpolation)
    dt = 1e-5
    t = np.linspace(0.013, 3.97, 400)
    t = t[np.min(np.abs(t[:, None] - np.array([1.0, 2.5])[None, :]), axis=1) > 2 * dt]  # off the kinks
    mid = traj.truth(t).angular_rate
    fd = _rate_from_rotations(traj.truth(t - dt / 2).rotation, traj.truth(t + dt / 2).rotation, dt)
    np.testing.assert_allclose(mid, fd, atol=1e-6 * max(1.0, np.abs(fd).max()))
    assert np.abs(mid).max() > 0.5  # the tour really moves


def test_smooth_interpolation_has_zero_rate_at_keyframes_and_holds_outside():
    traj = _tour("smooth")
    truth = traj.truth(np.array([0.0, 1.0, 2.5, 4.0, 5.0, 100.0]))
    np.testing.assert_allclose(truth.angular_rate, 0.0, atol=1e-12)
    np.testing.assert_allclose(truth.euler[-1], truth.euler[3])


def test_gravity_from_euler_is_rotated_world_down():
    rng = np.random.default_rng(3)
    roll, pitch, yaw = rng.uniform(-1.4, 1.4, (3, 200))
    r = rotation_matrices(roll, pitch, yaw)
    expected = np.einsum("nji,j->ni", r, np.array([0.0, 0.0, -1.0]))
    np.testing.assert_allclose(gravity_from_euler(roll, pitch), expected, atol=1e-12)
    g = gravity_from_euler(roll, pitch)
    # protocol.md inversion: roll = atan2(-gy, -gz), pitch = atan2(gx, sqrt(gy^2 + gz^2))
    np.testing.assert_allclose(np.arctan2(-g[:, 1], -g[:, 2]), roll, atol=1e-12)
    np.testing.assert_allclose(np.arctan2(g[:, 0], np.hypot(g[:, 1], g[:, 2])), pitch, atol=1e-12)


def test_rotations_are_orthonormal():
    r = rotation_matrices(np.array([0.3]), np.array([-0.7]), np.array([2.0]))[0]
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_specific_force_at_rest_is_plus_one_g_z_and_minus_gravity():
    traj = Trajectory([Keyframe(0.0)])
    truth = traj.truth(np.array([0.0, 3.0]))
    np.testing.assert_allclose(truth.specific_force, [[0, 0, 1], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(truth.gravity, [[0, 0, -1], [0, 0, -1]], atol=1e-15)
    tilted = _tour("smooth").truth(np.linspace(0, 4, 50))
    np.testing.assert_allclose(tilted.specific_force, -tilted.gravity, atol=1e-12)


def test_shake_adds_linear_acceleration_in_the_board_frame():
    traj = Trajectory([Keyframe(0.0, pitch=math.radians(30))], shake=[Shake(1.0, 2.0, 1.5, 5.0, (2.0, 0.0, 0.0))])
    t = np.array([0.5, 1.05, 1.5, 2.5])
    truth = traj.truth(t)
    a_world = np.zeros((4, 3))
    a_world[:, 0] = 1.5 * np.sin(2 * np.pi * 5.0 * (t - 1.0)) * ((t >= 1) & (t < 2))
    a_world[:, 2] += 1.0
    expected = np.einsum("nji,nj->ni", truth.rotation, a_world)
    np.testing.assert_allclose(truth.specific_force, expected, atol=1e-12)
    assert abs(truth.specific_force[1] - truth.specific_force[0]).max() > 1.0


def test_trajectory_rejects_bad_keyframes():
    with pytest.raises(ValueError):
        Trajectory([Keyframe(1.0), Keyframe(1.0)])
    with pytest.raises(ValueError):
        Trajectory([Keyframe(0.0)], interpolation="cubic")


def test_raw_counts_scale_bias_and_seeded_noise():
    sf = np.tile([0.0, 0.0, 1.0], (5000, 1))
    w = np.tile(np.radians([10.0, 0.0, -100.0]), (5000, 1))
    ideal = SensorErrors()
    acc, gyr = raw_counts(sf, w, ideal, np.random.default_rng(0))
    assert acc.dtype == np.int16 and (acc == [0, 0, 8192]).all()
    assert (gyr == np.rint(np.array([10.0, 0.0, -100.0]) * GYRO_COUNTS_PER_DPS).astype(int)).all()
    noisy = SensorErrors(accel_noise_g=0.003, gyro_bias_rad_s=tuple(np.radians([2, -3, 1.5])),
                         accel_scale_error=(0.01, 0, 0))
    a1, g1 = raw_counts(sf + [1, 0, 0], w, noisy, np.random.default_rng(7))
    a2, g2 = raw_counts(sf + [1, 0, 0], w, noisy, np.random.default_rng(7))
    assert (a1 == a2).all() and (g1 == g2).all()
    assert np.std(a1[:, 1] / ACCEL_COUNTS_PER_G) == pytest.approx(0.003, rel=0.05)
    assert np.mean(a1[:, 0]) == pytest.approx(1.01 * ACCEL_COUNTS_PER_G, abs=1)
    np.testing.assert_allclose(g1.mean(axis=0), (np.array([10, 0, -100]) + [2, -3, 1.5]) * GYRO_COUNTS_PER_DPS, atol=0.6)
    big, _ = raw_counts(np.array([[5.0, -5.0, 0.0]]), np.zeros((1, 3)), ideal, np.random.default_rng(0))
    assert big.tolist() == [[32767, -32768, 0]]
