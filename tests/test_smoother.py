"""The Rauch-Tung-Striebel smoother of mwd.smoother.

Outside references: filterpy 1.4's ``KalmanFilter.rts_smoother`` (the linear
RTS smoother) and ``UnscentedKalmanFilter.rts_smoother`` (the unscented RTS
smoother, Särkkä 2008) on the same forward passes. Then the navigation
filters: the forward moments of the compiled and the Python EKF agree, the
smoothed covariance is below the filtered one, and on a short well the
smoothed errors are below the forward ones.
"""

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter, MerweScaledSigmaPoints, UnscentedKalmanFilter

from mwd import filters, metrics, scenarios, smoother

DT = 1.0
F_CV = np.array([[1.0, DT, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, DT], [0.0, 0.0, 0.0, 1.0]])
Q_CV = np.kron(np.eye(2), np.array([[DT**3 / 3, DT**2 / 2], [DT**2 / 2, DT]])) * 0.05
H_CV = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
R_CV = np.eye(2) * 4.0
ALPHA, BETA, KAPPA = 0.5, 2.0, 0.0


def _track(n=60, seed=3):
    rng = np.random.default_rng(seed)
    x = np.array([0.0, 1.0, 0.0, -0.5])
    xs, zs = [], []
    for _ in range(n):
        x = F_CV @ x + rng.multivariate_normal(np.zeros(4), Q_CV)
        xs.append(x)
        zs.append(H_CV @ x + rng.multivariate_normal(np.zeros(2), R_CV))
    return np.array(xs), np.array(zs)


def test_linear_rts_agrees_with_filterpy_kalman_filter():
    """The 'transition' (EKF) form against filterpy's KalmanFilter.rts_smoother, same forward pass."""
    truth, zs = _track()
    kf = KalmanFilter(dim_x=4, dim_z=2)
    kf.x, kf.P, kf.F, kf.Q, kf.H, kf.R = np.zeros(4), np.eye(4) * 10.0, F_CV, Q_CV, H_CV, R_CV
    xf, Pf, xp, Pp = kf.batch_filter(zs)
    ref_x, ref_P, ref_K, _ = kf.rts_smoother(xf, Pf)
    n = len(zs)
    xs, Ps, G = smoother.rts(list(xf), Pf, list(xp), Pp, np.repeat(F_CV[None], n, 0), "transition")
    np.testing.assert_allclose(np.array(xs), ref_x, rtol=0, atol=1e-10)
    np.testing.assert_allclose(Ps, ref_P, rtol=0, atol=1e-10)
    np.testing.assert_allclose(G[:-1], ref_K[:-1], rtol=0, atol=1e-12)
    # the smoother uses the future: its errors are smaller than the filter's
    assert np.sqrt(np.mean((np.array(xs) - truth) ** 2)) < np.sqrt(np.mean((xf - truth) ** 2))


def _unscented_forward(fx, x0, P0, zs, Q, hx, R):
    """filterpy's UKF forward pass, and the package's own moments of each prediction (sigma points
    of mwd.filters, cross-covariance of mwd.smoother) from the filtered moments it returned."""
    pts = MerweScaledSigmaPoints(4, alpha=ALPHA, beta=BETA, kappa=KAPPA)
    ukf = UnscentedKalmanFilter(dim_x=4, dim_z=2, dt=DT, hx=hx, fx=lambda x, dt: fx(x), points=pts)
    ukf.x, ukf.P, ukf.Q, ukf.R = x0.copy(), P0.copy(), Q, R
    xf, Pf = ukf.batch_filter(zs)
    Wm, Wc = filters.merwe_weights(4, ALPHA, BETA, KAPPA)
    n = len(zs)
    xp, Pp, C = np.zeros((n, 4)), np.zeros((n, 4, 4)), np.zeros((n, 4, 4))
    for k in range(1, n):
        d = filters.sigma_deviations(Pf[k - 1], ALPHA, KAPPA)
        Y = np.array([fx(xf[k - 1] + di) for di in d])
        xp[k] = Wm @ Y
        r = Y - xp[k]
        Pp[k] = smoother.cross_covariance(r, r, Wc) + Q
        C[k] = smoother.cross_covariance(d, r, Wc)
    return ukf, xf, Pf, xp, Pp, C


def _turning(x):
    """A nonlinear motion: constant speed, the heading turned by a rate that depends on the state."""
    px, vx, py, vy = x
    w = 0.05 * np.tanh(px / 20.0)
    c, s = np.cos(w * DT), np.sin(w * DT)
    return np.array([px + vx * DT, c * vx - s * vy, py + vy * DT, s * vx + c * vy])


@pytest.mark.parametrize("fx", [lambda x: F_CV @ x, _turning], ids=["linear", "nonlinear"])
def test_unscented_rts_agrees_with_filterpy_ukf(fx):
    """The 'cross' (UKF) form against filterpy's UnscentedKalmanFilter.rts_smoother."""
    truth, zs = _track()
    ukf, xf, Pf, xp, Pp, C = _unscented_forward(fx, np.zeros(4), np.eye(4) * 10.0, zs, Q_CV,
                                                lambda x: H_CV @ x, R_CV)
    ref_x, ref_P, ref_K = ukf.rts_smoother(xf, Pf)
    xs, Ps, G = smoother.rts(list(xf), Pf, list(xp), Pp, C, "cross")
    np.testing.assert_allclose(np.array(xs), ref_x, rtol=0, atol=1e-9)
    np.testing.assert_allclose(Ps, ref_P, rtol=0, atol=1e-9)
    np.testing.assert_allclose(G[:-1], ref_K[:-1], rtol=0, atol=1e-10)


def test_rts_refuses_an_unknown_link():
    with pytest.raises(ValueError, match="link_kind"):
        smoother.rts([np.zeros(1)], np.eye(1)[None], [np.zeros(1)], np.eye(1)[None], np.eye(1)[None], "gain")


def test_smooth_needs_the_moments():
    est = filters.Estimates(np.zeros(1), *(np.zeros((1, k)) for k in (4, 3, 3, 3, 3, 15)))
    with pytest.raises(ValueError, match="smooth=True"):
        smoother.smooth(est)


@pytest.fixture(scope="module")
def short_runs(short_scenario):
    """The short well with an outage of 200 s while drilling, both filters, forward and smoothed."""
    from dataclasses import replace

    scn = replace(short_scenario, aiding=replace(short_scenario.aiding, outages=((700.0, 900.0),)))
    shared = scenarios.error_free(scn)
    return {f: scenarios.run(scn, f, seed=2, shared=shared, smooth=True) for f in ("ekf", "ukf")}


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_smoothing_leaves_the_forward_run_alone(short_runs, name):
    r = scenarios.run(short_runs[name].scenario, name, seed=2)
    np.testing.assert_array_equal(r.estimates.pos, short_runs[name].estimates.pos)
    np.testing.assert_array_equal(r.estimates.sigma, short_runs[name].estimates.sigma)
    assert r.estimates.moments is None and r.smoothed is None


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_smoothed_covariance_is_below_the_filtered(short_runs, name):
    res = short_runs[name]
    Pf, Ps = res.estimates.cov, res.smoothed.cov
    eig = np.linalg.eigvalsh(Pf - Ps)
    scale = np.linalg.eigvalsh(Pf)[:, -1:]
    assert eig.min(axis=1).min() > -1e-9 * scale.max()
    # the last epoch has no future: the same
    np.testing.assert_array_equal(Ps[-1], Pf[-1])
    assert np.all(res.smoothed.sigma[:-1, :3] <= res.estimates.sigma[:-1, :3] * (1 + 1e-9))


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_smoothed_errors_below_the_forward(short_runs, name):
    res = short_runs[name]
    f = res.rms[["lat_m", "lon_m", "height_m"]].to_numpy()
    s = res.smoothed_rms[["lat_m", "lon_m", "height_m"]].to_numpy()
    assert np.all(s < f)
    # inside the outage most of all
    e, es = res.errors, res.smoothed_errors
    inside = (e.t_s >= 700) & (e.t_s < 900)
    h = np.hypot(e.lat_m[inside], e.lon_m[inside]).max()
    hs = np.hypot(es.lat_m[inside], es.lon_m[inside]).max()
    assert hs < 0.5 * h


def test_compiled_and_python_ekf_keep_the_same_moments(short_runs):
    res = short_runs["ekf"]
    scn = res.scenario
    py = scenarios.run(scn, "ekf", seed=2, smooth=True, filter_options={"compiled": False})
    a, b = res.estimates.moments, py.estimates.moments
    assert a.link_kind == b.link_kind == "transition"
    for k in ("pos_pred", "P_pred", "link", "P_filt"):
        x, y = getattr(a, k), getattr(b, k)
        np.testing.assert_allclose(x, y, rtol=1e-6, atol=1e-6 * np.abs(y).max())
    cols = ["lat_m", "lon_m", "height_m"]
    np.testing.assert_allclose(res.smoothed_errors[cols], py.smoothed_errors[cols], rtol=0, atol=1e-5)
    assert metrics.rms(py.smoothed_errors).lat_m == pytest.approx(res.smoothed_rms.lat_m, rel=1e-4)


@pytest.mark.parametrize("link_kind", ["transition", "cross"])
def test_rts_gains_in_blocks_are_the_one_at_a_time_bits(link_kind, monkeypatch):
    """The recursion with its gains computed in stacked blocks gives the bits of the plain loop."""
    rng = np.random.default_rng(4)
    n, m = 37, 15

    def spd():
        a = rng.normal(size=(n, m, m))
        return a @ np.swapaxes(a, 1, 2) + m * np.eye(m)

    P_filt, P_pred, link = spd(), spd(), rng.normal(size=(n, m, m))
    x_filt, x_pred = list(rng.normal(size=(n, m))), list(rng.normal(size=(n, m)))
    xs_ref, Ps_ref, G_ref = [None] * n, np.empty_like(P_filt), np.zeros_like(P_filt)
    xs_ref[-1], Ps_ref[-1] = x_filt[-1], P_filt[-1]
    for k in range(n - 2, -1, -1):  # the loop as written before the gains were stacked
        C = P_filt[k] @ link[k + 1].T if link_kind == "transition" else link[k + 1]
        Gk = np.linalg.solve(P_pred[k + 1], C.T).T
        xs_ref[k] = x_filt[k] + Gk @ (xs_ref[k + 1] - x_pred[k + 1])
        P = P_filt[k] + Gk @ (Ps_ref[k + 1] - P_pred[k + 1]) @ Gk.T
        Ps_ref[k] = 0.5 * (P + P.T)
        G_ref[k] = Gk
    for block in (1, 5, 1024):  # blocks that split the epochs unevenly, and one block for all
        monkeypatch.setattr(smoother, "_GAIN_BLOCK", block)
        xs, Ps, G = smoother.rts(x_filt, P_filt, x_pred, P_pred, link, link_kind)
        assert np.array_equal(np.array(xs), np.array(xs_ref)) and np.array_equal(Ps, Ps_ref)
        assert np.array_equal(G, G_ref)
    xs, Ps, _ = smoother.rts(x_filt[:1], P_filt[:1], x_pred[:1], P_pred[:1], link[:1], link_kind)
    assert np.array_equal(xs[0], x_filt[0]) and np.array_equal(Ps[0], P_filt[0])


@pytest.mark.parametrize("name", ["ekf", "ukf"])
def test_smooth_on_array_rows_is_the_navstates_recursion_bit_for_bit(short_runs, name):
    """smooth() runs the recursion on rows of the state arrays: the bits of the same recursion over NavStates."""
    est = short_runs[name].estimates
    m = est.moments
    n = est.t.size
    xf = [filters.NavStates(est.q[k:k + 1], est.v[k:k + 1], est.pos[k:k + 1], est.bg[k:k + 1], est.ba[k:k + 1])
          for k in range(n)]
    xp = [filters.NavStates(m.q_pred[k:k + 1], m.v_pred[k:k + 1], m.pos_pred[k:k + 1], m.bg_pred[k:k + 1],
                            m.ba_pred[k:k + 1]) for k in range(n)]
    xs, Ps, _ = smoother.rts(xf, m.P_filt, xp, m.P_pred, m.link, m.link_kind,
                             lambda x, d: filters.boxplus(x, d[None, :]), lambda x1, x0: filters.boxminus(x1, x0)[0])
    s = smoother.smooth(est)
    for k in ("q", "v", "pos", "bg", "ba"):
        assert np.array_equal(getattr(s, k), np.concatenate([getattr(x, k) for x in xs])), k
    assert np.array_equal(s.cov, Ps) and np.array_equal(s.sigma, np.sqrt(np.diagonal(Ps, axis1=1, axis2=2)))
