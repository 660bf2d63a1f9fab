"""Tests of mwd.aiding: the external measurements have the accuracy of Table 5-3 and the
outages of Tables 5-5/5-6 remove the depth-based updates.

Outside references: thesis Table 5-3 (MD 0.2 m, ZUPT 0.01 m/s, heading 1 deg);
the MCM position accuracy of thesis section 5.2.5 (eq. 3.3 applied to the MD
error); the velocity RMS of band-limited noise, v = a/(2 pi) sqrt((1/f1 - 1/f2)/(f2 - f1)).
"""

import numpy as np
import pytest

from mwd import aiding, imu, magnetics, sensors, updates
from mwd.aiding import AidingConfig
from mwd.kinematics import DRILLING


@pytest.fixture(scope="module")
def case1_measurements(case1_reference, case1_imu, s_well, site):
    B = imu.ideal_magnetometer(case1_reference, "2018-01-01")
    decl = magnetics.field_at(site, "2018-01-01").declination
    cfg = AidingConfig(outages=((2000.0, 2060.0), (6000.0, 6060.0)))
    return aiding.make_measurements(case1_reference, case1_imu.f_b, B, s_well, cfg, decl, np.random.default_rng(5))


def test_md_error_has_the_table_5_3_size(case1_reference):
    cfg = AidingConfig()
    errs = [aiding.md_errors(2000, 10.0, cfg, np.random.default_rng(s))[-1] for s in range(300)]
    assert np.std(errs) == pytest.approx(np.hypot(0.2, 0.005), rel=0.15)  # 300 draws: ~4 % standard error


def test_md_speed_is_accurate(case1_measurements, case1_reference):
    m = case1_measurements
    drilling = (m.mode == DRILLING) & (case1_reference.md_rate[m.k] > 0.099)
    true = case1_reference.md_rate[m.k][drilling]
    assert np.abs(m.speed[drilling] - true).max() < 0.05  # 7 sigma of the sqrt(2) x 5 mm reading noise
    # sqrt(2) x 5 mm of reading noise over 1 s, plus the mean-versus-end-of-interval speed in the ramps
    assert np.std(m.speed[drilling] - true) == pytest.approx(np.sqrt(2) * 0.005, rel=0.25)


def test_station_headings_and_coordinates(case1_measurements, case1_reference):
    m = case1_measurements
    ok = m.heading_epoch >= 0
    k = m.k[m.heading_epoch[ok]]
    from mwd import attitude

    inc, azi, tf = attitude.inc_azi_tf_from_C_bn(case1_reference.C_bn(k))
    truth = np.where(m.heading_is_bearing[ok], np.mod(azi + tf, 2 * np.pi), azi)
    err = np.angle(np.exp(1j * (m.heading[ok] - truth)))
    # error-free magnetometer: the survey equations recover the heading, up to the change of
    # declination between the surface (where it is taken) and the station, 1e-5 rad per 100 m here
    assert np.abs(err).max() < 1e-4
    assert m.heading_is_bearing[0]  # the first stations are vertical: bearing of body z
    # station coordinates: within a few sigma of the true station positions (sigma from section 5.2.5)
    true_pos = case1_reference.pos_w[np.searchsorted(case1_reference.t, case1_reference.stations.t_start_s)]
    z = (m.station_pos - true_pos) / m.station_sigma
    assert np.abs(z).max() < 5


def test_epoch_headings_cover_the_settled_stops(case1_measurements, case1_reference):
    from mwd import attitude, filters

    m = case1_measurements
    ok = np.isfinite(m.epoch_heading)
    # only stationary epochs, and none in the first heading_delay seconds of a stop
    assert ok.sum() > 0 and not np.any(m.mode[ok] == DRILLING)
    t_stop = case1_reference.stations.t_start_s.to_numpy()[m.station_id[ok]]
    assert np.all(m.t[ok] - 1.0 >= t_stop + m.config.heading_delay)
    first_of_stop = np.nonzero(ok & ~np.r_[False, ok[:-1]])[0]
    assert len(first_of_stop) == len(case1_reference.stations)  # every stop has its headings
    # error-free magnetometer: each epoch's heading is the true one at mid-epoch (declination change as above)
    k_mid = m.k[ok] - 50
    inc, azi, tf = attitude.inc_azi_tf_from_C_bn(case1_reference.C_bn(k_mid))
    truth = np.where(m.epoch_heading_is_bearing[ok], np.mod(azi + tf, 2 * np.pi), azi)
    assert np.abs(np.angle(np.exp(1j * (m.epoch_heading[ok] - truth)))).max() < 1e-4
    # the filter takes one heading per settled stationary epoch in "epoch" mode, one per station otherwise
    x = filters.NavStates(case1_reference.q_bn[:1], case1_reference.v_n[:1],
                          np.array([[case1_reference.lat[0], case1_reference.lon[0], case1_reference.h[0]]]),
                          np.zeros((1, 3)), np.zeros((1, 3)))
    j = int(np.nonzero(ok)[0][3])
    names = {u.name for u in updates.epoch_updates(m, j, x, case1_reference.origin, m.config)}
    assert "heading" in names
    from dataclasses import replace
    station_cfg = replace(m.config, heading_mode="station")
    n_station = sum("heading" in {u.name for u in updates.epoch_updates(m, i, x, case1_reference.origin, station_cfg)}
                    for i in np.nonzero(m.mode != DRILLING)[0])
    assert n_station == np.sum(m.heading_epoch >= 0)
    with pytest.raises(ValueError, match="heading_mode"):
        AidingConfig(heading_mode="always")


def test_outages_remove_depth_updates(case1_measurements, case1_reference):
    from mwd import filters

    m = case1_measurements
    x = filters.NavStates(case1_reference.q_bn[:1], case1_reference.v_n[:1],
                          np.array([[case1_reference.lat[0], case1_reference.lon[0], case1_reference.h[0]]]),
                          np.zeros((1, 3)), np.zeros((1, 3)))
    names = lambda j: {u.name for u in updates.epoch_updates(m, j, x, case1_reference.origin, m.config)}  # noqa: E731
    j_in = int(np.nonzero(m.outage & (m.mode == DRILLING))[0][0])
    j_out = int(np.nonzero(~m.outage & (m.mode == DRILLING))[0][0])
    assert names(j_in) == set()
    assert names(j_out) == {"velocity", "cupt"}
    j_st = int(np.nonzero(m.mode != DRILLING)[0][5])
    assert "zupt" in names(j_st)


def test_vibration_velocity_rms_matches_simulation(case1_reference, case1_imu):
    out = sensors.corrupt(case1_imu, case1_reference, sensors.SensorModel(), sensors.Environment(), seed=3,
                          terms=("vibration",))
    df = out.imu.f_b - case1_imu.f_b
    drilling = out.vibration[1:] == 2.0
    v = np.cumsum(df, axis=0) * case1_imu.dt
    seg = v[drilling][:200000, 0]
    seg = seg - np.convolve(seg, np.ones(201) / 201, mode="same")  # remove the slow wander of the integral
    assert np.std(seg[500:-500]) == pytest.approx(aiding.vibration_velocity_rms(2.0, (2.0, 20.0)), rel=0.2)


@pytest.mark.parametrize("kw, message", [
    ({"md_sigma": -1}, "md_sigma"), ({"velocity_form": "sideways"}, "velocity_form"),
    ({"outages": ((10, 5),)}, r"outages\[0\]"), ({"update_rate": 0}, "update_rate")])
def test_config_validation(kw, message):
    with pytest.raises(ValueError, match=message):
        AidingConfig(**kw)
