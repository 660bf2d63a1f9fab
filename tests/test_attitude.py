"""Tests of mwd.attitude.

Independent reference: scipy.spatial.transform.Rotation (quaternion <->
matrix, composition). Geometry reference: thesis eq. 3.9 (Liu et al. 2001)
for the high-side and right-side vectors.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mwd import attitude as att
from mwd.earth import nev_from_enu
from mwd.units import DEG


def random_angles(rng, n=500):
    return rng.uniform(0.01, np.pi - 0.01, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n)


def test_C_bn_is_a_rotation_and_axes_are_where_the_docstring_says():
    C = att.C_bn_from_inc_azi_tf(90 * DEG, 90 * DEG, 0.0)  # horizontal, drilling east, toolface 0
    np.testing.assert_allclose(C @ C.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(C) == pytest.approx(1.0)
    x, y, z = C[:, 0], C[:, 1], C[:, 2]  # ENU
    np.testing.assert_allclose(y, [1, 0, 0], atol=1e-15)   # tool axis east
    np.testing.assert_allclose(z, [0, 0, 1], atol=1e-15)   # high side is up
    np.testing.assert_allclose(x, [0, -1, 0], atol=1e-15)  # right side, looking east, is south
    # toolface 90 deg: z turns clockwise (looking down hole) to the right side
    C = att.C_bn_from_inc_azi_tf(90 * DEG, 90 * DEG, 90 * DEG)
    np.testing.assert_allclose(C[:, 2], [0, -1, 0], atol=1e-15)


def test_round_trip_inc_azi_tf():
    rng = np.random.default_rng(0)
    inc, azi, tf = random_angles(rng)
    i2, a2, t2 = att.inc_azi_tf_from_C_bn(att.C_bn_from_inc_azi_tf(inc, azi, tf))
    np.testing.assert_allclose(i2, inc, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (a2 - azi))), 0, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (t2 - tf))), 0, atol=1e-12)
    i3, a3, t3 = att.inc_azi_tf_from_quat(att.quat_from_inc_azi_tf(inc, azi, tf))
    np.testing.assert_allclose(i3, inc, atol=1e-12)


def test_tool_axis_and_high_side_match_thesis_eq_3_9():
    rng = np.random.default_rng(1)
    inc, azi, tf = random_angles(rng, 50)
    C = att.C_bn_from_inc_azi_tf(inc, azi, np.zeros_like(tf))
    t, h, r = att.borehole_frame_nev(inc, azi)
    np.testing.assert_allclose(nev_from_enu(C[..., :, 1]), t, atol=1e-15)
    np.testing.assert_allclose(nev_from_enu(C[..., :, 2]), h, atol=1e-15)
    np.testing.assert_allclose(nev_from_enu(C[..., :, 0]), r, atol=1e-15)
    np.testing.assert_allclose(np.cross(h, r), t, atol=1e-15)


def test_zero_inclination_rule():
    # only azimuth + toolface is defined at I = 0: azimuth is reported 0 and
    # toolface is the bearing of body z from north
    for azi, tf in ((0.0, 30.0), (120.0, 30.0), (300.0, 200.0)):
        C = att.C_bn_from_inc_azi_tf(0.0, azi * DEG, tf * DEG)
        i, a, t = att.inc_azi_tf_from_C_bn(C)
        assert i == 0 and a == 0
        assert t / DEG == pytest.approx((azi + tf) % 360, abs=1e-9)
        np.testing.assert_allclose(att.C_bn_from_inc_azi_tf(i, a, t), C, atol=1e-14)
        z_nev = nev_from_enu(C[:, 2])
        assert np.degrees(np.arctan2(z_nev[1], z_nev[0])) % 360 == pytest.approx((azi + tf) % 360, abs=1e-9)
    # just off vertical the ordinary definition holds (no switch)
    i, a, t = att.inc_azi_tf_from_C_bn(att.C_bn_from_inc_azi_tf(1e-9, 120 * DEG, 30 * DEG))
    assert a / DEG == pytest.approx(120, abs=1e-6) and t / DEG == pytest.approx(30, abs=1e-6)


def test_quaternions_against_scipy():
    rng = np.random.default_rng(2)
    q = att.quat_normalize(rng.normal(size=(300, 4)))
    R = Rotation.from_quat(q[:, [1, 2, 3, 0]])  # scipy is scalar last
    np.testing.assert_allclose(att.C_from_quat(q), R.as_matrix(), atol=1e-14)
    np.testing.assert_allclose(att.quat_from_C(R.as_matrix()), q, atol=1e-12)
    p = att.quat_normalize(rng.normal(size=(300, 4)))
    Rp = Rotation.from_quat(p[:, [1, 2, 3, 0]])
    np.testing.assert_allclose(att.C_from_quat(att.quat_multiply(p, q)), (Rp * R).as_matrix(), atol=1e-14)
    phi = rng.normal(size=(300, 3)) * np.array([[1.0], [1e-6]]).repeat(150, 0)
    np.testing.assert_allclose(att.C_from_quat(att.quat_from_rotvec(phi)),
                               Rotation.from_rotvec(phi).as_matrix(), atol=1e-14)
    np.testing.assert_allclose(att.quat_multiply(q, att.quat_conjugate(q)), [[1, 0, 0, 0]] * 300, atol=1e-15)


def test_quat_from_C_handles_half_turns():
    for axis in np.eye(3):
        C = Rotation.from_rotvec(np.pi * axis).as_matrix()
        np.testing.assert_allclose(att.C_from_quat(att.quat_from_C(C)), C, atol=1e-15)


def test_attitude_angle_between():
    C1 = att.C_bn_from_inc_azi_tf(30 * DEG, 40 * DEG, 50 * DEG)
    C2 = C1 @ Rotation.from_rotvec([0, 1e-7, 0]).as_matrix()
    assert att.attitude_angle_between(C1, C2) == pytest.approx(1e-7, rel=1e-6)


def test_euler_from_C_bn_inverts_the_eq_2_3_sequence():
    # scipy's intrinsic z-x-y sequence, C = R_z(heading) R_x(pitch) R_y(roll), is eq. 2.3's
    rng = np.random.default_rng(23)
    heading, roll = rng.uniform(-np.pi, np.pi, (2, 50))
    pitch = rng.uniform(-1.5, 1.5, 50)
    C = Rotation.from_euler("ZXY", np.column_stack([heading, pitch, roll])).as_matrix()
    np.testing.assert_allclose(att.euler_from_C_bn(C), (pitch, roll, heading), atol=1e-12)
    # away from the vertical: pitch = inc - 90 deg, heading = -azi, roll = tf
    inc, azi, tf = 30 * DEG, 208.2 * DEG, 40 * DEG
    p, r, h = att.euler_from_C_bn(att.C_bn_from_inc_azi_tf(inc, azi, tf))
    np.testing.assert_allclose([p, np.mod(-h, 2 * np.pi), np.mod(r, 2 * np.pi)], [inc - np.pi / 2, azi, tf],
                               atol=1e-12)
