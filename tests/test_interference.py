"""Tests of mwd.interference: the short-collar correction worked by hand from thesis eqs. 1.1-1.3,
multi-station analysis and the INS estimate recovering known biases, the undefined case, and the
scenario file's checks."""

import math

import numpy as np
import pytest
import yaml

from mwd import interference as I
from mwd import magnetics
from mwd.paths import DATA_DIR
from mwd.units import DEG

# a round field (nT, rad) for the hand computations
FIELD = magnetics.MagneticField(0.0, 70.0 * DEG, 50000.0)


def _eq_1_1_to_1_3(f, B):
    """Thesis eqs. 1.1-1.3 written out (the module docstring of mwd.magnetics states the sign convention)."""
    fx, fy, fz = f
    Bx, By, Bz = B
    inc = math.atan2(math.hypot(fx, fz), -fy)                                   # eq. 1.1
    tf = math.atan2(-fx, fz)                                                    # eq. 1.2
    azi = math.atan2(-(Bx * math.cos(tf) + Bz * math.sin(tf)),                  # eq. 1.3
                     By * math.sin(inc) + math.cos(inc) * (Bz * math.cos(tf) - Bx * math.sin(tf)))
    return inc, azi % (2 * math.pi), tf % (2 * math.pi)


def test_short_collar_one_station_by_hand():
    inc, azi_m, tf = 50.0 * DEG, 120.0 * DEG, 30.0 * DEG
    f, B = magnetics.sensor_readings(inc, azi_m, tf, FIELD)
    # the axial reading is the field's projection on the tool axis: B (cos I sin D + sin I cos D cos A_m)
    D = FIELD.dip
    B_axial = FIELD.total * (math.cos(inc) * math.sin(D) + math.sin(inc) * math.cos(D) * math.cos(azi_m))
    assert B[1] == pytest.approx(B_axial, abs=1e-6)
    Bm = B + [0.0, 300.0, 0.0]
    # uncorrected: eq. 1.3 on the biased readings, off by about -300 sin I sin A_m / B_h (Williamson 2000)
    _, azi_bad, _ = _eq_1_1_to_1_3(f, Bm)
    first_order = -300.0 * math.sin(inc) * math.sin(azi_m) / FIELD.horizontal
    assert azi_bad - azi_m == pytest.approx(first_order, rel=0.05)
    # by hand: By = sqrt(B^2 - Bx^2 - Bz^2) with the measured sign, then eq. 1.3 again
    By_hand = math.copysign(math.sqrt(FIELD.total**2 - Bm[0] ** 2 - Bm[2] ** 2), Bm[1])
    inc_h, azi_h, tf_h = _eq_1_1_to_1_3(f, [Bm[0], By_hand, Bm[2]])
    sc = I.short_collar(f, Bm, FIELD)
    assert sc.defined[0]
    assert sc.B_b[0, 1] == pytest.approx(By_hand, abs=1e-9)
    assert sc.azi_mag[0] == pytest.approx(azi_h, abs=1e-12)
    assert azi_h == pytest.approx(azi_m, abs=1e-9)       # noiseless: the interference is gone
    assert sc.sensitivity[0] == pytest.approx(abs(B_axial) / FIELD.total, rel=1e-9)
    # the same station with the dip method
    sd = I.short_collar(f, Bm, FIELD, method="dip")
    assert sd.defined[0] and sd.B_b[0, 1] == pytest.approx(B_axial, abs=1e-6)


def test_short_collar_total_field_error_enters_divided_by_the_axis_cosine():
    inc, azi_m, tf = 60.0 * DEG, 80.0 * DEG, 0.0
    f, B = magnetics.sensor_readings(inc, azi_m, tf, FIELD)
    wrong = magnetics.MagneticField(0.0, FIELD.dip, FIELD.total + 50.0)
    sc = I.short_collar(f, B, wrong)
    cos_theta = I.axis_field_cosine(inc, azi_m, FIELD.dip)
    # exactly By' = sqrt(By^2 + (B + dB)^2 - B^2); to first order By + dB / cos(theta)
    assert sc.B_b[0, 1] == pytest.approx(math.sqrt(B[1] ** 2 + (FIELD.total + 50.0) ** 2 - FIELD.total**2), abs=1e-6)
    assert sc.B_b[0, 1] - B[1] == pytest.approx(50.0 / cos_theta, rel=5e-3)


def test_short_collar_undefined_where_the_axis_is_perpendicular_to_the_field():
    # horizontal and magnetic east: the tool axis is perpendicular to the field (cos(theta) = 0)
    f, B = magnetics.sensor_readings(90.0 * DEG, 90.0 * DEG, 0.0, FIELD)
    assert I.axis_field_cosine(90.0 * DEG, 90.0 * DEG, FIELD.dip) == pytest.approx(0.0, abs=1e-12)
    sc = I.short_collar(f, B + [0, 300.0, 0], FIELD)
    assert not sc.defined[0]
    with pytest.raises(ValueError, match="undefined at station 1"):
        I.short_collar(f, B, FIELD, strict=True)
    # 10 deg off perpendicular it is defined with the default 5 deg limit, not with a 15 deg limit
    inc = 80.0 * DEG
    f, B = magnetics.sensor_readings(inc, 90.0 * DEG, 0.0, FIELD)
    assert I.short_collar(f, B, FIELD).defined[0]
    assert not I.short_collar(f, B, FIELD, min_angle=15.0 * DEG).defined[0]


def _diverse_stations(n=24):
    inc = np.linspace(5, 85, n) * DEG
    azi = np.linspace(0, 330, n) * DEG
    tf = (np.arange(n) * 137.0 % 360) * DEG
    return inc, azi, tf


def test_multi_station_recovers_known_biases_and_scale_factors_from_noiseless_stations():
    inc, azi, tf = _diverse_stations()
    f, B = magnetics.sensor_readings(inc, azi, tf, FIELD)
    b = np.array([120.0, 300.0, -80.0])
    s = np.array([0.002, -0.001, 0.0015])
    ms = I.multi_station(f, B * (1 + s) + b, FIELD, bias_prior=1e6, scale_prior=1.0, sigma=1.0, iterations=20)
    np.testing.assert_allclose(ms.bias, b, atol=1e-3)
    np.testing.assert_allclose(ms.scale, s, atol=1e-8)
    np.testing.assert_allclose(np.angle(np.exp(1j * (ms.azi_mag - azi))), 0.0, atol=1e-9)
    assert ms.residual_rms < 1e-6


def test_ins_estimate_recovers_biases_from_noiseless_ins_headings():
    inc, azi, tf = _diverse_stations()
    inc[:3] = 0.0  # a vertical start: headings are bearings of body z there
    f, B = magnetics.sensor_readings(inc, azi, tf, FIELD)
    b = np.array([60.0, 300.0, -40.0])
    t = np.arange(inc.size) * 600.0
    h_true = np.where(inc < I.VERTICAL_INCLINATION, azi + tf, azi)
    psi = h_true + 0.3 * DEG + 1e-7 * t            # an offset and a drift the estimate must absorb
    ie = I.ins_estimate(f, B + b, psi, t, 0.0, walk=1e-9, noise=1e-6, drift_prior=1e-5, bias_prior=1e5)
    np.testing.assert_allclose(ie.bias, b, atol=0.5)
    assert ie.offset == pytest.approx(-0.3 * DEG, abs=1e-6)
    assert ie.drift == pytest.approx(-1e-7, rel=1e-3)


def test_ins_estimate_sees_a_new_bha_in_a_straight_hold():
    # a straight sliding hold (one attitude, one toolface): the new BHA's bias shows only as the
    # jump of the magnetic heading against the gyro-carried one
    n = 20
    inc, azi, tf = np.full(n, 70 * DEG), np.full(n, 90 * DEG), np.zeros(n)
    f, B = magnetics.sensor_readings(inc, azi, tf, FIELD)
    groups = (np.arange(n) >= 10).astype(int)
    b = np.where(groups[:, None] == 1, [0.0, 450.0, 0.0], [0.0, 300.0, 0.0])
    t = np.arange(n) * 600.0
    ie = I.ins_estimate(f, B + b, azi.copy(), t, 0.0, walk=1e-9, noise=1e-6, groups=groups, bias_prior=1e4)
    # the raw headings jump by -150 sin I sin A_m / B_h at the change; the corrected ones do not (what is
    # common to both BHAs, one attitude cannot tell from the INS's offset)
    _, raw, _ = magnetics.survey_from_readings(f, B + b)
    jump_raw = raw[10:].mean() - raw[:10].mean()
    assert jump_raw == pytest.approx(-150.0 * math.sin(70 * DEG) / FIELD.horizontal, rel=0.02)
    jump = ie.azi_mag[10:].mean() - ie.azi_mag[:10].mean()
    assert abs(jump) < 0.002 * abs(jump_raw)


def test_interference_changes_and_size_check():
    itf = I.Interference((0.0, 100.0), (300.0, 450.0), ((10.0, -5.0), (0.0, 0.0)))
    np.testing.assert_array_equal(itf.field_b([0.0, 99.0, 100.0, 1e6]),
                                  [[10, 300, -5], [10, 300, -5], [0, 450, 0], [0, 450, 0]])
    with pytest.raises(ValueError, match="not smaller than"):
        I.Interference.constant(60000.0).check_against(50000.0)
    with pytest.raises(ValueError, match="must begin at 0 s and increase"):
        I.Interference((0.0, 0.0), (1.0, 2.0), ((0, 0), (0, 0)))


def test_reference_errors_draw_is_one_per_run():
    errs = I.ReferenceErrors(0.1 * DEG, 0.05 * DEG, 50.0)
    a = errs.draw(FIELD, np.random.default_rng(3))
    b = errs.draw(FIELD, np.random.default_rng(3))
    assert a == b and a != FIELD
    with pytest.raises(ValueError, match="total"):
        I.ReferenceErrors(0.0, 0.0, -1.0)


def _scenario_dict(**magnetics_section):
    d = yaml.safe_load((DATA_DIR / "scenarios" / "case1_interference.yaml").read_text())
    d["magnetics"].update(magnetics_section)
    return d


def test_scenario_refuses_an_interference_larger_than_the_field():
    from mwd import scenarios

    d = _scenario_dict(interference={"axial_nT": 80000})
    with pytest.raises(ValueError, match=r"^x.yaml: magnetics.interference.axial_nT: an interference of 80000 nT"):
        scenarios.scenario_from_dict(d, source="x.yaml")


def test_scenario_refuses_a_correction_without_the_field():
    from mwd import scenarios

    d = _scenario_dict(reference={"model": "none"}, corrections=["ins", "short_collar"])
    with pytest.raises(ValueError, match=r"^x.yaml: magnetics.corrections\[2\]: short_collar compares"):
        scenarios.scenario_from_dict(d, source="x.yaml")
    d = _scenario_dict(interference={"axial_nT": 300, "changes": [{"at_station": 99}]})
    with pytest.raises(ValueError, match=r"changes\[1\].at_station: 99 is past"):
        scenarios.scenario_from_dict(d, source="x.yaml")


def test_cli_bad_interference_one_line_status_2(tmp_path, capsys):
    from mwd import cli

    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(_scenario_dict(interference={"axial_nT": 80000})))
    assert cli.main(["simulate", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "magnetics.interference.axial_nT" in err and "80000" in err


@pytest.mark.parametrize("section, key, words", [
    ({"reference": {"model": "none"}, "corrections": ["short_collar"]}, "magnetics.corrections[1]",
     "short_collar compares the readings with the reference field"),
    ({"interference": {"axial_nT": 300, "changes": [{"at_s": 9.9e6, "axial_nT": 450}]}},
     "magnetics.interference.changes[1].at_s", "after the last station of the run"),
    ({"interference": {"axial_nT": 30000, "cross_nT": [50000, 0]}}, "magnetics.interference",
     "an interference of 58310 nT is not smaller than the Earth's total field"),
])
def test_cli_bad_magnetics_one_line_status_2(tmp_path, capsys, section, key, words):
    # the bad input: a correction without the field, a BHA change outside the run, an interference
    # (here axial and cross-axial together) as large as the field: one line naming file and key, status 2
    from mwd import cli

    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(_scenario_dict(**section)))
    assert cli.main(["simulate", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"bad.yaml: {key}" in err and words in err, err


def test_thesis_cases_have_no_magnetics_section():
    from mwd import scenarios

    for case in ("case1", "case5"):
        assert scenarios.load_scenario(case).magnetics is None


def test_station_monte_carlo_interference_hurts_east_west_more_than_the_thesis_well():
    from mwd import scenarios

    thesis = I.scenario_monte_carlo(scenarios.load_scenario("case1_interference"), draws=4)
    ew = I.scenario_monte_carlo(scenarios.load_scenario("ew_hold_interference"), draws=4)
    assert ew["uncorrected"] > 2 * thesis["uncorrected"]
    assert thesis["draws"] == 4 and set(I.METHODS) <= set(thesis)


def test_simulate_prints_the_corrections_summary(tmp_path, capsys):
    from mwd import cli

    plan = tmp_path / "plan.yaml"
    plan.write_text("name: short\ntype: build-hold\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
                    "surface_elevation: 1119\nkop_tvd: 20\nbuild_rate: 8.4\ntarget_tvd: 220\ntarget_north: 10\n"
                    "target_east: 120\n")
    d = _scenario_dict()
    d.update(plan=str(plan), schedule={"speed_mps": 0.2, "stop_s": 60, "initial_s": 300})
    p = tmp_path / "itf.yaml"
    p.write_text(yaml.safe_dump(d))
    assert cli.main(["simulate", str(p), "--filter", "ekf"]) == 0
    out = capsys.readouterr().out
    assert "magnetic corrections at the stations" in out
    for m in I.METHODS:
        assert m in out
