"""Tests of mwd.planning against closed forms and an independent library.

Sources:
* welleng 0.30 ``welleng.connector.Connector``: its ``curve_hold`` solution
  (``min_dist_to_target``) connects a start position and direction to a
  target with one arc of the design DLS and a hold, which from a vertical
  start is exactly the Type 1 build-hold; its ``curve_hold_curve``
  solution (Sawaryn 2021, SPE-204111-PA, closed form) with a target
  direction is the Type 2 build-hold-drop. ``welleng.utils.get_arc``
  builds a constant-toolface arc (toolface from the high side), an
  independent check of the segment arcs.
* closed forms: a constant-rate arc is a circle of radius
  R = course / (rate in rad) (thesis eqs. 3.14-3.15); the end of a build of
  angle theta from vertical lies R sin(theta) deeper and R (1 - cos theta)
  further out (Bourgoyne et al. 1991, sec. 8.1.1).
* thesis Table 5-4 (the S-well of chapter 5), read as 2.8 deg/10 m, see
  data/thesis_table_5_4.yaml; its bearing from ``mwd.earth.local_from_geodetic``.

Tolerances: positions 1e-6 m (minimum curvature is exact on the circles, so
only rounding remains, ~1e-12 m); welleng agreement 1e-6 (both are closed
forms in double precision); angles 1e-9 rad.
"""

import math
import warnings

import numpy as np
import pytest
import yaml

from mwd import earth, planning
from mwd.attitude import borehole_frame_nev
from mwd.paths import data_path
from mwd.plan_file import load_plan, plan_from_dict
from mwd.planning import Arc, Hold, PlannedWell
from mwd.survey import direction_nev
from mwd.units import DEG, DLS_COURSE_LENGTH, FT

DATA_FILES = ("thesis_table_5_4.yaml", "example_build_hold.yaml", "example_deep_build.yaml", "example_segments.yaml")

TARGET_PLANS = {
    "build-hold m": dict(type="build-hold", units="m", kop_tvd=500, build_rate=3, target_tvd=2000,
                         target_north=600, target_east=450),
    "build-hold ft, west": dict(type="build-hold", units="ft", kop_md=1500, build_rate=2.5, target_tvd=8000,
                                target_north=-1200, target_east=-2500),
    "build-hold reach below R": dict(type="build-hold", units="m", kop_tvd=300, build_rate=2, target_tvd=1500,
                                     target_north=0, target_east=400),
    "build-hold-drop to target": dict(type="build-hold-drop", units="m", kop_tvd=300, build_rate=3, drop_rate=2,
                                      final_inclination=10, target_tvd=2000, target_north=900 * math.cos(0.6),
                                      target_east=900 * math.sin(0.6)),
    "build-hold-drop vertical": dict(type="build-hold-drop", units="ft", kop_tvd=1000, build_rate=2, drop_rate=1.5,
                                     final_inclination=0, target_tvd=9000, target_north=1500, target_east=800),
    "build-hold-drop final hold": dict(type="build-hold-drop", units="m", kop_tvd=400, build_rate=2.5,
                                       drop_rate=2.5, final_inclination=15, drop_end_tvd=1800, target_tvd=2200,
                                       target_north=-300, target_east=900),
    "deep-build one arc": dict(type="deep-build", units="m", kop_tvd=1800, target_tvd=2400, target_north=200,
                               target_east=-100),
    "deep-build with rate": dict(type="deep-build", units="ft", kop_tvd=6000, build_rate=4, target_tvd=8000,
                                 target_north=300, target_east=300),
}


def _end_and_rates(w, rates):
    """Check the end hits the target and every arc has its design DLS."""
    end = w.survey.positions()[-1]
    np.testing.assert_allclose(end, w.target, rtol=0, atol=1e-6)
    dls = w.survey.dls()
    arcs = [k for k, s in enumerate(w.sections) if s.dogleg > 0]
    assert len(arcs) == len(rates)
    for k, rate in zip(arcs, rates):
        assert dls[k + 1] == pytest.approx(rate, rel=1e-9)  # section k ends at station k + 1
        assert w.sections[k].radius == pytest.approx(DLS_COURSE_LENGTH[w.units] / (rate * DEG), rel=1e-9)


@pytest.mark.parametrize("key", list(TARGET_PLANS))
def test_designs_end_at_target_with_design_rates(key):
    d = TARGET_PLANS[key]
    w = plan_from_dict(d, source=key)
    assert isinstance(w, PlannedWell)
    np.testing.assert_allclose(w.target, (d["target_north"], d["target_east"], d["target_tvd"]), atol=0)
    if d["type"] == "deep-build" and "build_rate" not in d:
        rates = [w.design["build_dls_deg"]]
    else:
        rates = [d["build_rate"]] + ([d["drop_rate"]] if "drop_rate" in d else [])
    _end_and_rates(w, rates)
    # tie-on at the wellhead, vertical to the KOP carrying the build azimuth
    s = w.survey
    assert s.md[0] == 0 and s.tie_on == (0.0, 0.0, 0.0)
    kop = d.get("kop_tvd", d.get("kop_md"))
    assert w.points["KOP"] == pytest.approx(kop, abs=1e-12)
    _, _, p_kop, _ = w.at(kop)
    np.testing.assert_allclose(p_kop[0], (0, 0, kop), atol=1e-12)
    azi = math.atan2(d["target_east"], d["target_north"]) % (2 * math.pi)
    np.testing.assert_allclose(s.azi, azi, atol=1e-12)
    assert w.points["TD"] == s.md[-1]
    if "final_inclination" in d:
        assert s.inc[-1] == pytest.approx(d["final_inclination"] * DEG, abs=1e-12)
        assert w.design["hold_inclination"] > s.inc[-1]
    if "drop_end_tvd" in d:
        _, _, p, _ = w.at(w.points["EOD"])
        assert p[0, 2] == pytest.approx(d["drop_end_tvd"], abs=1e-6)
    assert np.all(np.isfinite(w.listing().drop(columns="Point").to_numpy()))


def test_deep_build_single_arc_closed_form():
    # circle tangent to the vertical at the KOP through the target: R = (H^2 + Dv^2) / (2 H)
    d = TARGET_PLANS["deep-build one arc"]
    w = plan_from_dict(d)
    H, Dv = math.hypot(200, -100), 600.0
    R = (H * H + Dv * Dv) / (2 * H)
    assert w.design["build_radius"] == pytest.approx(R, rel=1e-12)
    assert w.design["build_dls_deg"] == pytest.approx(30 / R / DEG, rel=1e-12)
    assert math.cos(w.survey.inc[-1]) == pytest.approx((R - H) / R, rel=1e-12)
    assert math.sin(w.survey.inc[-1]) == pytest.approx(Dv / R, rel=1e-12)
    assert set(w.points) == {"KOP", "TD"}


def _welleng_curve_hold(kop, target, rate, units):
    from welleng.connector import Connector

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return Connector(pos1=[0.0, 0.0, kop], vec1=[0.0, 0.0, 1.0], md1=kop, pos2=list(target), dls_design=rate,
                         unit="meters" if units == "m" else "feet")


@pytest.mark.parametrize("key", ["build-hold m", "build-hold ft, west", "build-hold reach below R",
                                 "deep-build with rate"])
def test_build_hold_matches_welleng_connector(key):
    d = TARGET_PLANS[key]
    w = plan_from_dict(d)
    kop = d.get("kop_tvd", d.get("kop_md"))
    c = _welleng_curve_hold(kop, w.target, d["build_rate"], d["units"])
    assert c.method == "min_dist_to_target"
    assert w.points["EOB"] == pytest.approx(c.md2, abs=1e-6)
    assert w.points["TD"] == pytest.approx(c.md_target, abs=1e-6)
    assert w.design["hold_inclination"] == pytest.approx(c.inc_target, abs=1e-9)
    assert w.design["azimuth"] == pytest.approx(c.azi_target % (2 * math.pi), abs=1e-9)
    _, _, p_eob, _ = w.at(w.points["EOB"])
    np.testing.assert_allclose(p_eob[0], c.pos2, atol=1e-6)


@pytest.mark.parametrize("key", ["build-hold-drop to target", "build-hold-drop vertical"])
def test_build_hold_drop_matches_welleng_curve_hold_curve(key):
    from welleng.connector import Connector

    d = TARGET_PLANS[key]
    w = plan_from_dict(d)
    vec2 = direction_nev(d["final_inclination"] * DEG, w.design["azimuth"])
    if d["final_inclination"] == 0:
        vec2 = np.array([0.0, 0.0, 1.0])
    c = Connector(pos1=[0.0, 0.0, d["kop_tvd"]], vec1=[0.0, 0.0, 1.0], md1=d["kop_tvd"], pos2=list(w.target),
                  vec2=list(vec2), dls_design=d["build_rate"], dls_design2=d["drop_rate"], direct_only=True,
                  unit="meters" if d["units"] == "m" else "feet")
    assert c.method == "curve_hold_curve"
    assert w.points["EOB"] == pytest.approx(c.md2, abs=1e-6)
    assert w.points["DOP"] == pytest.approx(c.md3, abs=1e-6)
    assert w.points["TD"] == pytest.approx(c.md_target, abs=1e-6)
    assert w.design["hold_inclination"] == pytest.approx(c.inc2, abs=1e-9)
    assert w.design["hold_length"] == pytest.approx(c.tangent_length, abs=1e-6)


# --------------------------------------------------------------------------
# thesis Table 5-4
# --------------------------------------------------------------------------

def _table_5_4():
    with open(data_path("thesis_table_5_4.yaml"), encoding="utf-8") as fh:
        return yaml.safe_load(fh)


def test_table_5_4_reconstruction():
    w = load_plan(data_path("thesis_table_5_4.yaml"))
    R1 = 30.0 / (8.4 * DEG)  # 2.8 deg/10 m, thesis eq. 3.14
    pt = w.point_table()
    assert list(pt.index) == ["KOP", "EOB", "DOP", "EOD", "TD"]
    assert pt.loc["TD", "MD"] == pytest.approx(803.0, abs=1.0)  # Table 5-4 read as 2.8 deg/10 m: about 803 m MD
    assert pt.loc["KOP", "TVD"] == pytest.approx(29.54, abs=1e-12)
    assert pt.loc["EOB", "TVD"] == pytest.approx(29.54 + R1 * math.sin(50 * DEG), abs=1e-9)
    assert pt.loc["EOB", "MD"] == pytest.approx(29.54 + R1 * 50 * DEG, abs=1e-9)
    assert pt.loc["EOB", "Inc"] == pytest.approx(50.0, abs=1e-12)
    assert pt.loc["DOP", "TVD"] == pytest.approx(357.74, abs=1e-9)
    assert pt.loc["EOD", "TVD"] == pytest.approx(357.74 + R1 * (math.sin(50 * DEG) - math.sin(40 * DEG)), abs=1e-9)
    assert pt.loc["TD", "Inc"] == pytest.approx(40.0, abs=1e-12)
    assert pt.loc["TD", "TVD"] == pytest.approx(607.06, abs=1e-9)
    assert w.survey.dls()[[2, 4]] == pytest.approx([8.4, 8.4], rel=1e-12)
    # the bearing kept from the printed coordinates
    o = earth.SurfaceLocation.from_degrees(51.2123, -114.0248, 1119.0)
    nev = earth.local_from_geodetic(51.0841 * DEG, -114.1339 * DEG, 511.94, o)
    bearing = math.degrees(math.atan2(nev[1], nev[0])) % 360
    assert np.hypot(nev[0], nev[1]) == pytest.approx(16178, abs=1)  # Table 5-4's TD coordinates: ~16 km away
    assert pt.loc["TD", "Azi"] == pytest.approx(bearing, abs=1e-3)  # the YAML writes it to 3 decimals
    assert w.surface == o
    # the 30 m listing with the key points
    lst = w.listing()
    assert list(lst.columns) == ["MD", "Inc", "Azi", "TVD", "North", "East", "DLS", "Point"]
    assert list(lst.loc[lst.Point != "", "Point"]) == ["KOP", "EOB", "DOP", "EOD", "TD"]
    assert np.all(np.diff(lst.MD) > 0)
    assert lst.DLS.max() == pytest.approx(8.4, rel=1e-12)


def test_table_5_4_as_printed_fails():
    d = {**_table_5_4(), "build_rate": 2.8, "drop_rate": 2.8}
    R1 = 30.0 / (2.8 * DEG)
    excess = 29.54 + R1 * math.sin(50 * DEG) - 357.74  # about 142 m
    assert excess == pytest.approx(142.06, abs=0.01)
    with pytest.raises(ValueError, match=rf"drop_start_tvd: .*{excess:.2f} m below drop_start_tvd 357.74"):
        plan_from_dict(d, source="table 5-4 as printed")


# --------------------------------------------------------------------------
# segments (thesis Fig. 3-10)
# --------------------------------------------------------------------------

def _toolface_of_course(inc0, azi0, inc1, azi1):
    t0, h, r = borehole_frame_nev(inc0, azi0)
    t1 = direction_nev(inc1, azi1)
    n = t1 - (t1 @ t0) * t0
    return math.atan2(n @ r, n @ h) % (2 * math.pi)


def test_segments_arcs_rates_toolfaces_and_welleng_arcs():
    from welleng.utils import get_arc

    w = load_plan(data_path("example_segments.yaml"))
    spec = yaml.safe_load(open(data_path("example_segments.yaml"), encoding="utf-8"))["segments"]
    s, pos, dls = w.survey, w.survey.positions(), w.survey.dls()
    assert len(s.md) == len(spec) + 1  # every segment is one course
    for k, seg in enumerate(spec):
        sec = w.sections[k]
        if "hold" in seg:
            assert sec.dogleg == 0 and sec.length == pytest.approx(seg["hold"], abs=1e-12)
            continue
        arc = seg["arc"]
        assert dls[k + 1] == pytest.approx(arc["dls"], rel=1e-9)
        if "to_inclination" in arc:
            assert s.inc[k + 1] == arc["to_inclination"] * DEG  # reached exactly
        if "length" in arc:
            assert sec.length == pytest.approx(arc["length"], rel=1e-12)
        if "toolface" in arc:
            tf = _toolface_of_course(s.inc[k], s.azi[k], s.inc[k + 1], s.azi[k + 1])
            assert tf == pytest.approx(arc["toolface"] * DEG, abs=1e-9)
            pn, vn, dmd = get_arc(sec.dogleg, sec.radius, arc["toolface"] * DEG, pos=pos[k].copy(),
                                  vec=direction_nev(s.inc[k], s.azi[k]))
            np.testing.assert_allclose(pn, pos[k + 1], atol=1e-6)
            np.testing.assert_allclose(vn, direction_nev(s.inc[k + 1], s.azi[k + 1]), atol=1e-9)
        if "azimuth" in arc:  # kick-off from vertical
            assert s.inc[k] == 0
            assert s.azi[k + 1] == pytest.approx(arc["azimuth"] * DEG, abs=1e-12)
            assert s.azi[k] == s.azi[k + 1]  # vertical stations carry the kick-off azimuth
    assert set(w.points) == {"KOP", "EOB", "DOP", "EOD", "TD"}
    assert w.points["KOP"] == 400.0


def test_constant_toolface_arc_interior_is_the_circle():
    # t(s) = cos(k s) t0 + sin(k s) n0, n0 = cos T h + sin T r (thesis eq. 3.9)
    R = planning.radius_from_dls(4.0, "m")
    T = 130 * DEG
    w = planning.design_segments([Hold(100.0), Arc(R, azimuth=70 * DEG, to_inclination=35 * DEG),
                                  Arc(R, toolface=T, length=300.0)])
    t0, h, r = borehole_frame_nev(35 * DEG, 70 * DEG)
    n0 = math.cos(T) * h + math.sin(T) * r
    md0 = w.survey.md[2]
    for s in (0.0, 57.3, 150.0, 300.0):
        inc, azi, _, _ = w.at(md0 + s)
        t = math.cos(s / R) * t0 + math.sin(s / R) * n0
        np.testing.assert_allclose(direction_nev(inc[0], azi[0]), t, atol=1e-12)
    assert w.sections[2].toolface == pytest.approx(T, abs=1e-12)


def test_segments_to_inclination_solves_smallest_length():
    # a right turn at toolface 60 from 40 deg, building to 60 deg: solve cos I(s) analytically
    R = planning.radius_from_dls(3.0, "ft")
    T = 60 * DEG
    w = planning.design_segments(
        [Hold(1000.0), Arc(R, azimuth=0.0, to_inclination=40 * DEG), Arc(R, toolface=T, to_inclination=60 * DEG)],
        units="ft")
    assert w.survey.inc[-1] == 60 * DEG
    u = w.sections[-1].dogleg
    i0 = 40 * DEG
    assert math.cos(u) * math.cos(i0) - math.sin(u) * math.cos(T) * math.sin(i0) == pytest.approx(
        math.cos(60 * DEG), abs=1e-13)
    # no smaller positive arc reaches 60 deg: inclination rises monotonically up to u
    s = np.linspace(0, u, 200)
    inc, _, _, _ = w.at(w.survey.md[-2] + s * R)
    assert np.all(np.diff(inc) > 0)
    assert w.survey.dls()[-1] == pytest.approx(3.0, rel=1e-9)


def test_segments_to_azimuth_form():
    w = plan_from_dict({"type": "segments", "units": "m", "segments": [
        {"hold": 200}, {"arc": {"dls": 3, "to_inclination": 20, "to_azimuth": 90}}, {"hold": 100},
        {"arc": {"dls": 2, "to_inclination": 45, "to_azimuth": 130}}]})
    s = w.survey
    assert s.inc[2] == 20 * DEG and s.azi[2] == pytest.approx(90 * DEG, abs=1e-12)
    assert s.inc[4] == 45 * DEG and s.azi[4] == pytest.approx(130 * DEG, abs=1e-12)
    assert s.dls()[[2, 4]] == pytest.approx([3.0, 2.0], rel=1e-9)
    tf = _toolface_of_course(s.inc[3], s.azi[3], s.inc[4], s.azi[4])
    assert w.sections[3].toolface == pytest.approx(tf, abs=1e-12)
    assert w.sections[1].toolface is None and w.sections[1].azimuth == pytest.approx(90 * DEG)


# --------------------------------------------------------------------------
# files, units, listing
# --------------------------------------------------------------------------

@pytest.mark.parametrize("name", DATA_FILES)
def test_data_files_round_trip(name, tmp_path):
    path = data_path(name)
    w = load_plan(path)
    d = yaml.safe_load(path.read_text(encoding="utf-8"))
    out = tmp_path / "copy.yaml"
    out.write_text(yaml.safe_dump(d), encoding="utf-8")
    w2 = load_plan(out)
    np.testing.assert_array_equal(w.survey.md, w2.survey.md)
    np.testing.assert_array_equal(w.survey.inc, w2.survey.inc)
    np.testing.assert_array_equal(w.survey.azi, w2.survey.azi)
    assert w.points == w2.points and w.name == d["name"] == w2.name
    assert w.points["TD"] == w.survey.md[-1]
    lst = w.listing()
    assert lst.MD.iloc[0] == 0 and lst.MD.iloc[-1] == w.points["TD"]
    assert np.all(np.diff(lst.MD) > 0)
    assert set(lst.Point[lst.Point != ""]) >= {"TD"}


def test_example_build_hold_values():
    w = load_plan(data_path("example_build_hold.yaml"))
    R = 30 / (3 * DEG)
    H, Dv = 750.0, 1500.0
    theta = math.atan2(H - R, Dv) + math.asin(R / math.hypot(H - R, Dv))
    assert w.design["hold_inclination"] == pytest.approx(theta, abs=1e-12)
    _, _, p, _ = w.at(w.points["EOB"])
    # Bourgoyne et al. (1991) sec. 8.1.1: end of build at R sin(theta) below the KOP, R (1 - cos theta) out
    assert p[0, 2] == pytest.approx(500 + R * math.sin(theta), abs=1e-9)
    assert math.hypot(p[0, 0], p[0, 1]) == pytest.approx(R * (1 - math.cos(theta)), abs=1e-9)


def test_feet_plan_and_survey_m():
    w = plan_from_dict(TARGET_PLANS["build-hold ft, west"])
    assert w.units == "ft"
    assert w.survey.dls()[2] == pytest.approx(2.5, rel=1e-9)  # deg/100 ft
    sm = w.survey_m()
    assert sm.units == "m"
    np.testing.assert_allclose(sm.md, w.survey.md * FT, rtol=1e-15)
    np.testing.assert_allclose(sm.positions(), w.survey.positions() * FT, atol=1e-9)
    assert sm.dls()[2] == pytest.approx(2.5 * 30 / (100 * FT), rel=1e-9)
    lst = w.listing()
    assert lst.MD.iloc[1] == 100.0  # default step 100 ft


def test_listing_rows_and_dls_convention():
    w = plan_from_dict(TARGET_PLANS["build-hold m"])
    lst = w.listing(step=50)
    row = lst.set_index("Point").drop(index="")
    assert row.loc["KOP", "DLS"] == 0.0  # course above the KOP is vertical
    assert row.loc["EOB", "DLS"] == pytest.approx(3.0, rel=1e-9)  # course ending at the EOB is the build
    assert row.loc["TD", "DLS"] == 0.0
    assert lst.MD.iloc[1] == 50.0
    assert (lst.MD == w.points["KOP"]).sum() == 1  # KOP at 500 m is also a grid row: one row
    with pytest.raises(ValueError, match="step"):
        w.listing(step=0)


def test_geodetic_target():
    o = earth.SurfaceLocation.from_degrees(51.2123, -114.0248, 1119.0)
    nev = np.array([-420.0, -260.0, 1500.0])
    lat, lon, h = earth.geodetic_from_local(nev, o)
    d = dict(type="build-hold", units="m", kop_tvd=300, build_rate=3, target_tvd=1500, target_lat=math.degrees(lat),
             target_lon=math.degrees(lon), surface_lat=51.2123, surface_lon=-114.0248, surface_elevation=1119.0)
    w = plan_from_dict(d)
    # the point at the target TVD below the tangent plane: North/East within the curvature of the earth
    np.testing.assert_allclose(w.target[:2], nev[:2], atol=1e-6)
    np.testing.assert_allclose(w.survey.positions()[-1], w.target, atol=1e-6)
    with pytest.raises(ValueError, match="target_lat: a geodetic target needs surface_lat"):
        plan_from_dict({k: v for k, v in d.items() if not k.startswith("surface")})
    # longitudes east of 180 deg, as the NOAA and BGS tables give them (-114.0248 = 245.9752)
    east = dict(d, target_lon=math.degrees(lon) + 360.0, surface_lon=-114.0248 + 360.0)
    np.testing.assert_allclose(plan_from_dict(east).target, w.target, atol=1e-9)
    with pytest.raises(ValueError, match=r"target_lon: 400.0 is outside \[-180, 360\]"):
        plan_from_dict(dict(d, target_lon=400.0))


# --------------------------------------------------------------------------
# errors
# --------------------------------------------------------------------------

BASE = TARGET_PLANS["build-hold m"]


@pytest.mark.parametrize("change, match", [
    # target inside the build circle: H = 100, Dv = 60, R = 30 / (8.4 deg) = 204.63; the target is
    # hypot(100 - 204.63, 60) = 120.61 from the centre, 84.0 inside
    (dict(kop_tvd=500, build_rate=8.4, target_tvd=560, target_north=100, target_east=0),
     r"target: 84\.0 m inside the build circle of radius 204\.6 m"),
    (dict(build_rate=-2), r"build_rate: must be positive, got -2"),
    (dict(build_rate=0), r"build_rate: must be positive, got 0"),
    (dict(build_rate=float("nan")), r"build_rate: must be a finite number, got nan"),
    (dict(target_north=float("inf")), r"target_north: must be a finite number"),
    (dict(target_tvd=700, target_north=1500, target_east=0),
     r"hold inclination 115\.0 deg exceeds max_inclination 90 deg by 25\.0 deg"),
    (dict(max_inclination=25), r"hold inclination 29\.0 deg exceeds max_inclination 25 deg by 4\.0 deg"),
    (dict(kop_tvd=2500), r"kop_tvd: .* not above target_tvd 2000\.00 m \(below it by 500\.00 m\)"),
    (dict(kop_tvd=-1), r"kop_tvd: must not be negative"),
    (dict(build_rat=3), r"case: build_rat: unknown key"),
    (dict(drop_rate=3), r"drop_rate: not used by type build-hold"),
    (dict(azimuth=30), r"azimuth: not used by type build-hold"),
    (dict(kop_md=500), r"kop_md: give kop_tvd or kop_md, not both"),
    (dict(kop_tvd="500m"), r"kop_tvd: expected a number, got '500m' \(text\)"),
    (dict(build_rate="1e3"), r"build_rate: expected a number.*write 1\.0e\+3"),
    (dict(build_rate=True), r"build_rate: expected a number"),
    (dict(units="yd"), r"units: unknown length unit 'yd'"),
    (dict(type="j-well"), r"type: 'j-well' must be one of build-hold, build-hold-drop"),
    (dict(target_north=0, target_east=0), r"target: horizontal displacement 0"),
    (dict(target_lat=51.0), r"target_lat: give the target as target_north/target_east or"),
    (dict(surface_lat=51.0), r"surface_lon: missing"),
])
def test_plan_errors(change, match):
    with pytest.raises(ValueError, match=match):
        plan_from_dict({**BASE, **change}, source="case")


@pytest.mark.parametrize("drop", ["build_rate", "target_tvd", "type", "units", "target_east"])
def test_missing_keys_named(drop):
    d = {k: v for k, v in BASE.items() if k != drop}
    with pytest.raises(ValueError, match=rf"{drop}: missing"):
        plan_from_dict(d)


def test_missing_kop_named():
    d = {k: v for k, v in BASE.items() if k != "kop_tvd"}
    with pytest.raises(ValueError, match=r"kop_tvd: missing \(give kop_tvd or kop_md\)"):
        plan_from_dict(d)


BHD = TARGET_PLANS["build-hold-drop to target"]


@pytest.mark.parametrize("change, match", [
    # target almost straight below: the hold inclination the S-well needs is below the final inclination
    (dict(final_inclination=40, target_north=300, target_east=0, target_tvd=3000),
     r"final_inclination: the hold inclination \d+\.\d+ deg is below final_inclination 40 deg by \d+\.\d+ deg"),
    (dict(build_rate=1, drop_rate=1, final_inclination=0, kop_tvd=500, target_tvd=1500, target_north=1000,
          target_east=0),
     r"target: the build and drop circles .* 802\.9 m less than R1 \+ R2 = 3437\.7 m"),
    (dict(drop_rate=-1), r"drop_rate: must be positive, got -1"),
    (dict(final_inclination=float("nan")), r"final_inclination: must be a finite number"),
    (dict(drop_end_tvd=2100), r"drop_end_tvd: 2100\.00 m is below target_tvd 2000\.00 m by 100\.00 m"),
    (dict(drop_end_tvd=1000, final_inclination=80),
     r"drop_end_tvd: the final hold at 80 deg .* more than the target's 900\.0 m reach"),
    (dict(azimuth=10), r"azimuth: only used with hold_inclination and drop_start_tvd"),
])
def test_build_hold_drop_errors(change, match):
    with pytest.raises(ValueError, match=match):
        plan_from_dict({**BHD, **change}, source="case")


@pytest.mark.parametrize("change, match", [
    (dict(final_inclination=55), r"final_inclination: 55 deg is not below the hold inclination 50 deg \(by 5 deg\)"),
    # drop from 50 to 40 deg ends at TVD 382.96 m
    (dict(target_tvd=370.0), r"target_tvd: the drop from 50 to 40 deg .* ends at TVD 382\.96 m, 12\.96 m below"),
    (dict(hold_inclination=95.3), r"hold inclination 95\.3 deg exceeds max_inclination 90 deg by 5\.3 deg"),
    (dict(drop_start_tvd=10.0), r"drop_start_tvd: 10\.00 m is above the KOP at TVD 29\.54 m by 19\.54 m"),
    (dict(target_north=10.0), r"target_north: not used when the well is designed to hold_inclination"),
    (dict(azimuth=None), r"azimuth: missing"),
    (dict(kop_tvd=700.0), r"kop_tvd: .* not above target_tvd 607\.06 m"),
])
def test_table_5_4_form_errors(change, match):
    with pytest.raises(ValueError, match=match):
        plan_from_dict({**_table_5_4(), **change}, source="case")


SEG = {"type": "segments", "units": "m"}


@pytest.mark.parametrize("segments, match", [
    ([{"hold": 100}, {"arc": {"dls": 3, "azimuth": 0, "to_inclination": 30}},
      {"arc": {"dls": 3, "toolface": 0, "to_inclination": 20}}],
     r"segments\[3\]\.arc: to_inclination 20 deg cannot be reached with toolface 0 deg from inclination 30 deg"),
    ([{"hold": 100}, {"arc": {"dls": 3, "toolface": 0, "to_inclination": 30}}],
     r"segments\[2\]\.arc: the arc starts from vertical .* give azimuth"),
    ([{"hold": 100}, {"arc": {"dls": 3, "azimuth": 0, "to_inclination": 30}},
      {"arc": {"dls": 3, "azimuth": 10, "length": 30}}],
     r"segments\[3\]\.arc: azimuth is only for an arc leaving a vertical hole"),
    ([{"hold": 100}, {"arc": {"dls": 0, "azimuth": 0, "to_inclination": 30}}],
     r"case: segments\[2\]\.arc\.dls: must be positive, got 0"),
    ([{"hold": -5}], r"case: segments\[1\]\.hold: must be positive, got -5"),
    ([{"hold": 100}, {"arc": {"dls": 3, "azimuth": 0, "to_inclination": 95}}],
     r"segments\[2\]\.arc: inclination 95\.0 deg exceeds max_inclination 90 deg by 5\.0 deg"),
    ([{"hold": 100}, {"arc": {"dls": 3, "azimuth": 0, "length": 2000}}],
     r"segments\[2\]\.arc: length 2000 at radius 573\.0 turns 200\.0 deg"),
    ([{"hold": 100}, {"arc": {"dls": 3, "azimuth": 0}}], r"segments\[2\]\.arc: give exactly one of length"),
    ([{"hold": 100}, {"arc": {"dls": 3, "azimut": 0, "length": 30}}], r"case: segments\[2\]\.arc\.azimut: unknown key"),
    ([{"hold": 100}, {"arc": {"dls": 3, "to_azimuth": 10, "length": 30, "to_inclination": 5}}],
     r"segments\[2\]\.arc: length: not used with to_inclination and to_azimuth"),
    ([{"drill": 100}], r"segments\[1\]: expected a mapping with one key, hold or arc"),
    ([], r"segments: expected a non-empty list"),
])
def test_segment_errors(segments, match):
    with pytest.raises(ValueError, match=match):
        plan_from_dict({**SEG, "segments": segments}, source="case")


def test_load_plan_file_errors(tmp_path):
    with pytest.raises(ValueError, match="no such plan file"):
        load_plan(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("type: [build-hold\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad\.yaml: not valid YAML"):
        load_plan(bad)
    p = tmp_path / "plan.yaml"
    p.write_text(yaml.safe_dump({**BASE, "build_rate": -2}), encoding="utf-8")
    with pytest.raises(ValueError, match=r"plan\.yaml: build_rate: must be positive, got -2"):
        load_plan(p)
    p.write_text(yaml.safe_dump([1, 2]), encoding="utf-8")
    with pytest.raises(ValueError, match="expected a mapping"):
        load_plan(p)


def test_zero_length_courses_are_merged():
    # KOP at the surface and a drop ending at the target: no zero-length courses, coinciding points share a row
    w = plan_from_dict(dict(type="build-hold-drop", units="m", kop_tvd=0, build_rate=3, drop_rate=3,
                            final_inclination=10, drop_end_tvd=1000, target_tvd=1000, target_north=300,
                            target_east=0))
    assert np.all(np.diff(w.survey.md) > 0)
    assert w.points["KOP"] == 0.0 and w.points["EOD"] == w.points["TD"]
    assert [s.kind for s in w.sections] == ["build", "hold", "drop"]
    assert w.sections[2].toolface == math.pi  # a drop in the vertical plane has toolface 180 deg
    lst = w.listing()
    assert list(lst.Point[lst.Point != ""]) == ["KOP", "EOB", "DOP", "EOD/TD"]
    np.testing.assert_allclose(w.survey.positions()[-1], (300, 0, 1000), atol=1e-6)


def test_a_key_written_twice_in_a_plan_file_is_refused(tmp_path):
    p = tmp_path / "plan.yaml"
    p.write_text(yaml.safe_dump(BASE) + "build_rate: 4\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"plan\.yaml: build_rate: duplicated key \(lines \d+ and \d+\)"):
        load_plan(p)
    p.write_bytes(b"name: caf\xe9\n")
    with pytest.raises(ValueError, match=r"plan\.yaml: not UTF-8 text"):
        load_plan(p)


@pytest.mark.parametrize("segments, k, tvd", [
    # a build to 170 deg ends at TVD 100 + R sin(170 deg); the 5000 m hold then climbs 5000 cos(10 deg)
    ([{"hold": 100}, {"arc": {"dls": 3, "azimuth": 0, "to_inclination": 170}}, {"hold": 5000}], 3,
     100 + 30 / (3 * DEG) * math.sin(170 * DEG) - 5000 * math.cos(10 * DEG)),
    # an arc whose highest point is inside it (horizontal there), found without sampling
    ([{"hold": 50}, {"arc": {"dls": 3, "azimuth": 0, "to_inclination": 175}},
      {"arc": {"dls": 3, "toolface": 0, "length": 1500}}], 3, None),
])
def test_a_segments_plan_above_the_wellhead_is_refused(segments, k, tvd):
    d = {**SEG, "max_inclination": 180, "segments": segments}
    with pytest.raises(ValueError, match=rf"case: segments\[{k}\]\.\w+: the well climbs above the wellhead, to TVD "
                                         rf"(-[\d.]+) m") as exc:
        plan_from_dict(d, source="case")
    reported = float(str(exc.value).split("to TVD ")[1].split(" ")[0])
    # the same plan built without the last segment, sampled every metre: the reported TVD is the lowest
    w = plan_from_dict({**d, "segments": segments[:-1]})
    last = segments[-1]
    if "hold" in last:
        assert reported == pytest.approx(tvd, abs=0.01)
    else:
        inc, azi, pos, _ = w.at(w.td)
        R = 30 / (3 * DEG)
        t0, h, r = borehole_frame_nev(inc[0], azi[0])
        n0 = h  # toolface 0
        s = np.linspace(0.0, last["arc"]["length"], 150001)
        z = pos[0, 2] + R * (np.sin(s / R) * t0[2] + (1 - np.cos(s / R)) * n0[2])  # the circle of eq. 3.9
        assert 0 < np.argmin(z) < s.size - 1  # the highest point is inside the arc, not at an end
        assert reported == pytest.approx(z.min(), abs=0.01)
    # just above is fine: a hold that stops short of the wellhead is accepted
    if "hold" in last:
        ok = [*segments[:-1], {"hold": 0.99 * (100 + 30 / (3 * DEG) * math.sin(170 * DEG)) / math.cos(10 * DEG)}]
        assert plan_from_dict({**d, "segments": ok}).survey.positions()[1:, 2].min() > 0
