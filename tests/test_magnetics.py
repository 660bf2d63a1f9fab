"""Tests of mwd.magnetics.

Reference field values: the IGRF-14 check values that SatelliteToolbox
(JuliaSpace/SatelliteToolboxGeomagneticField.jl, test/IGRF14_test_geodetic.txt)
generated with IAGA's own igrf14syn program: decimal year, geodetic altitude
(km), colatitude (deg), east longitude (deg), X north, Y east, Z down (nT).
The survey equations are checked by their inverse and against the textbook
first-order azimuth error of an axial field (Williamson 2000).
"""

import datetime as dt

import numpy as np
import pytest

from mwd import magnetics as mag
from mwd.earth import SurfaceLocation
from mwd.units import DEG

IGRF14_CHECK = [
    # year, alt_km, colat_deg, lon_deg, X, Y, Z
    (2017.2, 1029.13, 66.26, 261.15, 16402.51962, 1108.31298, 21223.24303),
    (2019.6, 861.84, 41.70, 23.47, 14724.38753, 1061.14256, 30350.70774),
    (2022.1, 829.10, 46.47, 114.85, 17590.40262, -1731.07191, 33147.28408),
    (2012.2, 77.18, 4.81, 190.69, 750.03774, 394.68103, 55395.16588),
    (1990.6, 34.18, 34.51, 24.06, 16779.17251, 1244.60056, 46474.73203),
    (2011.9, 45.78, 24.68, 231.47, 8603.16958, 3793.56733, 56280.34670),
]


def _date(year):
    y = int(year)
    days = (dt.date(y + 1, 1, 1) - dt.date(y, 1, 1)).days
    return dt.date(y, 1, 1) + dt.timedelta(days=round((year - y) * days))


@pytest.mark.parametrize("row", IGRF14_CHECK)
def test_igrf14_check_values(row):
    year, alt, colat, lon, X, Y, Z = row
    f = mag.igrf_field((90 - colat) * DEG, lon * DEG, alt * 1000.0, _date(year))
    # the date is rounded to the day: half a day of secular variation
    # (< 200 nT/yr) is under 0.3 nT
    np.testing.assert_allclose(f.b_nev, [X, Y, Z], atol=0.5)
    assert f.total == pytest.approx(np.sqrt(X * X + Y * Y + Z * Z), abs=0.5)
    assert f.declination == pytest.approx(np.arctan2(Y, X), abs=1e-4)


def test_dates_outside_the_model_are_rejected():
    loc = SurfaceLocation.from_degrees(51.2123, -114.0248, 1119)
    with pytest.raises(ValueError, match="date: 2031-01-01 is outside the IGRF-14"):
        mag.field_at(loc, "2031-01-01")
    with pytest.raises(ValueError, match="date: '2018-13-01' is not a date"):
        mag.field_at(loc, "2018-13-01")
    with pytest.raises(ValueError, match="1899-12-31"):
        mag.field_at(loc, dt.date(1899, 12, 31))


def test_thesis_location_field_is_plausible():
    # Calgary area, 2018: declination about 14-15 deg E, dip about 73 deg,
    # total field about 56,000 nT (any published map of the period)
    f = mag.field_at(SurfaceLocation.from_degrees(51.2123, -114.0248, 1119), "2018-01-01")
    assert 13.5 < f.declination / DEG < 15.5
    assert 72.5 < f.dip / DEG < 74.5
    assert 55000 < f.total < 57500


def test_readings_and_survey_are_inverse():
    rng = np.random.default_rng(4)
    n = 400
    inc = rng.uniform(0.5, 179.5, n) * DEG
    azi = rng.uniform(0, 360, n) * DEG
    tf = rng.uniform(0, 360, n) * DEG
    field = mag.MagneticField(0.0, 73 * DEG, 56000.0)
    f_b, B_b = mag.sensor_readings(inc, azi, tf, field, g=9.81)
    i2, a2, t2 = mag.survey_from_readings(f_b, B_b)
    np.testing.assert_allclose(i2, inc, atol=1e-12)
    np.testing.assert_allclose(np.angle(np.exp(1j * (a2 - azi))), 0, atol=1e-10)
    np.testing.assert_allclose(np.angle(np.exp(1j * (t2 - tf))), 0, atol=1e-10)
    g, b, dip = mag.survey_quality(f_b, B_b)
    np.testing.assert_allclose(g, 9.81)
    np.testing.assert_allclose(b, 56000.0)
    np.testing.assert_allclose(dip, 73 * DEG, atol=1e-12)


def test_signs_of_readings_in_a_vertical_hole_and_the_vertical_rule():
    field = mag.MagneticField(0.0, 70 * DEG, 50000.0)
    f_b, B_b = mag.sensor_readings(0.0, 0.0, 40 * DEG, field, g=9.8)
    np.testing.assert_allclose(f_b, [0, -9.8, 0], atol=1e-12)  # +g up, y points down hole
    assert B_b[1] == pytest.approx(50000 * np.sin(70 * DEG))  # the down component lies along y
    inc, azi, tf = mag.survey_from_readings(f_b, B_b)
    assert inc == 0 and azi == 0
    assert tf / DEG == pytest.approx(40.0, abs=1e-9)  # magnetic toolface = bearing of z


def test_declination_turns_magnetic_into_true():
    field = mag.MagneticField(14.5 * DEG, 73 * DEG, 56000.0)
    f_b, B_b = mag.sensor_readings(40 * DEG, 200 * DEG, 10 * DEG, field)
    _, a_mag, _ = mag.survey_from_readings(f_b, B_b)
    assert a_mag / DEG == pytest.approx(185.5, abs=1e-9)
    assert mag.true_azimuth(a_mag, field.declination) / DEG == pytest.approx(200.0, abs=1e-9)


def test_axial_interference_first_order():
    field = mag.MagneticField(0.0, 73 * DEG, 56000.0)
    inc, azi = np.meshgrid(np.linspace(0, 90, 10) * DEG, np.linspace(0, 350, 36) * DEG)
    err = mag.azimuth_error_from_axial_interference(inc, azi, field, 1.0)
    approx = -1.0 * np.sin(inc) * np.sin(azi) / field.horizontal
    np.testing.assert_allclose(err, approx, atol=1e-3 * np.abs(approx).max())
    # 300 nT on an eastward hole at 60 deg inclination: about 0.9 deg, read
    # toward north (the axial field adds an east component to the apparent
    # horizontal field, turning apparent north toward the hole)
    e = mag.azimuth_error_from_axial_interference(60 * DEG, 90 * DEG, field, 300.0)
    assert -e / DEG == pytest.approx(np.degrees(300 * np.sin(60 * DEG) / field.horizontal), rel=0.05)
    assert 0.85 < -e / DEG < 1.0


def test_igrf_nev_is_igrf_field_point_by_point():
    lat = np.deg2rad([51.2123, 51.21, -33.9, 0.0])
    lon = np.deg2rad([-114.0248, -114.03, 18.4, 179.0])
    h = np.array([1119.0, 600.0, 10.0, -50.0])
    batch = mag.igrf_nev(lat, lon, h, "2018-01-01")
    for i in range(lat.size):
        np.testing.assert_allclose(batch[i], mag.igrf_field(lat[i], lon[i], h[i], "2018-01-01").b_nev,
                                   rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match="lat: 95"):
        mag.igrf_nev(np.deg2rad([10.0, 95.0]), lon[:2], h[:2], "2018-01-01")


@pytest.mark.parametrize("row", [r for r in IGRF14_CHECK if r[3] > 180])
def test_check_values_east_of_180_through_a_surface_location(row):
    # the IGRF-14 check table gives longitudes from 0 to 360 deg
    year, alt, colat, lon, X, Y, Z = row
    loc = SurfaceLocation.from_degrees(90 - colat, lon, alt * 1000.0)
    assert loc.lon < 0
    np.testing.assert_allclose(mag.field_at(loc, _date(year)).b_nev, [X, Y, Z], atol=0.5)


def test_field_at_the_poles_is_the_limit_along_the_meridian():
    import warnings

    for lat in (90.0, -90.0):
        for lon in (0.0, 30.0):
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                pole = mag.igrf_field(lat * DEG, lon * DEG, 0.0, "2020-01-01")
            near = mag.igrf_field((lat - np.sign(lat) * 1e-7) * DEG, lon * DEG, 0.0, "2020-01-01")
            np.testing.assert_allclose(pole.b_nev, near.b_nev, atol=1e-3)  # 1e-7 deg is 1 cm
            b = mag.igrf_nev(np.array([lat, 45.0]) * DEG, np.array([lon, lon]) * DEG, [0.0, 0.0], "2020-01-01")
            np.testing.assert_allclose(b[0], pole.b_nev, atol=1e-9)
