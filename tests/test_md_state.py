"""Tests of the MD error as a 16th filter state (``FilterConfig.md_error_state``).

Outside references: the augmented EKF update is checked against filterpy's
:class:`filterpy.kalman.KalmanFilter` on the same linearised problem (the
state augmented by the MD error, the measurement matrix with its column), and
the MD state's prediction against the closed form of a first-order
Gauss-Markov process (Brown and Hwang 2012, §2.9: ``x_k+1 = e^(-T/tau) x_k + w``,
``var w = sigma^2 (1 - e^(-2T/tau))``). The sensitivities are checked on a
simulated run: the true state and the true MD error must satisfy the
augmented station and CUPT models to within their remaining noise.
"""

from dataclasses import replace

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from mwd import filters, scenarios, updates
from mwd.kinematics import DRILLING


@pytest.fixture(scope="module")
def md_scenario(short_scenario):
    return replace(short_scenario, filter=replace(short_scenario.filter, md_error_state=True))


def _state(rng):
    from mwd import attitude

    q = attitude.quat_from_inc_azi_tf(0.6, 1.1, 0.3)[None, :]
    return filters.NavStates(q, np.array([[0.05, 0.12, -0.08]]), np.array([[0.9, -2.0, 600.0]]),
                             rng.normal(size=(1, 3)) * 1e-5, rng.normal(size=(1, 3)) * 1e-3)


def test_augmented_ekf_update_is_filterpys_kalman_filter():
    # one station update of the Python EKF with the MD state, against filterpy's linear Kalman
    # filter on the same linearisation: x = (15 error states, MD error), H = [dh/dx, g]
    from mwd.earth import SurfaceLocation

    rng = np.random.default_rng(3)
    origin = SurfaceLocation(0.9, -2.0, 600.0)
    x = _state(rng)
    ekf = filters.EKF(x, filters.FilterConfig(), compiled=False)
    ekf.augment_md(0.2, 3600.0)
    ekf.md = 0.07
    A = rng.normal(size=(16, 16)) * 0.01
    ekf.P = ekf.P + A @ A.T
    P0, md0 = ekf.P.copy(), ekf.md
    g = np.array([0.3, 0.5, np.sqrt(1 - 0.34)])  # a unit tool axis (N, E, TVD)
    z0 = updates.h_position(x, origin)[0]
    z = z0 + np.array([0.1, -0.05, 0.2])
    R = np.diag([0.05**2] * 3)
    u = updates.make_update("station", z, R, origin)
    _, H15 = filters.measurement_jacobian(x, u.h, u.angles)
    ekf.update([u], 0.0, [g])
    kf = KalmanFilter(dim_x=16, dim_z=3)
    kf.x = np.zeros(16)
    kf.x[15] = md0
    kf.P = P0.copy()
    kf.R = R
    kf.H = np.column_stack([H15, g])
    # the linearised model about the estimate: z - h(x) - g md = H (dx) with dx(15) about zero
    kf.update(z - z0 + H15 @ np.zeros(15))
    np.testing.assert_allclose(ekf.md, kf.x[15], rtol=0, atol=1e-9)
    dpos = filters.boxminus(ekf.x, x)[0]
    np.testing.assert_allclose(dpos, kf.x[:15], rtol=0, atol=1e-7)
    np.testing.assert_allclose(ekf.P, kf.P, rtol=0, atol=1e-10)


def test_md_state_prediction_is_the_gauss_markov_closed_form(md_scenario):
    sigma, tau = 0.2, 600.0
    ekf = filters.EKF(_state(np.random.default_rng(1)), filters.FilterConfig(), compiled=False)
    ekf.augment_md(sigma, tau)
    ekf.md = 0.1
    ekf.P[15, 15] = 0.01**2
    T = 1.0
    dth = np.zeros((100, 3))
    dv = np.tile([0.0, 0.0, 9.8 * 0.01], (100, 1))
    ekf.predict(dth, dv, T / 100, np.zeros(3), np.zeros(3), T)
    a = np.exp(-T / tau)
    assert ekf.md == pytest.approx(0.1 * a, rel=1e-14)
    assert ekf.P[15, 15] == pytest.approx(a * a * 0.01**2 + sigma**2 * (1 - a * a), rel=1e-12)
    # the 15 navigation states do not see the MD error in the dynamics
    assert not ekf.P[15, :15].any()


def test_true_state_satisfies_the_augmented_station_and_cupt_models(md_scenario):
    # the sign and size of g: at the true state, with the true MD error, the station and CUPT
    # residuals shrink from the MD error's size to their remaining noise
    res = scenarios.run(md_scenario, "ekf")
    ref, meas = res.ref, res.measurements
    epochs = np.nonzero(meas.k > 0)[0]
    tab = updates.tabulate(meas, epochs, meas.config)
    tab_md, G = updates.md_state_table(tab, meas, epochs, meas.config)
    e_true = meas.md[epochs] - ref.md[meas.k[epochs]]
    before, after = [], []
    for c in (updates.STATION, updates.CUPT):
        for i in np.nonzero(tab.avail[:, c])[0][::7]:
            k = meas.k[epochs[i]]
            x = filters.NavStates(ref.q_bn[k:k + 1], ref.v_n[k:k + 1],
                                  np.array([[ref.lat[k], ref.lon[k], ref.h[k]]]), np.zeros((1, 3)), np.zeros((1, 3)))
            kd = updates.KINDS[c]
            h = kd.model(x, tab.aux[i, c], md_scenario.plan.surface, 3)[0]
            r = tab.z[i, c, :3] - h
            before.append(np.linalg.norm(r))
            after.append(np.linalg.norm(r - G[i, c] * e_true[i]))
    before, after = np.array(before), np.array(after)
    assert np.sqrt(np.mean(before**2)) > 0.05  # the MD error is there
    assert np.sqrt(np.mean(after**2)) < 0.3 * np.sqrt(np.mean(before**2))
    assert np.all(tab_md.r[tab.avail[:, updates.STATION], updates.STATION] == meas.config.position_floor**2)


def test_compiled_ekf_is_the_python_ekf_with_the_md_state(md_scenario):
    a = scenarios.run(md_scenario, "ekf")
    b = scenarios.run(md_scenario, "ekf", filter_options={"compiled": False})
    assert a.estimates.updates == b.estimates.updates
    np.testing.assert_allclose(a.estimates.pos[:, :2], b.estimates.pos[:, :2], rtol=0, atol=1e-11)
    # rounding of two orders of summation over thousands of epochs; the MD state, observed only
    # weakly, carries it into the height and itself (0.02 mm against an MD error of 0.2 m)
    np.testing.assert_allclose(a.estimates.pos[:, 2], b.estimates.pos[:, 2], rtol=0, atol=5e-5)
    np.testing.assert_allclose(a.estimates.q, b.estimates.q, rtol=0, atol=1e-7)
    np.testing.assert_allclose(a.estimates.sigma, b.estimates.sigma, rtol=1e-5)
    np.testing.assert_allclose(a.estimates.md, b.estimates.md, rtol=0, atol=5e-5)
    np.testing.assert_allclose(a.estimates.md_sigma, b.estimates.md_sigma, rtol=1e-6)
    assert a.estimates.md_sigma[0] <= 0.2 + 1e-12


def test_md_state_off_leaves_the_run_as_it_was(short_run, md_scenario):
    a = short_run("ekf")
    assert a.estimates.md is None and a.estimates.md_sigma is None
    u = scenarios.run(md_scenario, "ukf")
    e = scenarios.run(md_scenario, "ekf")
    # the UKF carries the same state: the two filters agree as they do without it
    np.testing.assert_allclose(e.rms.to_numpy(), u.rms.to_numpy(), rtol=0.1)
    np.testing.assert_allclose(e.estimates.md_sigma, u.estimates.md_sigma, rtol=0.1)


def test_bad_input_is_named(short_scenario, md_scenario, tmp_path):
    with pytest.raises(ValueError, match="md_error_state: with consider_md_error 'floor'"):
        filters.FilterConfig(md_error_state=True, consider_md_error="floor")
    with pytest.raises(ValueError, match="md_error_state: 'yes' must be true or false"):
        filters.FilterConfig(md_error_state="yes")
    with pytest.raises(ValueError, match="md_error_state: the ukf-reduced filter has no MD error state"):
        scenarios.run(md_scenario, "ukf-reduced")
    ekf = filters.EKF(_state(np.random.default_rng(0)), filters.FilterConfig())
    with pytest.raises(ValueError, match="md_error_state: the MD error's sigma -1"):
        ekf.augment_md(-1.0, 3600.0)
    src = tmp_path / "s.yaml"
    src.write_text("plan: thesis_table_5_4.yaml\nfilter:\n  md_error_state: 3\n")
    with pytest.raises(ValueError, match="md_error_state"):
        scenarios.load_scenario(src)


def test_smoother_carries_the_md_state(md_scenario):
    # the compiled and the Python EKF keep the same moments; the smoothed MD error is known
    # at least as well as the filtered one at every epoch, and better where data follow
    a = scenarios.run(md_scenario, "ekf", smooth=True)
    b = scenarios.run(md_scenario, "ekf", smooth=True, filter_options={"compiled": False})
    np.testing.assert_allclose(a.estimates.moments.aug_pred, b.estimates.moments.aug_pred, rtol=0, atol=5e-5)
    s = a.smoothed
    assert s.md.shape == s.md_sigma.shape == a.estimates.md.shape and s.sigma.shape[1] == 15
    assert np.all(s.md_sigma <= a.estimates.md_sigma * (1 + 1e-9))
    assert s.md_sigma[0] < 0.9 * a.estimates.md_sigma[0]
    np.testing.assert_allclose(s.md_sigma[-1], a.estimates.md_sigma[-1])
    np.testing.assert_allclose(b.smoothed.md, s.md, rtol=0, atol=1e-4)
