"""Tests of mwd.alignment: leveling, coarse, magnetic and two-position alignment.

Outside references:

* Groves (2013) §5.6.2 and Titterton and Weston (2004) ch. 10: at rest the
  TRIAD of gravity and the Earth rate gives the attitude exactly; the
  gyrocompass heading error is ``eps_E / (omega_ie cos lat)``.
* WGS-84 Earth rate omega_ie = 7.292115e-5 rad/s (NIMA TR8350.2 table 3.1):
  the horizontal Earth rate at 51.2123 deg N is 9.42 deg/h, so a 4 deg/h
  bias turns north by atan(4 / 9.42) = 23.0 deg (24.3 deg to first order,
  25.1 deg at worst over the bias direction).
* Thesis eqs. 5.1-5.3 (after Zhao et al. 2011): tilts b/g, heading error
  from the east gyro drift and east accelerometer bias (signs: our own
  derivation, see mwd.alignment.coarse_alignment_accuracy).
* Thesis eqs. 1.1-1.3 (mwd.magnetics, checked in test_magnetics) for the
  leveling and the magnetic heading; IGRF-14 declination (ppigrf).
* Thesis §5.2.3 / Lee et al. (1993): two positions 180 deg apart in toolface
  cancel the transverse biases; the mean of white noise over T seconds has
  standard deviation N / sqrt(T).
* Fine alignment on ZUPT (Groves 2013 §14.2; Titterton and Weston 2004
  §10.3): at rest a tilt error and the horizontal accelerometer bias are
  inseparable - the filter levels the *measured* specific force, and the tilt
  settles at the bias over g.
"""

import numpy as np
import pytest

from mwd import alignment as al
from mwd import attitude, earth, imu, kinematics, magnetics, sensors
from mwd.survey import Survey
from mwd.units import DEG, HOUR

DATE = "2018-01-01"


# --------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------

def resting_reference(site, inc, azi, tf, duration, rate_hz):
    """The tool at rest at the surface location with any inclination (a straight hole's first station)."""
    if inc == 0.0:
        return kinematics.stationary_reference(site, duration, rate_hz, azimuth=azi, toolface=tf)
    survey = Survey(np.array([0.0, 1.0]), np.full(2, inc), np.full(2, azi), "m", (0.0, 0.0, 0.0))
    sched = kinematics.DrillingSchedule(initial_stationary=duration, final_stationary=0.0, rate_hz=rate_hz,
                                        initial_toolface=tf)
    ref = kinematics.reference_trajectory(survey, sched, site, 0.0, 1.0)
    return ref.slice(0, int(round(duration * rate_hz)) + 1)


def heading_error(C_est, C_true):
    """Azimuth error (rad, estimated minus true) of the horizontal body axes: ``-dpsi_U``."""
    return -al.attitude_error(C_est, C_true)[2]


def two_position_run(site, duration, rate_hz, azimuth, toolface, model, seed, terms, inc=0.0):
    """One corrupted run: ``duration`` s at ``toolface``, then ``duration`` s turned by 180 deg.

    Both stops share one set of turn-on biases and independent noise (one
    call of :func:`mwd.sensors.corrupt` over the whole run); the turn itself
    is instantaneous. Returns (f1, w1, f2, w2, C_bn1, measured).
    """
    ref1 = resting_reference(site, inc, azimuth, toolface, 2 * duration, rate_hz)
    ref2 = resting_reference(site, inc, azimuth, toolface + np.pi, duration, rate_hz)
    ideal1, ideal2 = imu.ideal_imu(ref1), imu.ideal_imu(ref2)
    n1 = len(ideal1) - len(ideal2)
    dtheta = np.concatenate([ideal1.dtheta[:n1], ideal2.dtheta])
    dv = np.concatenate([ideal1.dv[:n1], ideal2.dv])
    ideal = imu.IMUData(ideal1.t.copy(), dtheta, dv, ideal1.dt)
    meas = sensors.corrupt(ideal, ref1, model, seed=seed, terms=terms)
    f, w = meas.imu.f_b, meas.imu.omega_ib_b
    return f[:n1], w[:n1], f[n1:], w[n1:], ref1.C_bn(0), meas


@pytest.fixture(scope="module")
def vertical(site):
    ref = kinematics.stationary_reference(site, 300.0, 10.0, azimuth=30 * DEG, toolface=40 * DEG)
    return ref, imu.ideal_imu(ref)


# --------------------------------------------------------------------------
# error-free data: exact attitude
# --------------------------------------------------------------------------

@pytest.mark.parametrize("azi_deg, tf_deg", [(0, 0), (30, 40), (200, 170), (0, 359), (123, 0), (275, 95)])
def test_coarse_alignment_vertical_tool_error_free(site, azi_deg, tf_deg):
    # Groves 2013 §5.6.2: with gravity and the WGS-84 Earth rate measured
    # without error the TRIAD is exact, also at the pitch = -90 deg attitude
    ref = kinematics.stationary_reference(site, 60.0, 10.0, azimuth=azi_deg * DEG, toolface=tf_deg * DEG)
    ideal = imu.ideal_imu(ref)
    C = al.coarse_alignment(ideal.f_b, ideal.omega_ib_b, site.lat)
    C_true = ref.C_bn(0)
    assert attitude.attitude_angle_between(C, C_true) < 1e-6
    np.testing.assert_allclose(C @ C.T, np.eye(3), atol=1e-14)
    # the vertical-hole rule: toolface is the bearing of body z
    inc, azi, tf = attitude.inc_azi_tf_from_C_bn(C)
    assert inc < 1e-9
    assert np.angle(np.exp(1j * (tf - (azi_deg + tf_deg) * DEG))) == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("inc_deg, azi_deg, tf_deg", [(5, 10, 300), (30, 208.2, 100), (60, 200, 100),
                                                      (90, 45, 10), (120, 300, 250)])
def test_coarse_alignment_inclined_tool_error_free(site, inc_deg, azi_deg, tf_deg):
    ref = resting_reference(site, inc_deg * DEG, azi_deg * DEG, tf_deg * DEG, 60.0, 10.0)
    ideal = imu.ideal_imu(ref)
    C = al.coarse_alignment(ideal.f_b, ideal.omega_ib_b, site.lat)
    assert attitude.attitude_angle_between(C, ref.C_bn(0)) < 1e-6


# --------------------------------------------------------------------------
# leveling and eqs. 5.1-5.3
# --------------------------------------------------------------------------

def test_leveling_matches_survey_equations_and_bias_gives_b_over_g(site):
    g = earth.normal_gravity(site.lat, site.h)
    b = 0.75e-3 * 9.80665  # Table 5-1 accelerometer bias, 0.75 mg
    # vertical tool: inclination error = transverse bias / g (eqs. 5.1-5.2)
    f_b, _ = magnetics.sensor_readings(0.0, 0.0, 0.0, magnetics.MagneticField(0.0, 1.2, 5e4), g)
    inc, tf = al.leveling(f_b)
    assert inc == 0.0 and np.isnan(tf)
    for bias in ([b, 0, 0], [0, 0, -b], [b / np.sqrt(2), 0, b / np.sqrt(2)]):
        inc, _ = al.leveling(f_b + bias)
        assert inc == pytest.approx(b / g, rel=1e-5)
    # an axial (y) bias only changes the magnitude: b / (g - b_y) exactly
    assert al.leveling(f_b + [b, 5 * b, 0])[0] == pytest.approx(np.arctan2(b, g - 5 * b), rel=1e-12)
    # inclined tool: same values as eqs. 1.1-1.2 in mwd.magnetics
    for inc0, tf0 in ((30 * DEG, 100 * DEG), (90 * DEG, 10 * DEG), (135 * DEG, 250 * DEG)):
        f_b, B_b = magnetics.sensor_readings(inc0, 1.0, tf0, magnetics.MagneticField(0.0, 1.2, 5e4), g)
        inc, tf = al.leveling(np.tile(f_b, (50, 1)))
        assert inc == pytest.approx(inc0, abs=1e-12) and tf == pytest.approx(tf0, abs=1e-12)
        i2, _, t2 = magnetics.survey_from_readings(f_b + [b, 0, 0], B_b)
        i1, t1 = al.leveling(f_b + [b, 0, 0])
        assert (i1, t1) == pytest.approx((i2, t2), abs=1e-14)
        # a high-side (z) bias moves the inclination by b cos I / g, a right-side
        # (x) bias moves the toolface by -b / (g sin I), to first order
        _, tf_x = al.leveling(f_b + _body(tf0, b, 0.0))
        inc_z, _ = al.leveling(f_b + _body(tf0, 0.0, b))
        assert inc_z - inc0 == pytest.approx(b * np.cos(inc0) / g, abs=(b / g) ** 2)
        assert tf_x - tf0 == pytest.approx(-b / (g * np.sin(inc0)), rel=1e-3)


def _body(tf, b_right, b_high):
    """Body-frame vector with components ``b_right`` along the right side and ``b_high`` along the high side."""
    r = np.array([np.cos(tf), 0.0, np.sin(tf)])  # right side in body axes (x, y, z)
    h = np.array([-np.sin(tf), 0.0, np.cos(tf)])  # high side
    return b_right * r + b_high * h


@pytest.mark.parametrize("inc_deg, azi_deg, tf_deg", [(0, 30, 40), (0, 200, 170), (45, 120, 60), (90, 300, 200)])
def test_coarse_alignment_errors_follow_eqs_5_1_to_5_3(site, inc_deg, azi_deg, tf_deg):
    # thesis eqs. 5.1-5.3 (signs from mwd.alignment's derivation): biases given
    # in ENU, put into body axes, then the TRIAD's error compared with the
    # first-order formulas
    g = earth.normal_gravity(site.lat, site.h)
    C = attitude.C_bn_from_inc_azi_tf(inc_deg * DEG, azi_deg * DEG, tf_deg * DEG)
    f_b = C.T @ [0.0, 0.0, g]
    w_b = C.T @ earth.earth_rate_n(site.lat)
    rng = np.random.default_rng(inc_deg + azi_deg)
    for _ in range(5):
        b_n = rng.normal(0.0, 1e-3 * g, 3)  # 1 mg
        eps_n = rng.normal(0.0, 0.05 * DEG / HOUR, 3)
        C_est = al.coarse_alignment(f_b + C.T @ b_n, w_b + C.T @ eps_n, site.lat)
        dpsi = al.attitude_error(C_est, C)
        pred = al.coarse_alignment_accuracy(b_n[1], b_n[0], eps_n[0], site.lat, g)
        # second-order terms: (b/g)^2 ~ 1e-6, (eps/w_h)^2 ~ 3e-5, and in the
        # tilts the cross term of composing a tilt and a heading rotation,
        # |dpsi_U| |tilt| / 2 ~ 1e-5
        np.testing.assert_allclose(dpsi[:2], [pred.east, pred.north], atol=2e-5)
        assert dpsi[2] == pytest.approx(pred.up, abs=1e-4)
        assert pred.heading == -pred.up
        assert heading_error(C_est, C) == pytest.approx(-pred.up, abs=1e-4)
    # the two terms of eq. 5.3 have opposite signs: an east accelerometer
    # bias and an east gyro drift that cancel
    b_e = 1e-3 * g
    eps_e = b_e / g * np.tan(site.lat) * earth.OMEGA_IE * np.cos(site.lat)
    C_est = al.coarse_alignment(f_b + C.T @ [b_e, 0, 0], w_b + C.T @ [eps_e, 0, 0], site.lat)
    assert abs(al.attitude_error(C_est, C)[2]) < 1e-6
    assert al.coarse_alignment_accuracy(0.0, b_e, eps_e, site.lat, g).up == pytest.approx(0.0, abs=1e-15)


# --------------------------------------------------------------------------
# gyrocompassing with MEMS and navigation-grade gyros
# --------------------------------------------------------------------------

def test_mems_gyro_bias_of_4_deg_per_hour_cannot_find_north(site, vertical):
    # WGS-84 Earth rate (TR8350.2 table 3.1): horizontal rate 9.42 deg/h at 51.2 deg N
    ref, ideal = vertical
    C = ref.C_bn(0)
    w_h = earth.OMEGA_IE * np.cos(site.lat)
    assert w_h / (DEG / HOUR) == pytest.approx(9.422, abs=1e-3)
    eps = 4.0 * DEG / HOUR
    C_est = al.coarse_alignment(ideal.f_b, ideal.omega_ib_b + C.T @ [eps, 0.0, 0.0], site.lat)
    err = heading_error(C_est, C)
    pred = al.gyrocompass_heading_error(eps, 0.0, 300.0, site.lat)
    assert err == pytest.approx(pred.bias, abs=1e-6)  # exact: -atan(eps / w_h)
    assert err / DEG == pytest.approx(-23.00, abs=0.01)
    # first order (eq. 5.3): eps / (w cos lat) = 4 / 9.42 rad = 24.3 deg, 6 % off at this size
    assert abs(err) == pytest.approx(eps / w_h, rel=0.06)
    # over all directions of a 4 deg/h horizontal bias the worst case is asin(4 / 9.42) = 25.1 deg
    worst = 0.0
    for beta in np.linspace(0.0, 2.0 * np.pi, 721):
        b_n = eps * np.array([np.sin(beta), np.cos(beta), 0.0])
        C_est = al.coarse_alignment(ideal.f_b, ideal.omega_ib_b + C.T @ b_n, site.lat)
        worst = max(worst, abs(heading_error(C_est, C)))
    assert worst == pytest.approx(np.arcsin(eps / w_h), abs=1e-4)
    assert worst / DEG == pytest.approx(25.12, abs=0.01)


def test_navigation_grade_gyrocompasses_to_below_0_1_deg(site):
    # Groves 2013 §5.6.2: navigation-grade gyros (0.005 deg/h) gyrocompass
    model = sensors.load_preset("navigation")
    ref = kinematics.stationary_reference(site, 600.0, 10.0, azimuth=30 * DEG, toolface=40 * DEG)
    ideal = imu.ideal_imu(ref)
    C = ref.C_bn(0)
    g = earth.normal_gravity(site.lat, site.h)
    sigma = al.gyrocompass_heading_error(0.0, model.gyro.white_noise, 600.0, site.lat).noise
    errs = []
    for seed in range(6):
        m = sensors.corrupt(ideal, ref, model, seed=seed, terms=("bias", "noise"))
        C_est = al.coarse_alignment(m.imu.f_b, m.imu.omega_ib_b, site.lat)
        err = heading_error(C_est, C)
        assert abs(err) < 0.1 * DEG
        eps_n = C @ m.constants["gyro_bias"]
        b_n = C @ m.constants["accel_bias"]
        pred = al.coarse_alignment_accuracy(b_n[1], b_n[0], eps_n[0], site.lat, g).heading
        assert abs(err - pred) < 5 * sigma  # the rest is noise
        errs.append(err)
    assert max(abs(e) for e in errs) / DEG < 0.1


# --------------------------------------------------------------------------
# two-position alignment
# --------------------------------------------------------------------------

def test_two_position_alignment_removes_transverse_biases(site):
    # thesis §5.2.3: toolface turned 180 deg; Table 5-1 turn-on biases only
    model = sensors.load_preset("thesis_table_5_1")
    g = earth.normal_gravity(site.lat, site.h)
    one, two = [], []
    for seed in range(6):
        f1, w1, f2, w2, C, m = two_position_run(site, 150.0, 10.0, 30 * DEG, 40 * DEG, model, seed, ("bias",))
        # one position: the drawn biases' eq. 5.3 heading error
        e1 = heading_error(al.coarse_alignment(f1, w1, site.lat), C)
        eps_n, b_n = C @ m.constants["gyro_bias"], C @ m.constants["accel_bias"]
        # (the gyro term exactly, the accelerometer term to first order: within 0.1 deg)
        assert e1 == pytest.approx(-np.arctan2(eps_n[0], earth.OMEGA_IE * np.cos(site.lat) + eps_n[1])
                                   + b_n[0] / g * np.tan(site.lat), abs=0.1 * DEG)
        res = al.two_position_alignment(f1, w1, f2, w2, site.lat)
        e2 = heading_error(res.C_bn, C)
        assert abs(e2) < 0.1 * DEG
        assert attitude.attitude_angle_between(res.C_bn, C) < 1e-6
        np.testing.assert_allclose(res.gyro_bias[[0, 2]], m.constants["gyro_bias"][[0, 2]], atol=1e-12)
        np.testing.assert_allclose(res.accel_bias[[0, 2]], m.constants["accel_bias"][[0, 2]], atol=1e-10)
        assert res.gyro_bias[1] == 0.0 and res.accel_bias[1] == 0.0
        np.testing.assert_allclose(res.C_bn2, C @ np.diag([-1.0, 1.0, -1.0]), atol=1e-6)
        one.append(e1)
        two.append(e2)
    one, two = np.abs(one) / DEG, np.abs(two) / DEG
    # with 4 deg/h (1 sigma) per axis the one-position error is tens of degrees
    assert one.max() > 20.0 and np.median(one) > 5.0
    assert two.max() < 1e-6


def test_two_position_with_noise_is_limited_by_the_angle_random_walk(site):
    # the mean of white noise over T s has std N / sqrt(T): heading 1 sigma
    # N / (sqrt(T) w cos lat), T the total time of both stops (9.1 deg for
    # Table 5-1's 1.5 deg/sqrt(h) over an hour)
    model = sensors.load_preset("thesis_table_5_1")
    T_each = 1800.0
    sigma = al.gyrocompass_heading_error(0.0, model.gyro.white_noise, 2 * T_each, site.lat).noise
    assert sigma / DEG == pytest.approx(9.12, abs=0.01)
    errs = []
    for seed in range(32):
        f1, w1, f2, w2, C, _ = two_position_run(site, T_each, 2.0, 30 * DEG, 40 * DEG, model, seed,
                                                ("bias", "noise"))
        errs.append(heading_error(al.two_position_alignment(f1, w1, f2, w2, site.lat).C_bn, C))
    rms = np.sqrt(np.mean(np.square(errs)))
    assert 1 / 1.5 < rms / sigma < 1.5
    assert abs(np.mean(errs)) < 3 * sigma / np.sqrt(len(errs))  # the bias is gone: no offset


def test_two_position_inclined_tool_keeps_the_axial_biases(site):
    # for an inclined tool the y (axial) biases have a horizontal part (eps_y sin I)
    # that the turn does not remove: the result is exactly the one-position
    # alignment with the y biases alone, and their eq. 5.3 error to first order
    model = sensors.load_preset("thesis_table_5_1")
    g = earth.normal_gravity(site.lat, site.h)
    f1, w1, f2, w2, C, m = two_position_run(site, 60.0, 10.0, 200 * DEG, 100 * DEG, model, 3, ("bias",),
                                            inc=60 * DEG)
    res = al.two_position_alignment(f1, w1, f2, w2, site.lat)
    y = np.array([0.0, 1.0, 0.0])
    b_g, b_a = m.constants["gyro_bias"], m.constants["accel_bias"]
    ref = resting_reference(site, 60 * DEG, 200 * DEG, 100 * DEG, 60.0, 10.0)
    ideal = imu.ideal_imu(ref)
    C_y = al.coarse_alignment(ideal.f_b + b_a * y, ideal.omega_ib_b + b_g * y, site.lat)
    assert attitude.attitude_angle_between(res.C_bn, C_y) < 1e-9
    eps_n, b_n = C @ (b_g * y), C @ (b_a * y)
    pred = al.coarse_alignment_accuracy(b_n[1], b_n[0], eps_n[0], site.lat, g)
    err = al.attitude_error(res.C_bn, C)
    assert abs(pred.up) > 0.5 * DEG  # a real residual, not a removed one
    # first order; eps_N / (w cos lat) = 3 % is the largest neglected term here
    np.testing.assert_allclose(err, [pred.east, pred.north, pred.up], rtol=0.05, atol=1e-5)
    np.testing.assert_allclose(res.gyro_bias[[0, 2]], b_g[[0, 2]], atol=1e-12)


def test_two_position_other_turns(site):
    # the bias separation holds for any turn that is not a whole revolution
    ref1 = resting_reference(site, 30 * DEG, 100 * DEG, 20 * DEG, 30.0, 10.0)
    i1 = imu.ideal_imu(ref1)
    b_g = np.array([3.0, -2.0, 1.5]) * DEG / HOUR
    b_a = np.array([1.0, 0.5, -0.7]) * 1e-3 * 9.80665
    y = np.array([0.0, 1.0, 0.0])
    C_y = al.coarse_alignment(i1.f_b + b_a * y, i1.omega_ib_b + b_g * y, site.lat)  # y biases only
    for turn in (90 * DEG, -120 * DEG, 200 * DEG):
        ref2 = resting_reference(site, 30 * DEG, 100 * DEG, 20 * DEG + turn, 30.0, 10.0)
        i2 = imu.ideal_imu(ref2)
        res = al.two_position_alignment(i1.f_b + b_a, i1.omega_ib_b + b_g, i2.f_b + b_a, i2.omega_ib_b + b_g,
                                        site.lat, turn=turn)
        np.testing.assert_allclose(res.gyro_bias[[0, 2]], b_g[[0, 2]], atol=1e-13)
        np.testing.assert_allclose(res.accel_bias[[0, 2]], b_a[[0, 2]], atol=1e-11)
        assert attitude.attitude_angle_between(res.C_bn, C_y) < 1e-9
        # C_bn2 is C_bn turned by `turn` about body y, as the reference's second stop
        assert attitude.attitude_angle_between(ref1.C_bn(0).T @ ref2.C_bn(0), res.C_bn.T @ res.C_bn2) < 1e-9


# --------------------------------------------------------------------------
# magnetic alignment
# --------------------------------------------------------------------------

@pytest.mark.parametrize("inc_deg, azi_deg, tf_deg", [(0, 0, 0), (0, 30, 40), (0, 200, 250), (30, 208.2, 100),
                                                      (60, 350, 10), (90, 90, 180), (130, 45, 300)])
def test_magnetic_alignment_error_free(site, inc_deg, azi_deg, tf_deg):
    ref = resting_reference(site, inc_deg * DEG, azi_deg * DEG, tf_deg * DEG, 20.0, 10.0)
    ideal = imu.ideal_imu(ref)
    B = imu.ideal_magnetometer(ref, DATE)
    D = magnetics.field_at(site, DATE).declination
    assert 14 * DEG < D < 16 * DEG  # Calgary, 2018
    C = al.magnetic_alignment(ideal.f_b, B, D)
    assert attitude.attitude_angle_between(C, ref.C_bn(0)) < 1e-6
    # the same heading as eqs. 1.1-1.3 plus the declination (mwd.magnetics)
    inc_m, azi_m, tf_m = magnetics.survey_from_readings(ideal.f_b.mean(0), B.mean(0))
    inc, azi, tf = attitude.inc_azi_tf_from_C_bn(C)
    assert inc == pytest.approx(inc_m, abs=1e-9)
    if inc_deg == 0:
        # vertical: azimuth 0, toolface = true bearing of body z = magnetic toolface + D
        assert azi == 0.0
        assert np.angle(np.exp(1j * (tf - tf_m - D))) == pytest.approx(0.0, abs=1e-9)
        assert np.angle(np.exp(1j * (tf - (azi_deg + tf_deg) * DEG))) == pytest.approx(0.0, abs=1e-6)
    else:
        assert np.angle(np.exp(1j * (azi - magnetics.true_azimuth(azi_m, D)))) == pytest.approx(0.0, abs=1e-9)
        assert tf == pytest.approx(tf_m, abs=1e-9)


def test_magnetic_alignment_wrong_declination_turns_heading(site, vertical):
    ref, ideal = vertical
    B = imu.ideal_magnetometer(ref, DATE)
    D = magnetics.field_at(site, DATE).declination
    C = al.magnetic_alignment(ideal.f_b, B, 0.0)  # declination forgotten
    assert heading_error(C, ref.C_bn(0)) == pytest.approx(-D, abs=1e-9)


# --------------------------------------------------------------------------
# formulas and bad input
# --------------------------------------------------------------------------

def test_gyrocompass_heading_error_formula(site):
    w_h = earth.OMEGA_IE * np.cos(site.lat)
    e = al.gyrocompass_heading_error(0.005 * DEG / HOUR, 0.002 * DEG / 60, 600.0, site.lat)
    assert e.bias == pytest.approx(-0.005 / 9.4223, rel=1e-4)
    assert e.noise == pytest.approx(0.002 * DEG / 60 / np.sqrt(600.0) / w_h, rel=1e-12)
    assert abs(e.bias) / DEG < 0.05 and e.noise / DEG < 0.05
    # vectorised over latitude; symmetric in the hemispheres
    e = al.gyrocompass_heading_error(4 * DEG / HOUR, 1.5 * DEG / 60, 3600.0, np.array([0.0, 0.5, -0.5]))
    assert e.bias.shape == (3,) and e.noise[1] == pytest.approx(e.noise[2])


def test_bad_input_raises_value_error_naming_the_argument(site, vertical):
    _, ideal = vertical
    f, w = ideal.f_b, ideal.omega_ib_b
    with pytest.raises(ValueError, match="f_b: expected samples of shape"):
        al.coarse_alignment(f[:, :2], w, site.lat)
    with pytest.raises(ValueError, match="omega_b: expected samples of shape"):
        al.coarse_alignment(f, w[None], site.lat)
    with pytest.raises(ValueError, match="omega_b: expected"):
        al.coarse_alignment(f, np.zeros(2), site.lat)
    with pytest.raises(ValueError, match="f_b: expected"):
        al.coarse_alignment(np.zeros((0, 3)), w, site.lat)
    with pytest.raises(ValueError, match="f_b: the mean specific force is zero"):
        al.coarse_alignment(np.zeros((10, 3)), w, site.lat)
    with pytest.raises(ValueError, match="f_b: contains values that are not finite"):
        al.coarse_alignment(np.full(3, np.nan), w, site.lat)
    with pytest.raises(ValueError, match="omega_b: has no component perpendicular"):
        al.coarse_alignment(f, np.zeros(3), site.lat)
    with pytest.raises(ValueError, match="omega_b: has no component perpendicular"):
        al.coarse_alignment(f, f.mean(0), site.lat)
    with pytest.raises(ValueError, match="lat: "):
        al.coarse_alignment(f, w, np.pi / 2)
    with pytest.raises(ValueError, match="lat: "):
        al.coarse_alignment(f, w, 51.2)  # degrees by mistake
    with pytest.raises(ValueError, match="f_b: the mean specific force is zero"):
        al.leveling([0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="f_b: expected"):
        al.leveling([[1.0, 2.0]])
    with pytest.raises(ValueError, match="B_b: expected"):
        al.magnetic_alignment(f, np.ones((4, 4)), 0.1)
    with pytest.raises(ValueError, match="B_b: has no component perpendicular"):
        al.magnetic_alignment(f, 5e4 * f / 9.8, 0.1)
    with pytest.raises(ValueError, match="f_b: the mean specific force is zero"):
        al.magnetic_alignment(np.zeros(3), np.ones(3), 0.1)
    with pytest.raises(ValueError, match="declination: "):
        al.magnetic_alignment(f, np.ones(3), np.nan)
    with pytest.raises(ValueError, match="f2: the mean specific force is zero"):
        al.two_position_alignment(f, w, np.zeros(3), w, site.lat)
    with pytest.raises(ValueError, match="w1: expected"):
        al.two_position_alignment(f, w[:, 0], f, w, site.lat)
    with pytest.raises(ValueError, match="turn: "):
        al.two_position_alignment(f, w, f, w, site.lat, turn=0.0)
    with pytest.raises(ValueError, match="averaging_time: "):
        al.gyrocompass_heading_error(0.0, 1e-4, 0.0, site.lat)
    with pytest.raises(ValueError, match="arw: "):
        al.gyrocompass_heading_error(0.0, -1e-4, 10.0, site.lat)
    with pytest.raises(ValueError, match="lat: "):
        al.gyrocompass_heading_error(0.0, 1e-4, 10.0, -np.pi / 2)


# --------------------------------------------------------------------------
# fine alignment
# --------------------------------------------------------------------------

def _tilted(C, e, n):
    """``C`` turned by small angles ``e``, ``n`` (rad) about East and North."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_rotvec([e, n, 0.0]).as_matrix() @ C


@pytest.mark.parametrize("inc", [0.0, 50.0 * DEG])
def test_fine_alignment_levels_an_error_free_unit(site, inc):
    ref = resting_reference(site, inc, 30.0 * DEG, 40.0 * DEG, 300.0, 100.0)
    ideal = imu.ideal_imu(ref)
    C0 = _tilted(ref.C_bn(0), 0.5 * DEG, -0.3 * DEG)
    res = al.fine_alignment(ideal.dtheta, ideal.dv, ideal.dt, C0, ref.lat[0], ref.lon[0], ref.h[0])
    err = al.attitude_error(res.C_bn[-1], ref.C_bn(-1))
    assert np.hypot(err[0], err[1]) < 0.005 * DEG  # from 0.58 deg
    # the filter's tilt sigma falls, but not below the accelerometer bias over g: it cannot tell
    # a tilt from a bias, even when (as here) there is none
    from mwd import filters

    floor = filters.FilterConfig().p0[12] / earth.normal_gravity(ref.lat[0], ref.h[0])
    assert np.all(res.sigma_att[-1, :2] < 0.6 * res.sigma_att[0, :2])
    assert np.all(res.sigma_att[-1, :2] > floor)
    assert res.t[-1] == pytest.approx(300.0)


def test_fine_alignment_tilt_settles_at_the_accelerometer_bias_over_g(site):
    ref = resting_reference(site, 50.0 * DEG, 30.0 * DEG, 40.0 * DEG, 300.0, 100.0)
    ideal = imu.ideal_imu(ref)
    b = np.array([1e-3, 0.0, -0.5e-3]) * 9.80665  # 1 and 0.5 mg on the transverse axes
    dv = ideal.dv + b * ideal.dt
    C_true = ref.C_bn(-1)
    res = al.fine_alignment(ideal.dtheta, dv, ideal.dt, C_true, ref.lat[0], ref.lon[0], ref.h[0])
    err = al.attitude_error(res.C_bn[-1], C_true)
    b_n = C_true @ b
    g = earth.normal_gravity(ref.lat[0], ref.h[0])
    # the measured specific force is levelled: the tilt error cancels the horizontal bias ...
    f_meas = dv[-100:].mean(axis=0) / ideal.dt - res.accel_bias[-1]
    assert np.abs((res.C_bn[-1] @ f_meas)[:2]).max() < 2e-4 * np.abs(b_n[:2]).max() / 1e-3
    # ... so the tilt itself is the bias over g (the filter cannot tell them apart)
    np.testing.assert_allclose(np.hypot(err[0], err[1]), np.hypot(b_n[0], b_n[1]) / g, rtol=0.2)


def test_fine_alignment_rejects_bad_input(site):
    ref = resting_reference(site, 0.0, 0.0, 0.0, 2.0, 100.0)
    ideal = imu.ideal_imu(ref)
    C = ref.C_bn(0)
    with pytest.raises(ValueError, match="update_rate: 3"):
        al.fine_alignment(ideal.dtheta, ideal.dv, ideal.dt, C, site.lat, site.lon, site.h, update_rate=3.0)
    with pytest.raises(ValueError, match="sigma_attitude"):
        al.fine_alignment(ideal.dtheta, ideal.dv, ideal.dt, C, site.lat, site.lon, site.h, sigma_attitude=(1, 2))
    with pytest.raises(ValueError, match="dtheta, dv"):
        al.fine_alignment(ideal.dtheta[:, :2], ideal.dv, ideal.dt, C, site.lat, site.lon, site.h)
