"""NEES, NIS and their chi-square bounds (mwd.consistency), and the per-kind NIS of the filter loops."""

import numpy as np
import pandas as pd
import pytest
from scipy import stats

from mwd import consistency, filters


@pytest.mark.parametrize("dof, printed", [(3, (2.02, 4.16)), (1, (0.48, 1.71))])
def test_bounds_for_20_runs_are_the_printed_ones(dof, printed):
    # the 95 % interval of the average NEES over 20 runs as printed with the measurement that motivated
    # this module (Case 1, seeds 101-120): 2.02-4.16 for 3 states, 0.48-1.71 for one
    lo, hi = consistency.chi2_bounds(20, dof)
    assert (round(lo, 2), round(hi, 2)) == printed


def test_bounds_of_bar_shalom_example():
    # Bar-Shalom, Li and Kirubarajan (2001), §5.4.2: 50 runs of a 2-state error, [1.5, 2.6]
    lo, hi = consistency.chi2_bounds(50, 2)
    assert (round(lo, 1), round(hi, 1)) == (1.5, 2.6)


@pytest.mark.parametrize("runs, dof", [(1, 1), (20, 3), (100, 15), (7, 2)])
def test_bounds_are_scipys_chi2_quantiles_over_runs(runs, dof):
    lo, hi = consistency.chi2_bounds(runs, dof)
    assert stats.chi2.cdf(lo * runs, runs * dof) == pytest.approx(0.025, abs=1e-12)
    assert stats.chi2.cdf(hi * runs, runs * dof) == pytest.approx(0.975, abs=1e-12)


def test_bounds_reject_bad_arguments():
    for bad in (0, -1, 2.5, True):
        with pytest.raises(ValueError, match="runs"):
            consistency.chi2_bounds(bad, 3)
    with pytest.raises(ValueError, match="dof"):
        consistency.chi2_bounds(3, 0)
    with pytest.raises(ValueError, match="level"):
        consistency.chi2_bounds(3, 1, level=1.0)


def test_nees_of_a_group_is_the_mahalanobis_distance():
    rng = np.random.default_rng(1)
    A = rng.normal(size=(15, 15))
    P = A @ A.T + 15 * np.eye(15)
    e = rng.normal(size=(4, 15))
    full = consistency.nees(e, np.broadcast_to(P, (4, 15, 15)))
    np.testing.assert_allclose(full, [x @ np.linalg.inv(P) @ x for x in e], rtol=1e-12)
    idx = consistency.GROUPS["velocity"]
    sub = consistency.nees(e, np.broadcast_to(P, (4, 15, 15)), idx)
    Pv = P[3:6, 3:6]
    np.testing.assert_allclose(sub, [x[3:6] @ np.linalg.inv(Pv) @ x[3:6] for x in e], rtol=1e-12)
    e[1, 4] = np.nan
    out = consistency.nees(e, np.broadcast_to(P, (4, 15, 15)), idx)
    assert np.isnan(out[1]) and np.isfinite(out[[0, 2, 3]]).all()


def _synthetic(runs, epochs, scale, rng):
    """Per-draw NEES of a 3-state error drawn with ``scale`` times the covariance's sigma."""
    P = np.diag([0.04, 0.01, 0.09])
    e = rng.multivariate_normal(np.zeros(3), P, size=(runs, epochs)) * scale
    v = consistency.nees(e, np.broadcast_to(P, (runs, epochs, 3, 3)))
    return pd.DataFrame({"seed": np.repeat(np.arange(runs), epochs), "t_s": np.tile(np.arange(epochs), runs) * 10.0,
                         "position": v.ravel()})


def test_a_consistent_filter_is_inside_at_95_percent_of_epochs():
    rng = np.random.default_rng(7)
    avg = consistency.average_nees(_synthetic(20, 2000, 1.0, rng), 20, {"position": 3})
    v = consistency.verdict(avg, ["position"]).loc["position"]
    assert 0.93 < v["inside"] < 0.97
    assert v["median"] == pytest.approx(3.0, abs=0.1)
    assert v["epochs"] == 2000
    # an overconfident filter (errors twice its sigma) is above the bounds nearly everywhere
    over = consistency.verdict(consistency.average_nees(_synthetic(20, 500, 2.0, rng), 20, {"position": 3}),
                               ["position"]).loc["position"]
    assert over["above"] > 0.99 and over["median"] == pytest.approx(12.0, rel=0.05)


def test_epochs_missing_in_some_draws_get_their_own_bounds():
    df = pd.DataFrame({"seed": [0, 1, 0], "t_s": [0.0, 0.0, 10.0], "heading": [1.0, 2.0, 0.5]})
    avg = consistency.average_nees(df, 2, {"heading": 1})
    assert avg.loc[0.0, "heading"] == 1.5
    assert (avg.loc[0.0, "heading_lo"], avg.loc[0.0, "heading_hi"]) == consistency.chi2_bounds(2, 1)
    assert (avg.loc[10.0, "heading_lo"], avg.loc[10.0, "heading_hi"]) == consistency.chi2_bounds(1, 1)


def test_nis_verdict_pools_all_updates():
    lo, hi = consistency.chi2_bounds(1000, 3)
    v = consistency.nis_verdict({"zupt": 3.0 * 1000, "heading": 0.1 * 50, "cupt": 0.0},
                                {"zupt": 1000, "heading": 50, "cupt": 0}, {"zupt": 3, "heading": 1, "cupt": 3})
    assert list(v.index) == ["zupt", "heading"]
    assert v.loc["zupt", "inside"] and not v.loc["heading", "inside"]
    assert (v.loc["zupt", "lo"], v.loc["zupt", "hi"]) == (lo, hi)


def test_kind_nis_takes_each_updates_block():
    rng = np.random.default_rng(3)
    A = rng.normal(size=(4, 4))
    S = A @ A.T + np.eye(4)
    nu = rng.normal(size=4)
    a, b = filters.kind_nis(nu, S, [3, 1])
    assert a == pytest.approx(nu[:3] @ np.linalg.solve(S[:3, :3], nu[:3]), rel=1e-12)
    assert b == pytest.approx(nu[3] ** 2 / S[3, 3], rel=1e-12)


def test_unscented_update_returns_the_kalman_innovation():
    # a linear problem: the UKF innovation and its covariance are the Kalman filter's z - H x and H P H^T + R
    from filterpy.kalman import MerweScaledSigmaPoints

    rng = np.random.default_rng(5)
    n = 4
    A = rng.normal(size=(n, n))
    P = A @ A.T + np.eye(n)
    H = rng.normal(size=(2, n))
    R = np.diag([0.3, 0.5])
    pts = MerweScaledSigmaPoints(n, 0.5, 2.0, 0.0)
    d = pts.sigma_points(np.zeros(n), P)
    z = np.array([0.7, -0.2])
    dx, P1, nu, S = filters.unscented_update(P, d, d @ H.T, pts.Wm, pts.Wc, z, R, innovation=True)
    np.testing.assert_allclose(nu, z, atol=1e-12)
    np.testing.assert_allclose(S, H @ P @ H.T + R, rtol=1e-10)
    dx0, P0 = filters.unscented_update(P, d, d @ H.T, pts.Wm, pts.Wc, z, R)
    assert np.array_equal(dx, dx0) and np.array_equal(P1, P0)


def test_filter_loops_report_the_nis_of_each_kind_and_keep_the_results(short_scenario, short_run):
    # the compiled EKF's per-kind NIS is the Python EKF's; asking for it (and for the covariance)
    # changes nothing in the estimates
    from mwd import scenarios
    from mwd.updates import KIND_NAMES

    a = scenarios.run(short_scenario, "ekf", full_cov=True)
    b = scenarios.run(short_scenario, "ekf", filter_options={"compiled": False})
    plain = short_run("ekf")
    assert np.array_equal(a.estimates.sigma, plain.estimates.sigma) and np.array_equal(a.estimates.q, plain.estimates.q)
    assert b.estimates.cov is None and plain.estimates.cov is None
    np.testing.assert_allclose(np.sqrt(np.diagonal(a.estimates.cov, axis1=1, axis2=2)), a.estimates.sigma, rtol=1e-15)
    na, nb = a.estimates.nis, b.estimates.nis
    assert np.array_equal(np.isnan(na), np.isnan(nb))
    ok = np.isfinite(na)
    np.testing.assert_allclose(na[ok], nb[ok], rtol=1e-4, atol=1e-9)
    counts = {k: int(c) for k, c in zip(KIND_NAMES, ok.sum(axis=0)) if c}
    assert counts == a.estimates.updates[0]


def test_stop_heading_variances_are_a_kalman_filters_and_the_truth():
    """Against scalar Kalman updates with R = n sigma^2 run one by one, and the error propagated exactly:
    the estimate is (a x0 + sum w_i z_i) / (a + sum w_i), whose common error e does not average down."""
    from mwd.consistency import stop_heading_variances

    p0, sigma2, n = 1.0, 0.37 ** 2, 290
    for m in (0, 1, 29, 145, 290):
        P, gain_prior = p0, 1.0  # the prior's weight in the estimate, and the headings' summed weight
        w_e = 0.0
        for _ in range(m):
            K = P / (P + n * sigma2)
            gain_prior *= 1 - K
            w_e = w_e * (1 - K) + K
            P = (1 - K) * P
        true = gain_prior ** 2 * p0 + w_e ** 2 * sigma2
        f, t = stop_heading_variances(p0, sigma2, n, m)
        assert f == pytest.approx(P, rel=1e-12) and t == pytest.approx(true, rel=1e-12)
        if 0 < m < n:
            assert t < f * (1 - 1e-6)  # overcautious within the stop
        else:
            assert t == pytest.approx(f, rel=1e-12)  # they agree before the stop's first heading and after its last
