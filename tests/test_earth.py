"""Tests of mwd.earth against NIMA TR8350.2 (WGS 84, 3rd ed., 2000) values.

TR8350.2 table 3.4: normal gravity 9.7803253359 m/s^2 at the equator and
9.8321849378 m/s^2 at the poles; table 3.3: polar radius of curvature
c = 6399593.6258 m; the normal-gravity vertical gradient near the surface
is -0.3086 mGal/m (the "free-air" gradient, TR8350.2 sec. 4 and every
geodesy text) at mid latitudes.
"""

import numpy as np
import pytest

from mwd import earth
from mwd.units import DEG


def test_normal_gravity_tr8350():
    assert earth.normal_gravity(0.0) == pytest.approx(9.7803253359, abs=1e-10)
    assert earth.normal_gravity(np.pi / 2) == pytest.approx(9.8321849378, abs=1e-10)
    # the derived constants the formula uses, as TR8350.2 tables 3.3 and 3.4 print them
    assert earth.K_SOMIGLIANA == pytest.approx(earth.B * earth.GAMMA_P / (earth.A * earth.GAMMA_E) - 1, abs=1e-11)
    assert earth.E2 == pytest.approx(0.00669437999014, abs=5e-15)  # half the last printed digit
    assert earth.M_RATIO == pytest.approx(0.00344978650684, abs=5e-15)
    assert earth.B == pytest.approx(6356752.3142, abs=1e-4)


def test_gravity_height_term_is_free_air_gradient():
    grad = (earth.normal_gravity(45 * DEG, 100.0) - earth.normal_gravity(45 * DEG, 0.0)) / 100.0
    assert grad == pytest.approx(-3.086e-6, rel=2e-3)
    g_n = earth.gravity_n(51 * DEG, 1000.0)
    assert g_n[0] == 0 and g_n[1] == 0 and g_n[2] == -earth.normal_gravity(51 * DEG, 1000.0)


def test_radii_of_curvature():
    R_M, R_N = earth.radii_of_curvature(0.0)
    assert R_N == pytest.approx(earth.A, abs=1e-6)
    assert R_M == pytest.approx(earth.A * (1 - earth.E2), abs=1e-6)
    R_M, R_N = earth.radii_of_curvature(np.pi / 2)
    assert R_M == pytest.approx(6399593.6258, abs=1e-3)
    assert R_N == pytest.approx(6399593.6258, abs=1e-3)


def test_earth_rate_and_transport_rate():
    w = earth.earth_rate_n(51.2123 * DEG)
    assert np.linalg.norm(w) == pytest.approx(earth.OMEGA_IE, rel=1e-15)
    # omega_ie cos(51.2123 deg) with TR8350.2's omega_ie: about 9.43 deg/h
    assert w[1] / DEG * 3600 == pytest.approx(9.43, abs=0.01)
    assert w[0] == 0
    v = np.array([3.0, 4.0, 0.5])
    rho = earth.transport_rate_n(30 * DEG, 100.0, v)
    R_M, R_N = earth.radii_of_curvature(30 * DEG)
    np.testing.assert_allclose(rho, [-4 / (R_M + 100), 3 / (R_N + 100), 3 * np.tan(30 * DEG) / (R_N + 100)])


def test_enu_nev_swap_is_an_involution():
    x = np.random.default_rng(0).normal(size=(5, 3))
    np.testing.assert_array_equal(earth.enu_from_nev(earth.nev_from_enu(x)), x)
    np.testing.assert_array_equal(earth.nev_from_enu(x), x @ earth.T_NEV_ENU.T)
    assert list(earth.nev_from_enu([1.0, 2.0, 3.0])) == [2.0, 1.0, -3.0]


def test_ecef_known_points_and_round_trip():
    np.testing.assert_allclose(earth.ecef_from_geodetic(0.0, 0.0, 0.0), [earth.A, 0, 0], atol=1e-9)
    np.testing.assert_allclose(earth.ecef_from_geodetic(np.pi / 2, 0.0, 0.0), [0, 0, earth.B], atol=1e-9)
    rng = np.random.default_rng(1)
    lat = rng.uniform(-89.9, 89.9, 200) * DEG
    lon = rng.uniform(-180, 180, 200) * DEG
    h = rng.uniform(-5000, 10000, 200)
    lat2, lon2, h2 = earth.geodetic_from_ecef(earth.ecef_from_geodetic(lat, lon, h))
    np.testing.assert_allclose(lat2, lat, atol=1e-12)
    np.testing.assert_allclose(lon2, lon, atol=1e-12)
    np.testing.assert_allclose(h2, h, atol=1e-6)


def test_local_coordinates_about_the_thesis_surface_location():
    o = earth.SurfaceLocation.from_degrees(51.2123, -114.0248, 1119.0)
    nev = np.array([[0.0, 0.0, 0.0], [150.0, -300.0, 600.0], [-1200.0, 800.0, 2500.0]])
    lat, lon, h = earth.geodetic_from_local(nev, o)
    np.testing.assert_allclose(earth.local_from_geodetic(lat, lon, h, o), nev, atol=1e-6)
    # small offsets: north = dlat (R_M + h), east = dlon (R_N + h) cos(lat)
    # (to 1e-4: the tangent plane and the curved surface part by about d^2/R)
    R_M, R_N = earth.radii_of_curvature(lat[1])
    assert (lat[1] - o.lat) * (R_M + h[1]) == pytest.approx(150.0, rel=1e-4)
    assert (lon[1] - o.lon) * (R_N + h[1]) * np.cos(lat[1]) == pytest.approx(-300.0, rel=1e-4)
    # straight down is down the ellipsoid normal: height drops by the TVD
    lat, lon, h = earth.geodetic_from_local([0.0, 0.0, 600.0], o)
    assert h == pytest.approx(1119.0 - 600.0, abs=1e-6)


def test_surface_location_rejects_bad_input():
    with pytest.raises(ValueError, match="lat_deg: 91"):
        earth.SurfaceLocation.from_degrees(91, 0)
    with pytest.raises(ValueError, match="lon_deg: nan"):
        earth.SurfaceLocation.from_degrees(0, float("nan"))


def test_longitudes_east_of_180_are_accepted():
    assert earth.normalize_longitude_deg(190.0) == -170.0
    assert earth.normalize_longitude_deg(360.0) == 0.0 and earth.normalize_longitude_deg(180.0) == 180.0
    np.testing.assert_array_equal(earth.normalize_longitude_deg(np.array([-180.0, 0.0, 245.9752])),
                                  [-180.0, 0.0, 245.9752 - 360.0])
    a = earth.SurfaceLocation.from_degrees(51.2123, 245.9752, 1119.0)
    assert a.lon == pytest.approx(earth.SurfaceLocation.from_degrees(51.2123, -114.0248, 1119.0).lon, abs=1e-15)
    for bad in (-181.0, 360.5, float("inf")):
        with pytest.raises(ValueError, match="lon_deg: .* is outside \\[-180, 360\\] degrees"):
            earth.SurfaceLocation.from_degrees(0.0, bad)
