"""Tests of mwd.filters: the unscented update against the linear Kalman filter, the state
algebra, divergence reporting, and a short end-to-end run of both filters.

Outside references: for a linear measurement model the unscented update is
exactly the Kalman filter's (Julier and Uhlmann 1997; the same check is in
filterpy's own test suite); filterpy's MerweScaledSigmaPoints supplies the
sigma points.
"""

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints

from mwd import attitude, filters


def test_unscented_update_equals_the_kalman_filter_on_a_linear_problem():
    rng = np.random.default_rng(0)
    n, m = 15, 5
    A = rng.normal(size=(n, n))
    P = A @ A.T + n * np.eye(n)
    H = rng.normal(size=(m, n))
    R = np.diag(rng.uniform(0.5, 2.0, m))
    x = rng.normal(size=n)
    z = rng.normal(size=m)
    pts = MerweScaledSigmaPoints(n, alpha=0.5, beta=2.0, kappa=0.0)
    d = pts.sigma_points(np.zeros(n), P)
    Z = (x + d) @ H.T
    dx, P_ukf = filters.unscented_update(P, d, Z, pts.Wm, pts.Wc, z, R)
    S = H @ P @ H.T + R
    K = P @ H.T @ np.linalg.inv(S)
    np.testing.assert_allclose(dx, K @ (z - H @ x), atol=1e-10)
    np.testing.assert_allclose(P_ukf, P - K @ S @ K.T, atol=1e-10)


def test_unscented_update_wraps_angles():
    pts = MerweScaledSigmaPoints(1, alpha=0.5, beta=2.0, kappa=0.0)
    P = np.array([[0.01]])
    d = pts.sigma_points(np.zeros(1), P)
    Z = np.mod(np.pi - 0.001 + d, 2 * np.pi)  # an angle right at the +-pi seam
    dx, _ = filters.unscented_update(P, d, Z, pts.Wm, pts.Wc, np.array([-np.pi + 0.001]), np.array([[0.01]]),
                                     angles=np.array([True]))
    assert 0 < dx[0] < 0.002  # a 0.002 rad innovation, not 2 pi


def test_boxplus_boxminus_round_trip():
    rng = np.random.default_rng(1)
    q = attitude.quat_normalize(rng.normal(size=(1, 4)))
    x = filters.NavStates(q, rng.normal(size=(1, 3)), np.array([[0.9, -2.0, 600.0]]), rng.normal(size=(1, 3)) * 1e-5,
                          rng.normal(size=(1, 3)) * 1e-3)
    d = rng.normal(size=(31, 15)) * np.r_[[0.3] * 3, [0.01] * 3, [1e-3] * 3, [1e-5] * 3, [1e-3] * 3]
    X = filters.boxplus(x, d)
    np.testing.assert_allclose(filters.boxminus(X, x), d, rtol=1e-6, atol=1e-12)
    assert np.allclose(np.linalg.norm(X.q, axis=1), 1.0)


def test_nav_state_from_attitude_reads_back_its_angles():
    # the tool's own angles come back from the quaternion; the axis of a tool at
    # inclination 90 deg and azimuth 90 deg (body y, toward the bit) points East
    x = filters.NavStates.from_attitude(0.5, 3.6, 0.7, 0.89, -1.99, 900.0, v_n=(0.05, 0.09, -0.17))
    np.testing.assert_allclose(attitude.inc_azi_tf_from_quat(x.q[0]), (0.5, 3.6, 0.7), atol=1e-12)
    assert len(x) == 1 and np.array_equal(x.pos, [[0.89, -1.99, 900.0]])
    assert np.array_equal(x.v, [[0.05, 0.09, -0.17]]) and not x.bg.any() and not x.ba.any()
    east = filters.NavStates.from_attitude(np.pi / 2, np.pi / 2, 0.0, 0.9, -2.0, 0.0)
    np.testing.assert_allclose(attitude.C_from_quat(east.q[0])[:, 1], [1.0, 0.0, 0.0], atol=1e-12)
    with pytest.raises(ValueError, match="v_n"):
        filters.NavStates.from_attitude(0.5, 3.6, 0.7, 0.89, -1.99, 900.0, v_n=(0.0, 1.0))


def test_divergence_is_reported_with_time_and_update():
    with pytest.raises(filters.FilterDivergence, match=r"t = 12\.50 s after zupt"):
        filters._chol(-np.eye(3), 12.5, "zupt")


def test_state_names():
    assert len(filters.STATE_NAMES) == filters.N_STATES == 15
    assert filters.STATE_NAMES[filters.ATT][2] == "att_u"


@pytest.mark.parametrize("name", ["ukf", "ekf"])
def test_short_run_is_accurate_and_reproducible(short_scenario, short_run, name):
    from mwd import scenarios

    a = short_run(name)
    b = scenarios.run(short_scenario, name)  # a second run of its own
    np.testing.assert_array_equal(a.estimates.pos, b.estimates.pos)  # a seed fixes the run bit for bit
    np.testing.assert_array_equal(a.estimates.sigma, b.estimates.sigma)
    c = scenarios.run(short_scenario, name, seed=2)
    assert not np.array_equal(a.estimates.pos, c.estimates.pos)
    r = a.rms
    # sanity bounds for a short run (the book's Cases 1-5 are the accuracy tests): position within
    # a few times the 0.2 m MD accuracy of Table 5-3, inclination within a few tenths of a degree
    assert max(r.lat_m, r.lon_m, r.height_m) < 0.6
    assert r.inclination_deg < 0.3
    # the filter's own sigma is not wildly optimistic about position
    ratio = np.abs(a.errors[["lon_m", "lat_m"]].to_numpy()) / a.estimates.sigma[:, [0, 1]]
    assert np.quantile(ratio, 0.95) < 4


def test_ekf_and_ukf_agree_on_the_short_run(short_scenario, short_run):
    # two independent covariance propagations (sigma points through the mechanization, and the
    # linearised error dynamics) on the same draws: the thesis found them close (Tables 5-7, 5-8)
    from mwd import scenarios

    u = short_run("ukf").rms
    e = short_run("ekf").rms
    np.testing.assert_allclose(e.to_numpy(), u.to_numpy(), rtol=0.05)
    with pytest.raises(ValueError, match="coupling: 'end'"):
        scenarios.run(short_scenario, "ekf", filter_options={"coupling": "end"})


@pytest.mark.parametrize("aiding", [{}, {"velocity_form": "magnitude", "heading_mode": "station"},
                                    {"cupt_while_drilling": False, "outages": ((700.0, 760.0), (1500.0, 1560.0))}])
def test_compiled_ekf_is_the_python_ekf(short_scenario, aiding):
    # the compiled loop of mwd._ekf against filters.EKF's own predict/update, on the same draws
    from dataclasses import replace

    from mwd import scenarios

    scn = replace(short_scenario, aiding=replace(short_scenario.aiding, **aiding))
    for coupling in ("mid", "start"):
        a = scenarios.run(scn, "ekf", filter_options={"coupling": coupling})
        b = scenarios.run(scn, "ekf", filter_options={"coupling": coupling, "compiled": False})
        assert a.estimates.updates == b.estimates.updates
        np.testing.assert_allclose(a.estimates.pos[:, :2], b.estimates.pos[:, :2], rtol=0, atol=1e-11)  # rad (0.06 mm: rounding over thousands of epochs)
        np.testing.assert_allclose(a.estimates.pos[:, 2], b.estimates.pos[:, 2], rtol=0, atol=1e-5)  # m
        np.testing.assert_allclose(a.estimates.q, b.estimates.q, rtol=0, atol=1e-8)
        np.testing.assert_allclose(a.estimates.sigma, b.estimates.sigma, rtol=1e-5)


def test_compiled_ekf_reports_divergence_with_time_and_update(short_scenario):
    from dataclasses import replace

    from mwd import scenarios

    # a NaN in the initial covariance: the first update's innovation covariance is not positive
    # definite, and the filter says so with the time and the update instead of carrying NaN along
    scn = replace(short_scenario, filter=replace(short_scenario.filter, p0=(float("nan"),) + (0.1,) * 14))
    for options in ({"compiled": True}, {"compiled": False}):
        with pytest.raises(filters.FilterDivergence, match=r"not positive definite at t = 61\.00 s after zupt"):
            scenarios.run(scn, "ekf", filter_options=options)
    with pytest.raises(filters.FilterDivergence, match=r"not positive definite at t = 60\.00 s after initialisation"):
        scenarios.run(scn, "ukf")


def test_ukf_sigma_points_and_weights_are_filterpys(short_scenario):
    from filterpy.kalman import MerweScaledSigmaPoints

    rng = np.random.default_rng(4)
    A = rng.normal(size=(15, 15))
    P = A @ A.T + 15 * np.eye(15)
    x0 = filters.NavStates(np.array([[1.0, 0, 0, 0]]), np.zeros((1, 3)), np.array([[0.9, -2.0, 1000.0]]),
                           np.zeros((1, 3)), np.zeros((1, 3)))
    for alpha, kappa in ((0.5, 0.0), (1e-3, 3.0 - 15)):
        cfg = filters.FilterConfig(alpha=alpha, kappa=kappa)
        f = filters.UKF(x0, cfg)
        f.P = P
        d, _ = f._sigma()
        ref = MerweScaledSigmaPoints(15, alpha=alpha, beta=2.0, kappa=kappa,
                                     sqrt_method=lambda M: np.linalg.cholesky(M).T).sigma_points(np.zeros(15), P)
        np.testing.assert_allclose(d, ref, rtol=0, atol=1e-12)
        pts = MerweScaledSigmaPoints(15, alpha=alpha, beta=2.0, kappa=kappa)
        np.testing.assert_array_equal(f.Wm, pts.Wm)
        np.testing.assert_array_equal(f.Wc, pts.Wc)
