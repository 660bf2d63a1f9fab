"""Tests of mwd.reduced: the reduced-cost UKFs' compiled pieces, their runs, bad input, the cached comparison.

Outside references: filterpy's ``MerweScaledSigmaPoints`` (the sigma points) and
``UnscentedKalmanFilter`` (the update, on a small nonlinear problem: with an identity process
model and no process noise its predict step leaves the mean and covariance as they are, so its
update is the unscented update alone). The pre-integrated propagation of the sigma points is
checked against the package's mechanization (each perturbed state propagated sample by sample,
as the full UKF does); the cached comparison against a rerun of one of its draws, bit for bit.
"""

import numpy as np
import pytest
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

from mwd import filters, metrics, reduced, scenarios
from mwd._kernels import reduced as kr
from mwd.strapdown import propagate_batch


def _spd(rng, n):
    A = rng.normal(size=(n, n))
    return A @ A.T + n * np.eye(n)


@pytest.mark.parametrize("alpha,kappa", [(0.5, 0.0), (1e-3, 3.0 - 15)])
def test_sigma_deviations_are_filterpys(alpha, kappa):
    P = _spd(np.random.default_rng(3), 15)
    lam = alpha**2 * (15 + kappa) - 15
    D = np.empty((31, 15))
    assert kr.sigma_deviations(P, 15 + lam, np.empty((15, 15)), D)
    ref = MerweScaledSigmaPoints(15, alpha=alpha, beta=2.0, kappa=kappa,
                                 sqrt_method=lambda M: np.linalg.cholesky(M).T).sigma_points(np.zeros(15), P)
    np.testing.assert_allclose(D, ref, rtol=0, atol=1e-12)
    assert not kr.sigma_deviations(-P, 15 + lam, np.empty((15, 15)), D)


def test_update_kernel_is_filterpys_ukf_on_a_nonlinear_problem():
    # a 4-state target seen by range and a smooth function of position: filterpy's UKF update
    rng = np.random.default_rng(5)
    n = 4
    x = np.array([30.0, 40.0, 1.0, -2.0])
    P = _spd(rng, n) * 0.5
    R = np.diag([0.3, 0.2])

    def hx(s):
        s = np.atleast_2d(s)
        return np.column_stack([np.hypot(s[:, 0], s[:, 1]), s[:, 0] * s[:, 2] / 10.0])

    pts = MerweScaledSigmaPoints(n, alpha=0.5, beta=2.0, kappa=0.0,
                                 sqrt_method=lambda M: np.linalg.cholesky(M).T)
    ukf = UnscentedKalmanFilter(dim_x=n, dim_z=2, dt=1.0, hx=lambda s: hx(s)[0], fx=lambda s, dt: s, points=pts)
    ukf.x, ukf.P, ukf.Q, ukf.R = x.copy(), P.copy(), np.zeros((n, n)), R
    z = np.array([52.0, 2.5])
    ukf.predict()
    ukf.update(z)

    lam = 0.25 * n - n
    D = np.empty((2 * n + 1, n))
    assert kr.sigma_deviations(P, n + lam, np.empty((n, n)), D)
    Wm, Wc = filters.merwe_weights(n, 0.5, 2.0, 0.0)
    ok, dx, Pn, nu, Pzz = kr.unscented_update(P, D, hx(x + D), Wm, Wc, z, np.diag(R).copy(), np.zeros(2, np.bool_),
                                              2, np.empty((2, 2)))
    assert ok
    np.testing.assert_allclose(x + dx, ukf.x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(Pn, ukf.P, rtol=0, atol=1e-9)
    np.testing.assert_allclose(Pzz, ukf.S, rtol=0, atol=1e-9)
    np.testing.assert_allclose(nu, ukf.y, rtol=0, atol=1e-9)


def test_preintegrated_sigma_points_follow_the_mechanization():
    # one 1 s cycle of a string turning 10 deg/s about its axis on a 45 deg hole: the 30 sigma points
    # of a Case 1-sized covariance propagated sample by sample (as the full UKF does) against the
    # one-step propagation of their deviations
    dt, K = 0.01, 100
    lat, h = np.radians(51.2), 800.0
    inc = np.radians(45.0)
    from mwd import attitude, earth

    q0 = attitude.quat_from_inc_azi_tf(inc, np.radians(208.0), 0.3)
    C_bn = attitude.C_from_quat(q0)
    g = earth.normal_gravity(lat, h)
    rate = np.array([0.0, np.radians(10.0), 0.0])  # body y is the tool axis
    dtheta = np.tile(rate * dt, (K, 1))
    # the specific force of a tool at rest, resolved in the turning body frame
    dv = np.empty((K, 3))
    for k in range(K):
        Ck = C_bn @ attitude.C_from_quat(attitude.quat_from_rotvec(rate * dt * (k + 0.5)))
        dv[k] = Ck.T @ np.array([0.0, 0.0, g]) * dt
    x = filters.NavStates(q0[None, :], np.array([[0.05, -0.08, -0.02]]), np.array([[lat, -1.99, h]]),
                          np.array([[1e-5, -2e-5, 3e-5]]), np.array([[2e-3, -1e-3, 4e-3]]))
    sig = np.array([0.2, 0.2, 0.2, 0.01, 0.01, 0.01, 1e-3, 1e-3, 2e-2, 2e-5, 2e-5, 2e-5, 7.4e-3, 7.4e-3, 7.4e-3])
    D = np.empty((31, 15))
    assert kr.sigma_deviations(np.diag(sig**2), 15 * 0.25, np.empty((15, 15)), D)
    # full: every sigma point through the mechanization
    X = filters.boxplus(x, D)
    pd0 = np.zeros((31, 3))
    propagate_batch(X.q, X.v, X.pos, pd0.copy(), pd0.copy(), dtheta, dv, dt, X.bg, X.ba)
    full = filters.boxminus(X, X.take(0))
    # reduced: the mean through the mechanization, the deviations in one step
    Fs = np.zeros((15, 15))
    kr.slow_couplings(lat, h, x.v[0, 0], x.v[0, 1], Fs)
    dV, dP, JR, JVg, JPg, JPa = kr.preintegrate(x.bg[0], x.ba[0], dtheta, dv, dt, np.zeros(3))
    out = np.empty((31, 15))
    kr.propagate_deviations(D, x.q[0], dV, dP, JR, JVg, JPg, JPa, Fs, K * dt, out)
    change = np.abs(full - D).max(axis=0)  # how much each state's deviations moved over the cycle
    err = np.abs(out - full).max(axis=0)
    # position within 0.1 mm, velocity within 0.03 mm/s and attitude within 1e-7 rad, of moves of about
    # 19 mm, 19 mm/s and 3e-5 rad; the biases untouched
    assert np.all(err[0:3] < 1e-4) and np.all(err[3:6] < 3e-5) and np.all(err[6:9] < 1e-7), (err, change)
    assert np.all(change[3:6] > 1e-3)  # the check is not trivial: the velocity deviations do move
    np.testing.assert_array_equal(out[:, 9:], D[:, 9:])


@pytest.fixture(scope="module")
def full_ukf(short_scenario):
    """The full UKF's run of the short scenario with its whole covariance, the yardstick of each prediction
    (read only)."""
    return scenarios.run(short_scenario, "ukf", full_cov=True)


@pytest.mark.parametrize("prediction", list(reduced.PREDICTIONS))
def test_reduced_ukf_runs_like_the_ukf(short_scenario, full_ukf, prediction):
    u = full_ukf
    r = scenarios.run(short_scenario, "ukf-reduced", full_cov=True, filter_options={"prediction": prediction})
    assert r.estimates.updates == u.estimates.updates
    assert r.estimates.nis.shape == u.estimates.nis.shape
    np.testing.assert_array_equal(np.isfinite(r.estimates.nis), np.isfinite(u.estimates.nis))
    assert r.estimates.cov.shape == u.estimates.cov.shape
    np.testing.assert_allclose(np.sqrt(np.diagonal(r.estimates.cov, axis1=1, axis2=2)), r.estimates.sigma, rtol=1e-12)
    # the same accuracy as the full UKF on the same draws (the goal of the comparison: within 5 %)
    np.testing.assert_allclose(r.rms.to_numpy(), u.rms.to_numpy(), rtol=0.05)
    again = scenarios.run(short_scenario, "ukf-reduced", filter_options={"prediction": prediction})
    np.testing.assert_array_equal(again.estimates.pos, r.estimates.pos)


def test_bad_filter_names_and_options_are_refused(short_scenario):
    from mwd import cli, montecarlo

    with pytest.raises(ValueError, match=r"filter: 'ukf-fast' must be one of 'ukf', 'ekf', 'ukf-reduced'"):
        scenarios.run(short_scenario, "ukf-fast")
    with pytest.raises(ValueError, match=r"filter: 'UKF'"):
        montecarlo.run_draws(short_scenario, "UKF", [1])
    with pytest.raises(ValueError, match=r"prediction: 'cubic' must be one of 'preintegrated', 'linear'"):
        scenarios.run(short_scenario, "ukf-reduced", filter_options={"prediction": "cubic"})
    with pytest.raises(SystemExit) as exc:
        cli.main(["simulate", "case1", "--filter", "ukf-fast"])
    assert exc.value.code == 2


def test_reduced_ukf_reports_divergence_with_time_and_step(short_scenario):
    from dataclasses import replace

    scn = replace(short_scenario, filter=replace(short_scenario.filter, p0=(float("nan"),) + (0.1,) * 14))
    with pytest.raises(filters.FilterDivergence, match=r"t = 61\.00 s \(the sigma points of the prediction"):
        scenarios.run(scn, "ukf-reduced")
    with pytest.raises(filters.FilterDivergence, match=r"t = 61\.00 s \(the sigma points of the update; updates zupt"):
        scenarios.run(scn, "ukf-reduced", filter_options={"prediction": "linear"})


def test_cached_table_is_the_mean_of_its_draws():
    table, prov = reduced.read_csv(which="table")
    draws, prov_d = reduced.read_csv(which="draws")
    assert prov == prov_d
    for row in table.itertuples():
        d = draws[(draws.case == row.case) & (draws["filter"] == row.filter) & draws.positive_definite]
        assert len(d) == row.draws and d.seed.min() == row.seed_first and d.seed.max() == row.seed_last
        for c in metrics.RMS_COLUMNS:
            assert getattr(row, c) == d[c].mean()
    for case in table.case.unique():
        from mwd import montecarlo

        assert prov[f"scenario hash {case}"] == montecarlo.scenario_hash(scenarios.load_scenario(case))


def test_cached_draw_is_reproduced_bit_for_bit():
    # the cheapest case (0.2 m/s): rerun its first draw with the reduced UKF; the full UKF's draws are those
    # of the Monte Carlo cache (mwd.results, whose own test reruns a full-UKF draw), row for row
    from mwd import montecarlo, results

    draws, _ = reduced.read_csv(which="draws")
    case = "case3" if "case3" in set(draws.case) else draws.case.iloc[0]
    scn = scenarios.load_scenario(case)
    cached = draws[(draws.case == case) & (draws["filter"] == "ukf-reduced")].sort_values("seed").iloc[0]
    row, _ = montecarlo.draw(scn, "ukf-reduced", int(cached.seed), scenarios.error_free(scn))
    for c in metrics.RMS_COLUMNS:
        assert row[c] == cached[c], ("ukf-reduced", c, row[c], cached[c])
    compared = 0
    for name in sorted(set(draws.case)):
        if f"{name}_ukf" not in results.JOBS:
            continue
        mc = results.load(f"{name}_ukf").draws.set_index("seed")
        full = draws[(draws.case == name) & (draws["filter"] == "ukf")].set_index("seed")
        both = full.index.intersection(mc.index)
        cols = list(metrics.RMS_COLUMNS)
        np.testing.assert_array_equal(full.loc[both, cols].to_numpy(float), mc.loc[both, cols].to_numpy(float))
        compared += len(both)
    assert compared >= 5