"""A filter configuration derived from the sensor model (mwd.filters.config_from_sensors, filter.from_sensors)."""

import math

import numpy as np
import pytest

from mwd import filters, scenarios, sensors

DEG_H = math.pi / 180 / 3600          # deg/h in rad/s
DEG_RTH = math.pi / 180 / 60          # deg/sqrt(h) in rad/sqrt(s)
G = 9.80665


def test_table_5_1_unit_gives_the_thesis_noise_and_biases():
    # thesis Table 5-1: gyro bias 4 deg/h, ARW 1.5 deg/sqrt(h), accelerometer bias 0.75 mg, VRW 60 ug/sqrt(Hz);
    # n_V 0.1 per m/s^2 at the drilling level 2 m/s^2 raises the ARW by 20 % (thesis eq. 4.10)
    m = sensors.load_preset("thesis_table_5_1")
    quiet = filters.config_from_sensors(m)
    assert quiet.q_att == pytest.approx(1.5 * DEG_RTH, rel=1e-12)
    assert quiet.q_vel == pytest.approx(60e-6 * G, rel=1e-12)
    np.testing.assert_allclose(quiet.p0[9:12], 4 * DEG_H, rtol=1e-12)
    np.testing.assert_allclose(quiet.p0[12:15], 0.75e-3 * G, rtol=1e-12)
    drilling = filters.config_from_sensors(m, sensors.Environment(vibration_drilling=2.0))
    assert drilling.q_att == pytest.approx(1.2 * 1.5 * DEG_RTH, rel=1e-12)
    # Table 5-1 gives no bias instability or random walk: the typed filter's bias noise stays
    base = filters.FilterConfig()
    assert (quiet.q_bg, quiet.q_ba) == (base.q_bg, base.q_ba)
    # and what the model does not describe stays the typed filter's
    assert quiet.p0[:9] == base.p0[:9] and (quiet.q_pos, quiet.alpha) == (base.q_pos, base.alpha)
    # the typed numbers are Table 5-1 rounded up: within 4 % for the biases, 5 % for the drilling ARW
    np.testing.assert_allclose(quiet.p0[9:], base.p0[9:], rtol=0.04)
    assert drilling.q_att == pytest.approx(base.q_att, rel=0.05)


def test_stim300_datasheet_numbers():
    # STIM300 datasheet TS1524: ARW 0.15 deg/sqrt(h), VRW 0.06 m/s/sqrt(h), gyro bias instability 0.5 deg/h,
    # accelerometer bias instability 0.05 mg; the preset's correlation times 500 s and 100 s and run-to-run
    # biases 5 deg/h and 0.75 mg. A Gauss-Markov bias whose Allan deviation peaks at B has sigma B / 0.6174
    # (IEEE Std 952 fig. C.6 shape) and driving noise sigma sqrt(2 / tau).
    m = sensors.load_preset("stim300")
    c = filters.config_from_sensors(m, sensors.Environment(vibration_drilling=2.0))
    assert c.q_att == pytest.approx(0.15 * DEG_RTH, rel=1e-12)  # no n_V in the datasheet
    assert c.q_vel == pytest.approx(0.06 / 60, rel=1e-12)
    s_g = 0.5 * DEG_H / 0.6173642830660973
    s_a = 0.05e-3 * G / 0.6173642830660973
    assert c.q_bg == pytest.approx(s_g * math.sqrt(2 / 500), rel=1e-12)
    assert c.q_ba == pytest.approx(s_a * math.sqrt(2 / 100), rel=1e-12)
    np.testing.assert_allclose(c.p0[9:12], math.hypot(5 * DEG_H, s_g), rtol=1e-12)
    np.testing.assert_allclose(c.p0[12:15], math.hypot(0.75e-3 * G, s_a), rtol=1e-12)


P = {"plan": "thesis_table_5_4.yaml", "sensors": {"preset": "stim300"}}


def test_the_scenario_option_and_its_overrides():
    typed = scenarios.scenario_from_dict(P)
    assert typed.filter == filters.FilterConfig()  # default: Table 5-1's filter, whatever the unit
    derived = scenarios.scenario_from_dict({**P, "filter": {"from_sensors": True}})
    assert derived.filter == filters.config_from_sensors(derived.model, derived.environment)
    over = scenarios.scenario_from_dict({**P, "filter": {"from_sensors": True, "q_att": 1e-4, "alpha": 0.3}})
    assert (over.filter.q_att, over.filter.alpha, over.filter.q_bg) == (1e-4, 0.3, derived.filter.q_bg)
    with pytest.raises(ValueError, match=r"filter\.from_sensors: expected true or false, got 'yes'"):
        scenarios.scenario_from_dict({**P, "filter": {"from_sensors": "yes"}})


def test_considering_the_md_error_changes_the_covariance_only(short_scenario):
    from dataclasses import replace

    base = scenarios.run(short_scenario, "ekf", seed=3, full_cov=True)
    scn = replace(short_scenario, filter=replace(short_scenario.filter, consider_md_error="add"))
    con = scenarios.run(scn, "ekf", seed=3, full_cov=True)
    assert con.rms.equals(base.rms) and np.array_equal(con.estimates.pos, base.estimates.pos)
    # the MD error's variance is added along the tool axis (ENU), nowhere else
    from mwd import attitude

    t = attitude.C_from_quat(base.estimates.q)[:, :, 1]
    added = con.estimates.cov[:, :3, :3] - base.estimates.cov[:, :3, :3]
    np.testing.assert_allclose(added, 0.2 ** 2 * t[:, :, None] * t[:, None, :], atol=1e-12)
    np.testing.assert_array_equal(con.estimates.cov[:, 3:, :], base.estimates.cov[:, 3:, :])
    np.testing.assert_allclose(con.estimates.sigma[:, :3] ** 2, np.einsum("nii->ni", con.estimates.cov[:, :3, :3]),
                               rtol=1e-9)


def test_the_md_error_floor_raises_only_the_along_hole_variance(short_scenario):
    from dataclasses import replace

    from mwd import attitude

    base = scenarios.run(short_scenario, "ekf", seed=3, full_cov=True)
    scn = replace(short_scenario, filter=replace(short_scenario.filter, consider_md_error="floor"))
    con = scenarios.run(scn, "ekf", seed=3, full_cov=True)
    assert con.rms.equals(base.rms)
    t = attitude.C_from_quat(base.estimates.q)[:, :, 1]
    along = lambda P: np.einsum("ni,nij,nj->n", t, P[:, :3, :3], t)  # noqa: E731
    a0, a1 = along(base.estimates.cov), along(con.estimates.cov)
    np.testing.assert_allclose(a1, np.maximum(a0, 0.2 ** 2), rtol=1e-9)
    assert (a0 < 0.2 ** 2).mean() > 0.5  # the filter's own along-hole sigma is below the MD error's most of the run
    # across the hole nothing changes: a direction normal to t sees the same variance
    n = np.cross(t, [0.0, 0.0, 1.0])
    n /= np.linalg.norm(n, axis=1)[:, None]
    across = lambda P: np.einsum("ni,nij,nj->n", n, P[:, :3, :3], n)  # noqa: E731
    np.testing.assert_allclose(across(con.estimates.cov), across(base.estimates.cov), rtol=1e-9, atol=1e-15)
    # without the full covariance kept the run still floors it, and returns the same sigmas
    light = scenarios.run(scn, "ekf", seed=3)
    assert light.estimates.cov is None
    np.testing.assert_array_equal(light.estimates.sigma, con.estimates.sigma)
    with pytest.raises(ValueError, match=r"filter\.consider_md_error: 'yes' must be one of off, add, floor"):
        scenarios.scenario_from_dict({**P, "filter": {"consider_md_error": "yes"}})
