"""The vibration the tool really makes, and the noise of a stop's magnetometer heading.

Outside references: the integral of a sinusoid (a sin(w t) has velocity
a (1 - cos(w t)) / w); first-order error propagation checked by a Monte Carlo
of the same readings (the heading is recomputed for random draws of the
magnetometer and accelerometer errors of the model); the information of n
fully correlated measurements equals that of one (Bar-Shalom, Li and
Kirubarajan 2001, sec. 5.4 on correlated measurement errors).
"""

import dataclasses

import numpy as np
import pytest

from mwd import aiding, attitude, imu, kinematics, magnetics, metrics, sensors, updates
from mwd.aiding import AidingConfig
from mwd.kinematics import DRILLING
from mwd.units import DEG


def test_vibration_velocity_integrates_the_force_in_the_navigation_frame(site):
    ref = kinematics.stationary_reference(site, 10.0, 100.0)
    n = len(ref) - 1
    w = 2 * np.pi * 5.0
    t = ref.t[1:]  # interval ends
    f = np.zeros((n, 3))
    f[:, 2] = 0.3 * (np.sin(w * t) - np.sin(w * ref.t[:-1])) / (w * ref.dt)  # the mean of 0.3 cos(w t) over each interval
    v = sensors.vibration_velocity(ref, f, ref.dt)
    C = ref.C_bn(0)
    expected = np.outer(0.3 * np.sin(w * ref.t) / w, C[:, 2])  # integral of a cos(w t) along body z, in ENU
    assert v.shape == (len(ref), 3)
    np.testing.assert_allclose(v, expected, atol=1e-12)  # interval means sum to the exact integral


def test_errors_are_taken_against_the_vibrating_tool(case1_reference):
    ref = case1_reference
    k = np.arange(100, len(ref), 100)
    est = type("E", (), {})()
    est.t = ref.t[k]
    est.q = ref.q_bn[k]
    est.v = ref.v_n[k] + 0.01
    est.pos = np.c_[ref.lat[k], ref.lon[k], ref.h[k]]
    vib = np.full((len(ref), 3), 0.01)
    assert np.abs(metrics.navigation_errors(ref, est)[["ve_mps", "vn_mps"]].to_numpy()).min() > 0.009
    e = metrics.navigation_errors(ref, est, vibration_velocity=vib)
    np.testing.assert_allclose(e[["vn_mps", "ve_mps", "vd_mps"]].to_numpy(), 0.0, atol=1e-12)


@pytest.mark.parametrize("inc_deg, azi_deg", [(30.0, 40.0), (60.0, 200.0), (89.0, 95.0), (2.0, 10.0)])
def test_heading_sigma_agrees_with_a_monte_carlo_of_the_sensor_errors(site, inc_deg, azi_deg):
    model = sensors.load_preset("thesis_table_5_1")
    C_bn = attitude.C_bn_from_inc_azi_tf(inc_deg * DEG, azi_deg * DEG, 35.0 * DEG)
    fld = magnetics.field_at(site, "2018-01-01")
    g = 9.81
    f_b = C_bn.T @ np.array([0.0, 0.0, g])  # ENU: +g up at rest
    H = fld.total * np.cos(fld.dip)
    B_n = np.array([H * np.sin(fld.declination), H * np.cos(fld.declination), -fld.total * np.sin(fld.dip)])
    B_b = C_bn.T @ B_n
    dT = 20.0
    sigma = aiding.heading_sigma_from_sensors(f_b, B_b, model, dT)[0]

    rng = np.random.default_rng(7)
    m = 20000
    mag, acc = model.mag, model.accel
    bb = B_b * (1 + rng.normal(0, mag.scale_factor, (m, 3))) + rng.normal(0, mag.bias, (m, 3))
    temp = acc.temp_linear * dT + acc.temp_quadratic * dT**2
    fb = (f_b * (1 + rng.normal(0, acc.scale_factor, (m, 3))) + rng.normal(0, acc.bias, (m, 3))
          + temp * rng.choice([-1.0, 1.0], (m, 3)))
    inc, azi, tf = magnetics.survey_from_readings(fb, bb)
    inc0, azi0, tf0 = magnetics.survey_from_readings(f_b, B_b)
    bearing = inc0 < 5 * DEG
    h = np.where(bearing, azi + tf, azi)
    h0 = azi0 + tf0 if bearing else azi0
    err = (h - h0 + np.pi) % (2 * np.pi) - np.pi
    assert sigma == pytest.approx(np.std(err), rel=0.05)  # 20,000 draws: 0.5 % standard error of a std


def test_a_stop_gives_the_information_of_one_heading(case1_reference, case1_imu, s_well, site):
    B = imu.ideal_magnetometer(case1_reference, "2018-01-01")
    decl = magnetics.field_at(site, "2018-01-01").declination
    for per_stop in (True, False):
        cfg = AidingConfig(heading_per_stop=per_stop)
        m = aiding.make_measurements(case1_reference, case1_imu.f_b, B, s_well, cfg, decl,
                                     np.random.default_rng(5))
        epochs = np.arange(m.t.size)
        avail, z, r, aux = updates.KINDS[updates.KIND_NAMES.index("heading")].tabulate(m, epochs, cfg)
        stops = m.station_id[avail]
        info = np.bincount(stops, weights=1.0 / r[avail, 0])  # information of each stop (1/rad^2)
        used = np.unique(stops)
        if per_stop:
            np.testing.assert_allclose(info[used], 1.0 / cfg.heading_sigma**2, rtol=1e-12)
        else:
            assert (info[used] >= 100 / cfg.heading_sigma**2).all()  # a 5-min stop gives > 100 headings


def test_station_heading_sigma_comes_from_the_sensor_model(case1_reference, case1_imu, s_well, site):
    B = imu.ideal_magnetometer(case1_reference, "2018-01-01")
    decl = magnetics.field_at(site, "2018-01-01").declination
    model = sensors.load_preset("thesis_table_5_1")
    cfg = AidingConfig(heading_sigma_from_sensors=True)
    m = aiding.make_measurements(case1_reference, case1_imu.f_b, B, s_well, cfg, decl, np.random.default_rng(5),
                                 model=model)
    ok = np.isfinite(m.heading)
    assert ok.sum() > 20
    # the unit of Table 5-1 surveys to a few tenths of a degree, not Table 5-3's 1 deg
    assert (m.heading_sigma[ok] > 0.1 * DEG).all() and (m.heading_sigma[ok] < 1.0 * DEG).all()
    off = aiding.make_measurements(case1_reference, case1_imu.f_b, B, s_well,
                                   dataclasses.replace(cfg, heading_sigma_from_sensors=False), decl,
                                   np.random.default_rng(5), model=model)
    np.testing.assert_array_equal(off.heading_sigma, cfg.heading_sigma)


def test_a_vibrating_truth_changes_only_the_velocity_errors(short_scenario):
    from mwd import scenarios

    mean = scenarios.run(short_scenario, "ekf", seed=3)
    vib = scenarios.run(dataclasses.replace(short_scenario, velocity_truth="vibrating"), "ekf", seed=3)
    vel = ["vn_mps", "ve_mps", "vd_mps"]
    others = [c for c in mean.rms.index if c not in vel]
    np.testing.assert_array_equal(vib.rms[others].to_numpy(), mean.rms[others].to_numpy())
    # the strapdown solution follows the vibration (2 m/s^2 in 2-20 Hz: 0.05 m/s RMS), which the mean path lacks
    assert (vib.rms[vel] < 0.8 * mean.rms[vel]).all()


def test_velocity_truth_is_read_from_the_scenario_file(tmp_path):
    from mwd import scenarios

    base = {"name": "t", "plan": "thesis_table_5_4.yaml", "schedule": {"speed_mps": 0.2}}
    assert scenarios.scenario_from_dict(base, source="t.yaml").velocity_truth == "mean"
    assert scenarios.scenario_from_dict({**base, "velocity_truth": "vibrating"},
                                        source="t.yaml").velocity_truth == "vibrating"
    with pytest.raises(ValueError, match="t.yaml: velocity_truth"):
        scenarios.scenario_from_dict({**base, "velocity_truth": "wobbly"}, source="t.yaml")
