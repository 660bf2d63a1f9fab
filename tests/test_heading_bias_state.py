"""Tests of the heading-bias state (``filter.heading_bias_state``): the error a stop's magnetometer headings share
as a random-constant filter state, new at each stop (mwd.updates.heading_bias_table).

Outside references: the state's sensitivity and resets are checked on a simulated run against the drawn truth (the
measured headings less the true ones are nearly one value per stop, whose spread over the stops is the stop's
sigma of the sensor model); the white noise the headings keep is checked against the closed forms of averaging
(a white sequence of sigma per sample averaged over ``m`` samples has sigma / sqrt(m); band-limited vibration
averaged over ``T`` is its velocity's change over ``T`` divided by ``T``). The three filter paths (compiled EKF,
Python EKF, UKF) run the same case and must agree.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from mwd import aiding, consistency, filters, scenarios, sensors, updates
from mwd.units import DEG, wrap_pi


@pytest.fixture(scope="module")
def hb_scenario(short_scenario):
    """The short well with every second of a stop a heading, the stop's sigma from the sensors, the state on."""
    scn = short_scenario
    acfg = replace(scn.aiding, heading_mode="epoch", heading_per_stop=True, heading_sigma_from_sensors=True)
    white = consistency.heading_white_noise(scn.model, scn.environment, scn.terms, scn.schedule.rate_hz,
                                            acfg.update_rate)
    return replace(scn, aiding=acfg, filter=replace(scn.filter, heading_bias_state=True, heading_white=white))


@pytest.fixture(scope="module")
def hb_run(hb_scenario):
    return scenarios.run(hb_scenario, "ekf")


def test_the_white_noise_is_the_averaged_readings(short_scenario):
    scn = short_scenario
    m = scn.model
    w_B, w_f = consistency.heading_white_noise(m, scn.environment, scn.terms, 100.0, 1.0)
    assert w_B == pytest.approx(m.mag.noise / 10.0, rel=1e-12)
    v = aiding.vibration_velocity_rms(scn.environment.vibration_stationary, scn.environment.vibration_band)
    assert w_f == pytest.approx(math.hypot(m.accel.white_noise, math.sqrt(2) * v), rel=1e-12)
    # without the terms, nothing
    assert consistency.heading_white_noise(m, scn.environment, ("bias",), 100.0, 1.0) == (0.0, 0.0)


def test_the_state_takes_the_stops_shared_error_and_starts_anew_at_each_stop(hb_scenario, hb_run):
    res = hb_run
    meas, ref = res.measurements, res.ref
    k0 = int(round(hb_scenario.alignment_s * ref.rate_hz))
    epochs = np.nonzero(meas.k > k0)[0]
    tab = updates.tabulate(meas, epochs, meas.config)
    new, G, reset = updates.heading_bias_table(tab, meas, epochs, meas.config, hb_scenario.filter.heading_white)
    hd = np.flatnonzero(tab.avail[:, updates.HEADING])
    assert hd.size > 100 and not G[:, :updates.HEADING].any()
    stop = meas.station_id[epochs]
    # a reset wherever a new stop begins, nowhere else; g the stop's sigma over the state's prior
    np.testing.assert_array_equal(np.flatnonzero(reset), np.flatnonzero(np.diff(stop)) + 1)
    np.testing.assert_allclose(G[hd, updates.HEADING, 0], meas.heading_sigma[stop[hd]] / meas.config.heading_sigma)
    # the heading rows keep the white part only: far below the shared error, and the other kinds are as they were
    assert np.all(new.r[hd, updates.HEADING, 0] < (0.25 * meas.heading_sigma[stop[hd]]) ** 2)
    other = np.ones(updates.N_KINDS, bool)
    other[updates.HEADING] = False
    np.testing.assert_array_equal(new.r[:, other], tab.r[:, other])
    # the measured headings less the true ones: one error per stop, its spread within a stop the white part
    k = meas.k[epochs[hd]]
    inc, azi, tf = filters.tool_angles_batch(ref.q_bn[k])
    true = np.where(tab.aux[hd, updates.HEADING, 0] != 0, azi + tf, azi)
    err = wrap_pi(tab.z[hd, updates.HEADING, 0] - true)
    within = [np.std(err[stop[hd] == s]) for s in np.unique(stop[hd])]
    shared = np.array([np.mean(err[stop[hd] == s]) for s in np.unique(stop[hd])])
    assert np.sqrt(np.mean(np.square(within))) < 0.2 * np.sqrt(np.mean(shared ** 2))
    assert 0.3 < np.sqrt(np.mean(shared ** 2)) / np.sqrt(np.mean(meas.heading_sigma[np.unique(stop[hd])] ** 2)) < 3


def test_compiled_ekf_python_ekf_and_ukf_agree_with_the_heading_bias_state(hb_scenario, hb_run):
    a = hb_run
    b = scenarios.run(hb_scenario, "ekf", filter_options={"compiled": False})
    assert a.estimates.aug_names == b.estimates.aug_names == (filters.HEADING_BIAS_STATE,)
    assert a.estimates.updates == b.estimates.updates
    np.testing.assert_allclose(a.estimates.q, b.estimates.q, rtol=0, atol=1e-6)
    np.testing.assert_allclose(a.estimates.aug, b.estimates.aug, rtol=0, atol=1e-3 * DEG)
    np.testing.assert_allclose(a.estimates.aug_sigma, b.estimates.aug_sigma, rtol=1e-5)
    u = scenarios.run(hb_scenario, "ukf")
    assert u.estimates.aug_names == (filters.HEADING_BIAS_STATE,)
    np.testing.assert_allclose(u.estimates.aug_sigma[-1], a.estimates.aug_sigma[-1], rtol=0.1)
    np.testing.assert_allclose(u.estimates.sigma[-1, 8], a.estimates.sigma[-1, 8], rtol=0.1)
    assert abs(u.estimates.aug[-1, 0] - a.estimates.aug[-1, 0]) < 0.5 * a.estimates.aug_sigma[-1, 0]
    # the state is seen: its sigma falls below its prior, and it starts at the prior again at each new stop
    s = a.estimates.aug_sigma[:, 0]
    assert s.min() < 0.8 * s[0]
    stop = a.measurements.station_id[np.nonzero(a.measurements.k > int(round(hb_scenario.alignment_s * 100)))[0]]
    new = np.flatnonzero(np.diff(stop)) + 1
    assert new.size >= 5 and np.all(s[new] > s[new - 1])


def test_defaults_keep_the_filter_as_it_was(short_scenario):
    assert short_scenario.filter.heading_bias_state is False
    assert short_scenario.filter.heading_white == (0.0, 0.0)


def test_bad_input_is_named(hb_scenario, tmp_path):
    with pytest.raises(ValueError, match="heading_bias_state: 'yes' must be true or false"):
        filters.FilterConfig(heading_bias_state="yes")
    with pytest.raises(ValueError, match="heading_white: \\(1.0, -1.0\\) must be two standard deviations"):
        filters.FilterConfig(heading_white=(1.0, -1.0))
    with pytest.raises(ValueError, match="heading_bias_state: the ukf-reduced filter has no heading-bias state"):
        scenarios.run(hb_scenario, "ukf-reduced")
    with pytest.raises(ValueError, match="heading_bias_state: heading_mode 'station' gives one heading per stop"):
        scenarios.run(replace(hb_scenario, aiding=replace(hb_scenario.aiding, heading_mode="station")), "ekf")
    with pytest.raises(ValueError, match="heading_white \\(0.0, 0.0\\) leaves the headings no noise"):
        scenarios.run(replace(hb_scenario, filter=replace(hb_scenario.filter, heading_white=(0.0, 0.0))), "ekf")
    src = tmp_path / "s.yaml"
    src.write_text("plan: thesis_table_5_4.yaml\nfilter:\n  heading_bias_state: maybe\n")
    with pytest.raises(ValueError, match=r"s.yaml: filter.heading_bias_state"):
        scenarios.load_scenario(src)


def test_the_scenario_file_derives_the_white_noise(tmp_path):
    src = tmp_path / "s.yaml"
    src.write_text("plan: thesis_table_5_4.yaml\nsensors:\n  preset: thesis_table_5_1\nfilter:\n"
                   "  heading_bias_state: true\n")
    scn = scenarios.load_scenario(src)
    assert scn.filter.heading_bias_state is True
    assert scn.filter.heading_white == consistency.heading_white_noise(
        scn.model, scn.environment, scn.terms, scn.schedule.rate_hz, scn.aiding.update_rate)
    assert sensors.TERMS == scn.terms and scn.filter.heading_white[0] > 0
