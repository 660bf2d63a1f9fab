"""Tests of the pieces of mwd.filters that the book's filter chapter shows: the shared sigma
points, the unscented and linearized transforms, the tool-axis example and the Jacobians
derived by hand.

Outside references: filterpy's ``MerweScaledSigmaPoints`` and ``unscented_transform``
(R. Labbe, filterpy.kalman, the code of *Kalman and Bayesian Filters in Python*); the
tool axis turned by scipy's ``Rotation.from_rotvec``, with inclination and azimuth from their
definitions (angle from down; bearing from north, thesis §2.2); the unscented transform is
exact for a linear function (Julier and Uhlmann 2004, §IV).
"""

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints
from filterpy.kalman import unscented_transform as filterpy_unscented_transform
from scipy.spatial.transform import Rotation

from mwd import attitude, filters, updates
from mwd.units import DEG


def _tool_axis_by_scipy(phi, inc0, azi0):
    """(inc, azi) of the axis (sin I sin A, sin I cos A, -cos I) ENU turned by rotation vectors phi."""
    phi = np.atleast_2d(phi)
    phi3 = np.zeros((phi.shape[0], 3))
    phi3[:, :phi.shape[1]] = phi
    t0 = np.array([np.sin(inc0) * np.sin(azi0), np.sin(inc0) * np.cos(azi0), -np.cos(inc0)])
    t = Rotation.from_rotvec(phi3).apply(t0)
    inc = np.arccos(np.clip(-t[:, 2], -1, 1))
    azi = np.arctan2(t[:, 0], t[:, 1])
    return np.column_stack([inc, azi0 + (azi - azi0 + np.pi) % (2 * np.pi) - np.pi])


def _state(inc, azi, tf, v=(0.0, 0.0, 0.0)):
    return filters.NavStates(attitude.quat_from_inc_azi_tf(inc, azi, tf)[None, :], np.array([v], float),
                             np.array([[0.9, -2.0, 600.0]]), np.zeros((1, 3)), np.zeros((1, 3)))


@pytest.mark.parametrize("n, alpha, kappa", [(2, 0.5, 0.0), (3, 1.0, 0.0), (15, 1e-3, 3.0 - 15)])
def test_sigma_deviations_are_filterpys(n, alpha, kappa):
    rng = np.random.default_rng(n)
    A = rng.normal(size=(n, n))
    P = A @ A.T + n * np.eye(n)
    ref = MerweScaledSigmaPoints(n, alpha=alpha, beta=2.0, kappa=kappa).sigma_points(np.zeros(n), P)
    np.testing.assert_allclose(filters.sigma_deviations(P, alpha, kappa), ref, rtol=0, atol=1e-12)


def test_sigma_deviations_report_a_covariance_that_is_not_positive_definite():
    with pytest.raises(filters.FilterDivergence, match=r"t = 3\.00 s after heading"):
        filters.sigma_deviations(-np.eye(2), 0.5, 0.0, 3.0, "heading")


def test_tool_axis_angles_are_scipys_rotation():
    rng = np.random.default_rng(2)
    phi = rng.normal(scale=2 * DEG, size=(200, 3))
    for inc0, azi0 in ((5 * DEG, 208 * DEG), (50 * DEG, 30 * DEG), (89 * DEG, 359 * DEG)):
        np.testing.assert_allclose(filters.tool_axis_angles(phi, inc0, azi0), _tool_axis_by_scipy(phi, inc0, azi0),
                                   rtol=0, atol=1e-9)


@pytest.mark.parametrize("alpha", [0.5, 1.0, 0.1])
def test_unscented_transform_of_the_tool_axis_is_filterpys(alpha):
    inc0, azi0 = 4 * DEG, 208 * DEG
    P = np.diag([1.5 * DEG, 1.5 * DEG]) ** 2
    ut = filters.unscented_transform(lambda X: filters.tool_axis_angles(X, inc0, azi0), np.zeros(2), P, alpha=alpha)
    pts = MerweScaledSigmaPoints(2, alpha=alpha, beta=2.0, kappa=0.0)
    Y = _tool_axis_by_scipy(pts.sigma_points(np.zeros(2), P), inc0, azi0)
    mean, cov = filterpy_unscented_transform(Y, pts.Wm, pts.Wc)
    np.testing.assert_allclose(ut.mean, mean, rtol=0, atol=1e-9)
    np.testing.assert_allclose(ut.cov, cov, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(ut.Wm, pts.Wm)
    np.testing.assert_array_equal(ut.Wc, pts.Wc)


def test_unscented_and_linearized_transforms_are_exact_for_a_linear_function():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(2, 3))
    b = rng.normal(size=2)
    m = rng.normal(size=3)
    L = rng.normal(size=(3, 3))
    P = L @ L.T + np.eye(3)
    f = lambda X: X @ A.T + b  # noqa: E731
    ut = filters.unscented_transform(f, m, P)
    lm, lc = filters.linearized_transform(f, m, P)
    for mean, cov in ((ut.mean, ut.cov), (lm, lc)):
        np.testing.assert_allclose(mean, A @ m + b, atol=1e-9)
        np.testing.assert_allclose(cov, A @ P @ A.T, atol=1e-8)


def test_heading_jacobian_by_hand():
    inc, azi = 30 * DEG, 208 * DEG
    x = _state(inc, azi, 40 * DEG)
    row = filters.heading_jacobian(x)
    # the closed form -sin A cot I, -cos A cot I, -1 ...
    np.testing.assert_allclose(row[filters.ATT], [-np.sin(azi) / np.tan(inc), -np.cos(azi) / np.tan(inc), -1.0],
                               atol=1e-12)
    assert not row[:6].any() and not row[9:].any()
    # ... is the central difference of the azimuth of scipy's turned axis
    eps = 1e-6
    fd = [(_tool_axis_by_scipy(eps * e, inc, azi)[0, 1] - _tool_axis_by_scipy(-eps * e, inc, azi)[0, 1]) / (2 * eps)
          for e in np.eye(3)]
    np.testing.assert_allclose(row[filters.ATT], fd, rtol=1e-7)
    # ... and the EKF's measurement matrix of the heading update
    up = updates.make_update("heading", [azi], [[DEG**2]], bearing=0.0)
    _, H = filters.measurement_jacobian(x, up.h, up.angles)
    np.testing.assert_allclose(H[0], row, rtol=1e-6, atol=1e-9)


def test_velocity_jacobian_by_hand_is_the_ekfs():
    x = _state(50 * DEG, 120 * DEG, 75 * DEG, v=(0.08, -0.11, -0.13))
    up = updates.make_update("velocity", [0.0, 0.2, 0.0], np.eye(3) * 1e-4)
    _, H = filters.measurement_jacobian(x, up.h, up.angles)
    np.testing.assert_allclose(H, filters.velocity_jacobian(x), rtol=0, atol=1e-8)
    # a rotation about the velocity vector leaves the body velocity unchanged: phi = v is in the null space
    np.testing.assert_allclose(filters.velocity_jacobian(x)[:, filters.ATT] @ x.v[0], 0.0, atol=1e-15)


def test_ukf_sigma_points_are_the_shared_ones():
    x0 = _state(30 * DEG, 10 * DEG, 0.0)
    rng = np.random.default_rng(5)
    A = rng.normal(size=(15, 15)) * 1e-3
    cfg = filters.FilterConfig(alpha=0.3, kappa=1.0)
    f = filters.UKF(x0, cfg)
    f.P = A @ A.T + 1e-6 * np.eye(15)
    d, X = f._sigma()
    np.testing.assert_array_equal(d, filters.sigma_deviations(f.P, 0.3, 1.0))
    np.testing.assert_allclose(filters.boxminus(X, x0), d, rtol=1e-6, atol=1e-12)


def test_cupt_attitude_block_by_hand_at_zero_dogleg():
    # h = NEV(r) - p_s - (d_md / 2) RF (t1 + T t): at zero dogleg (RF' = 0) dh/dphi = (d_md / 2) T [t x]
    from mwd import earth

    site = earth.SurfaceLocation.from_degrees(51.2123, -114.0248, 1119.0)
    inc, azi, d_md = 40 * DEG, 208 * DEG, 20.0
    x = _state(inc, azi, 30 * DEG)
    x.pos[0] = [site.lat + 1e-5, site.lon - 1e-5, site.h - 100.0]
    up = updates.make_update("cupt", np.zeros(3), np.eye(3), origin=site, inc1=inc, azi1=azi, d_md=d_md,
                             north_s=0.0, east_s=0.0, tvd_s=0.0, md_sigma=0.2, position_floor=0.1)
    _, H = filters.measurement_jacobian(x, up.h, up.angles)
    t = attitude.C_from_quat(x.q[0])[:, 1]
    t_cross = np.array([[0.0, -t[2], t[1]], [t[2], 0.0, -t[0]], [-t[1], t[0], 0.0]])
    T = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # ENU -> North, East, TVD
    np.testing.assert_allclose(H[:, filters.ATT], 0.5 * d_md * T @ t_cross, atol=1e-6)
    np.testing.assert_allclose(H[:, filters.POS], T, atol=1e-4)  # local levels 1e-5 rad apart
