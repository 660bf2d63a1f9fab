"""Tests of mwd.strapdown: the zero test and the physics of free-inertial errors.

The zero test: error-free IMU data of the
reconstructed Table 5-4 well at 0.1 m/s pushed through the mechanization give
back the reference. Outside references for the error physics: the vertical
channel's instability, dh'' = (2 g / R) dh, so dh(t) = dh0 cosh(t / tau) with
tau = sqrt(R / 2g) ~ 570 s, and the Schuler period 2 pi sqrt(R / g) = 84.4
min (Groves 2013, sections 5.7.1 and 14.2.2; Titterton and Weston).
"""

import numpy as np
import pytest

from mwd import attitude, earth, imu, strapdown
from mwd.units import DEG


errors = strapdown.solution_errors


@pytest.mark.parametrize("start_s", [0.0, 1500.0, 7000.0, 16000.0])
def test_zero_test_600_s_windows(case1_reference, case1_imu, start_s):
    ref, im = case1_reference, case1_imu
    start = int(start_s * ref.rate_hz)
    sol = strapdown.free_inertial_from_reference(ref, im, start, start + 60000, out_every=10)
    d, att = errors(ref, sol, start, 10)
    assert np.linalg.norm(d, axis=1).max() < 0.01  # 1 cm
    assert att.max() / DEG < 1e-4


def test_zero_test_whole_run_with_height_held(case1_reference, case1_imu):
    ref, im = case1_reference, case1_imu
    sol = strapdown.free_inertial_from_reference(ref, im, hold_height=True, out_every=100)
    d, att = errors(ref, sol, 0, 100)
    assert np.hypot(d[:, 0], d[:, 1]).max() < 0.05  # 5 cm over the ~4.7 h run
    assert att.max() / DEG < 1e-4


from conftest import stationary_reference  # noqa: E402


def test_vertical_channel_is_unstable_with_the_textbook_time_constant(site):
    ref = stationary_reference(site, 3000.0, rate=50.0)
    im = imu.ideal_imu(ref)
    sol = strapdown.mechanize(ref.q_bn[0], ref.v_n[0], ref.lat[0], ref.lon[0], ref.h[0] + 0.01, im, out_every=50)
    dh = sol.h - ref.h[::50][: sol.h.size]
    R = np.sqrt(np.prod(earth.radii_of_curvature(site.lat)))
    tau = np.sqrt(R / (2 * earth.normal_gravity(site.lat, site.h)))
    assert tau == pytest.approx(570, rel=0.02)
    np.testing.assert_allclose(dh[-1], 0.01 * np.cosh(sol.t[-1] / tau), rtol=0.05)


def test_schuler_oscillation_period(site):
    ref = stationary_reference(site, 5100.0, rate=20.0)
    im = imu.ideal_imu(ref)
    dv = 0.01  # m/s north
    sol = strapdown.mechanize(ref.q_bn[0], ref.v_n[0] + [0, dv, 0], ref.lat[0], ref.lon[0], ref.h[0], im,
                              h_ref=ref.h, out_every=20)
    d = earth.local_from_geodetic(sol.lat, sol.lon, sol.h, site) - ref.pos_w[::20][: sol.t.size]
    R = np.sqrt(np.prod(earth.radii_of_curvature(site.lat)))  # Gaussian mean radius
    T = 2 * np.pi * np.sqrt(R / earth.normal_gravity(site.lat, site.h))
    assert T / 60 == pytest.approx(84.4, abs=0.3)
    ws = 2 * np.pi / T
    # the Foucault rotation (Earth rate x sin(lat), a 31 h period) turns the
    # oscillation's plane; its amplitude follows the Schuler law
    mag = np.hypot(d[:, 0], d[:, 1])
    assert mag.max() == pytest.approx(dv / ws, rel=0.02)  # about 8 m per 0.01 m/s
    half = sol.t[np.argmin(np.where(sol.t > 1800, mag, np.inf))]
    assert half == pytest.approx(T / 2, rel=0.01)


def test_batch_propagation_equals_single_runs(case1_reference, case1_imu):
    ref, im = case1_reference, case1_imu
    rng = np.random.default_rng(0)
    start, K, m = 200000, 2000, 31
    q = np.tile(ref.q_bn[start], (m, 1))
    q[1:] = attitude.quat_normalize(q[1:] + rng.normal(0, 1e-3, (m - 1, 4)))
    v = np.tile(ref.v_n[start], (m, 1)) + rng.normal(0, 0.01, (m, 3))
    pos = np.tile([ref.lat[start], ref.lon[start], ref.h[start]], (m, 1))
    bg = rng.normal(0, 1e-5, (m, 3))
    ba = rng.normal(0, 1e-3, (m, 3))
    pdth = np.tile(im.dtheta[start - 1], (m, 1))
    pdv = np.tile(im.dv[start - 1], (m, 1))
    q0, v0, p0 = q.copy(), v.copy(), pos.copy()
    strapdown.propagate_batch(q, v, pos, pdth, pdv, im.dtheta[start:start + K], im.dv[start:start + K], im.dt, bg, ba)
    for i in (0, 7, 30):
        one = imu.IMUData(im.t[start:start + K], im.dtheta[start:start + K] - bg[i] * im.dt,
                          im.dv[start:start + K] - ba[i] * im.dt, im.dt)
        sol = strapdown.mechanize(q0[i], v0[i], *p0[i], one, prev_dtheta=im.dtheta[start - 1],
                                  prev_dv=im.dv[start - 1])
        np.testing.assert_allclose(q[i], sol.q_bn[-1], atol=1e-14)
        np.testing.assert_allclose(v[i], sol.v_n[-1], atol=1e-12)
        np.testing.assert_allclose(pos[i], [sol.lat[-1], sol.lon[-1], sol.h[-1]], atol=1e-12)


def test_bad_arguments(case1_reference, case1_imu):
    with pytest.raises(ValueError, match="start, stop"):
        strapdown.free_inertial_from_reference(case1_reference, case1_imu, 10, 5)
    with pytest.raises(ValueError, match="h_ref"):
        strapdown.mechanize([1, 0, 0, 0], [0, 0, 0], 0.9, 0.1, 0.0, case1_imu, h_ref=np.zeros(3))
