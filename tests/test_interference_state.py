"""Tests of the augmented filter states (mwd.filters.Augmentation) and the interference states in the filters.

Outside references: the augmented EKF update, with the MD error and three interference states on together, is
checked against filterpy's :class:`filterpy.kalman.KalmanFilter` on the same linearised problem; a random
constant's prediction against the closed form (Brown and Hwang 2012, §2.9 with an infinite correlation time:
``x_k+1 = x_k``, no driving noise), and a reset against a new, independent draw of the prior. The heading's
sensitivity to the readings is checked on a simulated run: at the true state, the measured headings less
``G b`` with the drawn interference and magnetometer biases ``b`` must be closer to the true headings than the
measured ones.
"""

import math
from dataclasses import replace

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from mwd import filters, interference, scenarios, updates
from mwd.earth import SurfaceLocation
from mwd.units import DEG, wrap_pi


@pytest.fixture(scope="module")
def itf_scenario(tmp_path_factory):
    """The short build-and-hold well with 300 nT axial and a cross-axial interference, a new BHA halfway."""
    d = tmp_path_factory.mktemp("itf")
    plan = d / "plan.yaml"
    plan.write_text("name: short\ntype: build-hold\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
                    "surface_elevation: 1119\nkop_tvd: 20\nbuild_rate: 8.4\ntarget_tvd: 220\ntarget_north: -80\n"
                    "target_east: -60\n")
    return scenarios.scenario_from_dict({
        "name": "short", "plan": str(plan), "seed": 1,
        "schedule": {"speed_mps": 0.2, "stop_s": 120, "initial_s": 300},
        "sensors": {"preset": "thesis_table_5_1"},
        "filter": {"interference_state": "body"},
        "magnetics": {"interference": {"axial_nT": 300, "cross_nT": [40, -30],
                                       "changes": [{"at_station": 6, "axial_nT": 450, "cross_nT": [-60, 50]}]}},
    }, source="short")


def _state(rng):
    from mwd import attitude

    q = attitude.quat_from_inc_azi_tf(0.6, 1.1, 0.3)[None, :]
    return filters.NavStates(q, np.array([[0.05, 0.12, -0.08]]), np.array([[0.9, -2.0, 600.0]]),
                             rng.normal(size=(1, 3)) * 1e-5, rng.normal(size=(1, 3)) * 1e-3)


def test_augmented_ekf_update_with_md_and_interference_is_filterpys_kalman_filter():
    # a station and a heading update stacked, the MD error and three interference states on together:
    # x = (15 error states, MD error, b_x, b_y, b_z), H = [dh/dx, G]
    rng = np.random.default_rng(5)
    origin = SurfaceLocation(0.9, -2.0, 600.0)
    x = _state(rng)
    ekf = filters.EKF(x, filters.FilterConfig(), compiled=False)
    ekf.augment_md(0.2, 3600.0)
    ekf.augment(filters.INTERFERENCE_STATES, [500.0] * 3, [math.inf] * 3)
    assert ekf.aug.names == ("md",) + filters.INTERFERENCE_STATES and ekf.P.shape == (19, 19)
    ekf.aug.x[:] = [0.07, 20.0, 310.0, -40.0]
    A = rng.normal(size=(19, 19)) * 0.01
    ekf.P = ekf.P + A @ A.T
    P0, a0 = ekf.P.copy(), ekf.aug.x.copy()
    g_st = np.array([[0.3, 0, 0, 0], [0.5, 0, 0, 0], [np.sqrt(1 - 0.34), 0, 0, 0]])
    g_hd = np.array([[0.0, 2e-6, -1.1e-5, 3e-6]])  # rad/nT
    zs0 = updates.h_position(x, origin)[0]
    zh0 = updates.h_heading(x, False)[0]
    zs, zh = zs0 + [0.1, -0.05, 0.2], zh0 + 0.004
    us = updates.make_update("station", zs, np.diag([0.05**2] * 3), origin)
    uh = updates.make_update("heading", zh, np.array([[(0.5 * DEG) ** 2]]), origin, bearing=0.0)
    _, Hs = filters.measurement_jacobian(x, us.h, us.angles)
    _, Hh = filters.measurement_jacobian(x, uh.h, uh.angles)
    ekf.update([us, uh], 0.0, [g_st, g_hd])
    kf = KalmanFilter(dim_x=19, dim_z=4)
    kf.x = np.r_[np.zeros(15), a0]
    kf.P = P0.copy()
    kf.R = np.diag([0.05**2] * 3 + [(0.5 * DEG) ** 2])
    kf.H = np.vstack([np.column_stack([Hs, g_st]), np.column_stack([Hh, g_hd])])
    # z - h(x) = H (dx, a): with dx about zero the linear filter's measurement is z - h(x)
    kf.update(np.r_[zs - zs0, zh - zh0])
    np.testing.assert_allclose(ekf.aug.x, kf.x[15:], rtol=0, atol=1e-6)
    np.testing.assert_allclose(filters.boxminus(ekf.x, x)[0], kf.x[:15], rtol=0, atol=1e-7)
    np.testing.assert_allclose(ekf.P, kf.P, rtol=0, atol=1e-6 * np.abs(kf.P).max())
    assert ekf.md == pytest.approx(kf.x[15], abs=1e-9)


@pytest.mark.parametrize("cls", [filters.EKF, filters.UKF])
def test_a_random_constant_keeps_its_value_and_a_reset_draws_it_anew(cls):
    kw = {"compiled": False} if cls is filters.EKF else {}
    f = cls(_state(np.random.default_rng(1)), filters.FilterConfig(), **kw)
    f.augment(filters.INTERFERENCE_STATES[1:2], [500.0], [math.inf])
    f.aug.x[:] = 123.0
    f.P[15, 15] = 40.0**2
    f.P[15, 8] = f.P[8, 15] = 0.5 * 40.0 * math.sqrt(f.P[8, 8])
    dth, dv = np.zeros((100, 3)), np.tile([0.0, 0.0, 9.8 * 0.01], (100, 1))
    f.predict(dth, dv, 0.01, np.zeros(3), np.zeros(3), 1.0)
    # x_k+1 = x_k, no driving noise; the navigation states do not move it
    assert f.aug.x[0] == pytest.approx(123.0, rel=1e-12)
    assert f.P[15, 15] == pytest.approx(40.0**2, rel=1e-9)
    f.predict(dth, dv, 0.01, np.zeros(3), np.zeros(3), 2.0, reset=np.array([True]))
    # a new BHA: the prior again, independent of everything before
    assert f.aug.x[0] == 0.0
    assert f.P[15, 15] == pytest.approx(500.0**2, rel=1e-12)
    np.testing.assert_allclose(f.P[15, :15], 0.0, atol=1e-12)


def test_the_heading_sensitivity_takes_the_drawn_interference_out_of_the_headings(itf_scenario):
    res = scenarios.run(itf_scenario, "ekf")
    ref, meas = res.ref, res.measurements
    epochs = np.nonzero(meas.k > 0)[0]
    tab = updates.tabulate(meas, epochs, meas.config)
    G, reset = interference.interference_state_table(tab, meas, epochs, meas.config)
    itf = itf_scenario.magnetics.interference
    # the epochs that start anew: the first at or after the second BHA's start
    i_new = np.flatnonzero(reset)
    assert i_new.size == 1 and meas.t[epochs[i_new[0]]] >= itf.starts[1] > meas.t[epochs[i_new[0] - 1]]
    hd = np.flatnonzero(tab.avail[:, updates.HEADING])
    assert hd.size > 100 and not G[:, :updates.HEADING].any() and np.all(G[hd, updates.HEADING, 0] != 0)
    b = itf.field_b(meas.t[epochs[hd]]) + res.measured.constants["mag_bias"]
    k = meas.k[epochs[hd]]
    inc, azi, tf = filters.tool_angles_batch(ref.q_bn[k])
    true = np.where(tab.aux[hd, updates.HEADING, 0] != 0, azi + tf, azi)
    before = wrap_pi(tab.z[hd, updates.HEADING, 0] - true)
    after = wrap_pi(before - np.einsum("na,na->n", G[hd, updates.HEADING, 0], b))
    rms = lambda v: float(np.sqrt(np.mean(v ** 2)))  # noqa: E731
    assert rms(before) > 0.3 * DEG  # the interference is there
    assert rms(after) < 0.5 * rms(before)


def test_compiled_ekf_is_the_python_ekf_with_md_and_interference_states(itf_scenario):
    scn = replace(itf_scenario, filter=replace(itf_scenario.filter, md_error_state=True))
    a = scenarios.run(scn, "ekf")
    b = scenarios.run(scn, "ekf", filter_options={"compiled": False})
    assert a.estimates.aug_names == b.estimates.aug_names == ("md",) + filters.INTERFERENCE_STATES
    assert a.estimates.updates == b.estimates.updates
    # rounding of two orders of summation over thousands of epochs (as with the MD state alone)
    np.testing.assert_allclose(a.estimates.q, b.estimates.q, rtol=0, atol=1e-6)
    np.testing.assert_allclose(a.estimates.aug, b.estimates.aug, rtol=0, atol=0.05)
    np.testing.assert_allclose(a.estimates.aug_sigma, b.estimates.aug_sigma, rtol=1e-5)
    np.testing.assert_allclose(a.estimates.md, a.estimates.aug[:, 0])
    # the interference states start at their prior, and the build and the stations show them
    s_y = a.estimates.augmented("interference_y")[1]
    assert s_y[0] <= 500.0 + 1e-9 and s_y.min() < 0.5 * 500.0


def test_filter_estimates_the_interference_and_corrects_the_stations(itf_scenario):
    res = scenarios.run(itf_scenario, "ekf")
    itf = itf_scenario.magnetics.interference
    b = interference.filter_interference(res.estimates, float(res.estimates.t[-1]), itf.starts[1:])
    truth = itf.vectors + res.measured.constants["mag_bias"]
    # the axial state of each BHA within 3 sigma of the drawn interference plus bias
    for g, t_end in enumerate(list(itf.starts[1:]) + [float(res.estimates.t[-1])]):
        i = np.searchsorted(res.estimates.t, t_end, side="left") - 1
        sig = res.estimates.augmented("interference_y")[1][i]
        assert abs(b[g, 1] - truth[g, 1]) < 3 * sig + 30.0, (g, b[g], truth[g], sig)
    summary = interference.run_summary(res)
    assert interference.INS_FILTER in summary.index
    assert summary.loc[interference.INS_FILTER, "azimuth RMS (deg)"] < summary.loc["uncorrected",
                                                                                     "azimuth RMS (deg)"]


def test_ukf_carries_the_interference_states_as_the_ekf(itf_scenario):
    scn = replace(itf_scenario, filter=replace(itf_scenario.filter, interference_state="axial"))
    u = scenarios.run(scn, "ukf")
    e = scenarios.run(scn, "ekf")
    assert u.estimates.aug_names == ("interference_y",)
    np.testing.assert_allclose(u.estimates.aug_sigma[-1], e.estimates.aug_sigma[-1], rtol=0.1)
    np.testing.assert_allclose(u.estimates.aug[-1], e.estimates.aug[-1], atol=0.5 * e.estimates.aug_sigma[-1, 0])


def test_with_the_states_off_nothing_is_carried(short_run):
    r = short_run("ekf")
    assert r.estimates.aug is None and r.estimates.aug_names == () and r.estimates.md is None
    with pytest.raises(ValueError, match="augmented state: 'interference_y' is not among this run's"):
        r.estimates.augmented("interference_y")


def test_bad_input_is_named(itf_scenario, tmp_path):
    with pytest.raises(ValueError, match="interference_state: 'yes' must be one of 'off', 'axial', 'body'"):
        filters.FilterConfig(interference_state="yes")
    with pytest.raises(ValueError, match="interference_sigma: -5 nT must be a positive number"):
        filters.FilterConfig(interference_sigma=-5)
    with pytest.raises(ValueError, match="interference_state: the ukf-reduced filter has no interference states"):
        scenarios.run(itf_scenario, "ukf-reduced")
    ekf = filters.EKF(_state(np.random.default_rng(0)), filters.FilterConfig())
    ekf.augment(("interference_y",), [500.0], [math.inf])
    with pytest.raises(ValueError, match="ekf: the state 'interference_y' is already there"):
        ekf.augment(("interference_y",), [500.0], [math.inf])
    with pytest.raises(ValueError, match="sigma \\[0.0\\] and correlation time"):
        ekf.augment(("interference_x",), [0.0], [math.inf])
    src = tmp_path / "s.yaml"
    src.write_text("plan: thesis_table_5_4.yaml\nfilter:\n  interference_state: maybe\n")
    with pytest.raises(ValueError, match=r"s.yaml: filter.interference_state: .*maybe"):
        scenarios.load_scenario(src)
    src.write_text("plan: thesis_table_5_4.yaml\nfilter:\n  interference_sigma_nT: -1\n")
    with pytest.raises(ValueError, match=r"s.yaml: filter.interference_sigma_nT"):
        scenarios.load_scenario(src)


def test_the_cached_filter_runs_are_what_the_package_computes():
    # data/results/interference_filter.csv (tools/results_interference.py): rerun seed 1 of the sliding hold
    table = interference.read_filter_results()
    assert list(table.groupby("label", sort=False).size().index) == [j[0] for j in interference.FILTER_JOBS]
    assert (table.groupby("label").size() >= 20).all()
    stored = table[(table.label == "east-west hold, sliding") & (table.seed == 1)].iloc[0]
    row = interference.filter_draw(scenarios.load_scenario("ew_hold_sliding_interference"), 1)
    for k, v in row.items():
        assert stored[k] == v, k
