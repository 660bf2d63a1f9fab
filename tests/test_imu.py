"""Tests of mwd.imu: error-free IMU and magnetometer data.

Outside references: at rest the gyros read the Earth rate (WGS-84 omega_ie
= 7.292115e-5 rad/s, NIMA TR8350.2) and the accelerometers read normal
gravity (TR8350.2 eq. 4-1) upward; the magnetometers read the IGRF-14 field
(checked in test_magnetics); the thesis' alternative line/arc generator
(section 3.5) must agree with the inverse mechanization.
"""

import numpy as np
import pytest

from mwd import earth, imu, magnetics


def test_at_rest_gyros_read_earth_rate_and_accelerometers_gravity(case1_reference, case1_imu, site):
    im = case1_imu
    k = slice(10, 50000)  # the initial stationary period, vertical hole at the surface
    g = earth.normal_gravity(site.lat, site.h)
    np.testing.assert_allclose(np.linalg.norm(im.f_b[k], axis=1), g, rtol=1e-12)
    np.testing.assert_allclose(im.f_b[k, 1], -g, rtol=1e-12)  # +g up along -y (y points down hole)
    np.testing.assert_allclose(np.linalg.norm(im.omega_ib_b[k], axis=1), earth.OMEGA_IE, rtol=1e-9)
    # the vertical component of the Earth rate lies along the tool axis: -w sin(lat) on y
    np.testing.assert_allclose(im.omega_ib_b[k, 1], -earth.OMEGA_IE * np.sin(site.lat), rtol=1e-9)


def test_line_arc_method_agrees_with_inverse_mechanization(case1_reference, case1_imu, s_well, site):
    ref, im = case1_reference, case1_imu
    t_mid = ref.t[:-1] + 0.5 * ref.dt
    w, f = imu.line_arc_rates(s_well, ref.schedule, site, t_mid)
    dw = np.abs(w - im.omega_ib_b).max(axis=1)
    df = np.abs(f - im.f_b).max(axis=1)
    # Away from the few intervals that straddle a change of acceleration or
    # curvature (where an interval mean is not the mid-point value) the two
    # agree to 1e-9 rad/s; the specific force differs by the mechanization's
    # second-order rotation-compensation error, (dtheta^2 / 6) g ~ 5e-6 m/s^2
    # at 10 deg/s of string rotation, which the inverse absorbs.
    smooth = np.quantile(dw, 0.999)
    assert smooth < 1e-9
    assert np.quantile(df, 0.999) < 6e-6
    assert np.median(df) < 1e-12  # stationary half of the run: identical
    assert np.mean(dw > 1e-9) < 1e-3


def test_line_arc_method_rejects_a_turning_well(site):
    from mwd.kinematics import DrillingSchedule
    from mwd.survey import Survey

    turning = Survey.from_degrees([0, 100, 200], [0, 10, 20], [0, 30, 60], tie_on=(0, 0, 0))
    with pytest.raises(ValueError, match="one vertical plane"):
        imu.line_arc_rates(turning, DrillingSchedule(), site, [0.0])


def test_ideal_magnetometer_matches_the_survey_equations(case1_reference, site):
    ref = case1_reference.slice(0, 200)
    B = imu.ideal_magnetometer(ref, "2018-01-01")
    field = magnetics.field_at(site, "2018-01-01")
    np.testing.assert_allclose(np.linalg.norm(B, axis=1), field.total, rtol=1e-9)
    # at rest in the vertical hole: the survey equations give back the
    # north-referenced toolface (azimuth + toolface of the plan) from magnetic north
    f_b = np.tile([0.0, -9.8, 0.0], (len(ref), 1))
    inc, azi, tf = magnetics.survey_from_readings(f_b, B)
    expected = np.mod(ref.azi + ref.tf - field.declination, 2 * np.pi)
    np.testing.assert_allclose(np.angle(np.exp(1j * (tf - expected))), 0, atol=1e-9)


def test_imu_frame(case1_imu):
    df = imu.IMUData(case1_imu.t[:5], case1_imu.dtheta[:5], case1_imu.dv[:5], case1_imu.dt).to_frame()
    assert tuple(df.columns) == imu.IMU_COLUMNS


def test_with_constant_bias_adds_rate_times_interval():
    # a bias b (rad/s, m/s^2) adds b dt to every increment: the mean rates move by exactly b
    t = np.arange(1, 11) * 0.05
    data = imu.IMUData(t, np.full((10, 3), 1e-4), np.full((10, 3), -0.49), 0.05)
    bg, ba = np.array([2e-5, 0.0, -1e-5]), np.array([0.0, 7.4e-3, 0.0])
    out = imu.with_constant_bias(data, gyro_bias=bg, accel_bias=ba)
    np.testing.assert_allclose(out.omega_ib_b - data.omega_ib_b, np.broadcast_to(bg, (10, 3)), atol=1e-15)
    np.testing.assert_allclose(out.f_b - data.f_b, np.broadcast_to(ba, (10, 3)), atol=1e-13)
    assert out.dt == data.dt and out.t is data.t
    assert np.all(data.dtheta == 1e-4)  # the input is left alone
    assert np.array_equal(imu.with_constant_bias(data).dv, data.dv)


@pytest.mark.parametrize("bias", [(1.0, 2.0), (0.0, np.nan, 0.0)])
def test_with_constant_bias_refuses_a_bad_bias(bias):
    data = imu.IMUData(np.array([0.1]), np.zeros((1, 3)), np.zeros((1, 3)), 0.1)
    with pytest.raises(ValueError, match="gyro_bias"):
        imu.with_constant_bias(data, gyro_bias=bias)
