"""Headings while drilling and the g-sensitivity compensation (mwd.heading).

Hand-worked cases: a tool turning about its axis at a fixed inclination and
azimuth in a field of a given dip, whose readings are built from the
direction cosines (eqs. 1.1-1.3 read backwards). Reference for the size of
an axial bias's azimuth error: the first-order axial-interference error
``dA = -b_a sin(I) sin(A) / B_h`` of the ISCWSA MWD error model (Williamson
2000, term AMIL) and of the short-collar literature.
"""

import math

import numpy as np
import pytest
import yaml

from mwd import aiding, attitude, heading, imu, magnetics, scenarios, sensors
from mwd.units import DEG, G0, wrap_pi

INC, AZI = 50 * DEG, 30 * DEG
DIP, B_TOTAL = 70 * DEG, 55_000.0
B_H = B_TOTAL * math.cos(DIP)


def _turning_readings(n=3600, turns=1, rate_profile=None, bias_B=(0, 0, 0), bias_f=(0, 0, 0)):
    """Readings of a tool turning ``turns`` times about its axis at INC/AZI in a field of dip DIP (magnetic
    north = true north), with constant body-frame biases; ``dtheta_y`` the exact axial rotation per sample."""
    w = np.ones(n) if rate_profile is None else np.asarray(rate_profile(np.linspace(0, 1, n)), float)
    dth = 2 * math.pi * turns * w / w.sum()
    tf = np.cumsum(dth)  # toolface at each sample's end, where the magnetometer is read
    f_n = np.array([0.0, 0.0, G0])  # ENU, +g up
    B_n = B_TOTAL * np.array([0.0, math.cos(DIP), -math.sin(DIP)])  # ENU: north and down
    # the specific force is an interval's mean: at the interval's middle (as mwd.imu gives it)
    f_b = np.einsum("nji,j->ni", attitude.C_bn_from_inc_azi_tf(INC, AZI, tf - 0.5 * dth), f_n)
    B_b = np.einsum("nji,j->ni", attitude.C_bn_from_inc_azi_tf(INC, AZI, tf), B_n)
    f_b += np.asarray(bias_f, float)
    B_b += np.asarray(bias_B, float)
    return f_b, B_b, dth


def _single(i, bias_B=(0, 0, 0), bias_f=(0, 0, 0), n=3600):
    """One reading at rest at the toolface of sample ``i`` of :func:`_turning_readings` (f and B together)."""
    tf = 2 * math.pi * (i + 1) / n
    C = attitude.C_bn_from_inc_azi_tf(INC, AZI, tf)
    f = C.T @ np.array([0.0, 0.0, G0]) + np.asarray(bias_f, float)
    B = C.T @ (B_TOTAL * np.array([0.0, math.cos(DIP), -math.sin(DIP)])) + np.asarray(bias_B, float)
    return magnetics.survey_from_readings(f, B)


def _turn_azimuth(f_b, B_b, dth):
    windows = heading.whole_turn_windows(dth, np.ones(dth.size, bool), 1)
    f_bar, B_bar, _ = heading.turn_average(f_b, B_b, dth, windows[:1])
    inc, azi, _ = magnetics.survey_from_readings(f_bar, B_bar)
    return float(inc[0]), float(azi[0])


def test_the_readings_of_the_hand_case_give_its_survey():
    for i in (0, 700, 2500):
        inc, azi, _ = _single(i)
        assert abs(inc - INC) < 1e-12 and abs(wrap_pi(azi - AZI)) < 1e-12


def test_a_constant_cross_axial_bias_averages_out_over_one_whole_turn():
    # 300 nT and 1 mg across the tool: a single reading is wrong by a large fraction of a degree,
    # the average over one turn is not (the bias turns once in the de-rotated frame and sums to zero)
    bias_B, bias_f = (300.0, 0.0, -200.0), (0.01, 0.0, -0.005)
    f_b, B_b, dth = _turning_readings(bias_B=bias_B, bias_f=bias_f)
    _, one, _ = _single(0, bias_B, bias_f)
    assert abs(wrap_pi(one - AZI)) > 0.2 * DEG
    inc, azi = _turn_azimuth(f_b, B_b, dth)
    assert abs(inc - INC) < 1e-9 and abs(wrap_pi(azi - AZI)) < 1e-9
    # and the turn's body-frame mean is the bias itself (the field and gravity average out across the tool)
    windows = heading.whole_turn_windows(dth, np.ones(dth.size, bool), 1)
    b_f, b_B = heading.cross_axial_biases(f_b, B_b, dth, windows)
    np.testing.assert_allclose(b_B, [300.0, 0.0, -200.0], atol=1e-7)
    np.testing.assert_allclose(b_f, [0.01, 0.0, -0.005], atol=1e-12)
    # also when the rate changes fivefold during the turn: each sample is weighted by its rotation
    # (to the discretisation of the sum, 1e-5 rad here, against 1e-2 rad unweighted)
    f_b, B_b, dth = _turning_readings(bias_B=bias_B, bias_f=bias_f, rate_profile=lambda s: 0.2 + s**2)
    inc, azi = _turn_azimuth(f_b, B_b, dth)
    assert abs(wrap_pi(azi - AZI)) < 1e-5


def test_an_axial_bias_does_not_average_out():
    b = 300.0
    f_b, B_b, dth = _turning_readings(bias_B=(0.0, b, 0.0))
    _, azi = _turn_azimuth(f_b, B_b, dth)
    # the same error as a single reading at any toolface (the axial bias does not turn) ...
    single = _single(1234, bias_B=(0.0, b, 0.0))[1]
    assert abs(wrap_pi(azi - single)) < 1e-9
    # ... and of the size of the first-order axial-interference error
    expected = -b * math.sin(INC) * math.sin(AZI) / B_H
    err = wrap_pi(azi - AZI)
    assert err == pytest.approx(expected, rel=0.05)
    assert abs(err) > 0.2 * DEG


def test_a_window_is_whole_turns_and_the_sigma_follows_the_axial_terms():
    dth = np.full(1000, 2 * math.pi / 250)  # 4 turns
    w = heading.whole_turn_windows(dth, np.ones(1000, bool), 2)
    assert w.tolist() == [[0, 500], [500, 1000]]
    # a gap in the rotation ends the windows
    rot = np.ones(1000, bool)
    rot[300:310] = False
    assert heading.whole_turn_windows(dth, rot, 1).tolist() == [[0, 250], [310, 560], [560, 810]]
    f_b, B_b, dth = _turning_readings()
    f_bar, B_bar, _ = heading.turn_average(f_b, B_b, dth, [(0, dth.size)])
    model = sensors.SensorModel(mag=sensors.MagnetometerErrors(bias=300.0))
    s, wnoise = heading.turn_heading_sigma(f_bar, B_bar, model)
    # with a magnetometer bias only, the systematic sigma is the axial bias's error (above), white nil
    assert s[0] == pytest.approx(300.0 * math.sin(INC) * math.sin(AZI) / B_H, rel=0.05)
    assert wnoise[0] == 0.0


def test_the_compensation_removes_a_known_g_sensitivity_exactly(short_scenario):
    shared = scenarios.error_free(short_scenario)
    model = short_scenario.model
    m = sensors.corrupt(shared.ideal, shared.ref, model, seed=3, terms=("g_sensitivity",))
    assert np.abs(m.imu.dtheta - shared.ideal.dtheta).max() > 1e-9  # 5 deg/h/g is there
    c = heading.compensation_coefficient(model, heading.GCompensation(residual=0.0))
    assert c == model.gyro.g_sensitivity
    out = heading.compensate_g_sensitivity(m.imu, c)
    np.testing.assert_allclose(out.dtheta, shared.ideal.dtheta, rtol=0, atol=1e-16)
    # a residual of 10 % leaves 10 % of it, and the filter's attitude noise covers its drift
    c9 = heading.compensation_coefficient(model, heading.GCompensation(residual=0.1))
    left = heading.compensate_g_sensitivity(m.imu, c9).dtheta - shared.ideal.dtheta
    np.testing.assert_allclose(left, 0.1 * model.gyro.g_sensitivity * m.imu.dv, rtol=1e-6, atol=1e-18)
    drift = heading.residual_drift(model, heading.GCompensation(residual=0.1))
    assert drift == pytest.approx(0.5 * DEG / 3600)  # 10 % of 5 deg/h/g at 1 g
    assert heading.g_residual_q_att(3e-4, 4e-4, 1.0) == pytest.approx(5e-4)


def test_headings_while_drilling_are_heading_updates_while_drilling(short_scenario, short_run):
    from dataclasses import replace

    from mwd import updates
    from mwd.kinematics import DRILLING

    scn = replace(short_scenario, aiding=replace(short_scenario.aiding, heading_while_drilling=True))
    res = scenarios.run(scn, "ekf")
    meas = res.measurements
    ok = np.isfinite(meas.hwd_heading)
    assert ok.sum() > 5 and np.all(meas.mode[ok] == DRILLING)
    tab = updates.tabulate(meas, np.arange(meas.t.size), meas.config)
    head = tab.avail[:, updates.HEADING]
    assert np.all(head[ok])
    after = meas.k > round(scn.alignment_s * scn.schedule.rate_hz)  # the filter's epochs
    assert res.estimates.updates[0]["heading"] == head[after].sum()
    # the turn-averaged headings are good to a fraction of a degree on this run
    _, azt, _ = attitude.inc_azi_tf_from_C_bn(res.ref.C_bn(meas.k[ok]))
    assert np.sqrt(np.mean(wrap_pi(meas.hwd_heading[ok] - azt) ** 2)) < 0.3 * DEG
    # off (the default) nothing changes
    base = updates.tabulate(short_run("ekf").measurements, np.arange(meas.t.size),
                            short_scenario.aiding)
    assert not np.any(base.avail[:, updates.HEADING] & (meas.mode == DRILLING))


def _scenario(tmp_path, **sections):
    plan = tmp_path / "plan.yaml"
    plan.write_text("name: short\ntype: build-hold\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
                    "surface_elevation: 1119\nkop_tvd: 20\nbuild_rate: 8.4\ntarget_tvd: 220\n"
                    "target_north: -80\ntarget_east: -60\n")
    d = {"name": "short", "plan": str(plan), "schedule": {"speed_mps": 0.2, "stop_s": 120, "initial_s": 300}}
    d.update(sections)
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.safe_dump(d))
    return f


@pytest.mark.parametrize("sections, match", [
    ({"aiding": {"heading_while_drilling": True, "hwd_window_s": 20}},
     r"bad\.yaml: aiding\.hwd_window_s: 20 s is shorter than one turn of the string \(36 s at 10 deg/s\)"),
    ({"sensors": {"preset": "tactical", "g_compensation": True}},
     r"bad\.yaml: sensors\.g_compensation: true asks for a compensation, but the preset .* has no gyro g_sensitivity"),
    ({"sensors": {"g_compensation": True, "g_residual": -0.1}}, r"bad\.yaml: sensors\.g_residual: .*-0\.1"),
    ({"sensors": {"g_compensation": True, "g_residual": 1.5}}, r"bad\.yaml: sensors\.g_residual: 1\.5 must be"),
    ({"aiding": {"heading_while_drilling": True, "hwd_correlation": "some"}},
     r"bad\.yaml: aiding\.hwd_correlation: 'some' must be one of stand, none"),
    ({"schedule": {"speed_mps": 0.2, "stop_s": 120, "initial_s": 300, "toolface_rate_deg_s": 0},
      "aiding": {"heading_while_drilling": True}}, r"bad\.yaml: aiding\.hwd_window_s: the string does not turn"),
])
def test_bad_input_names_file_key_and_value(tmp_path, sections, match):
    with pytest.raises(ValueError, match=match):
        scenarios.load_scenario(_scenario(tmp_path, **sections))


def test_bad_values_of_the_library_functions():
    with pytest.raises(ValueError, match=r"residual: -0\.1 must be a fraction"):
        heading.GCompensation(residual=-0.1)
    with pytest.raises(ValueError, match=r"w: 10 s is shorter than one turn"):
        heading.turns_in_window(10, 10 * DEG, "w")
    with pytest.raises(ValueError, match=r"turns: 0 must be a whole number"):
        heading.whole_turn_windows(np.ones(3), np.ones(3, bool), 0)
    with pytest.raises(ValueError, match=r"hwd_turns: 1\.5"):
        aiding.AidingConfig(hwd_turns=1.5)
    with pytest.raises(ValueError, match=r"cross: 'x'"):
        heading.turn_heading_sigma(np.ones((1, 3)), np.ones((1, 3)), sensors.SensorModel(), cross="x")
    assert heading.turns_in_window(80, 10 * DEG) == 2


def test_the_cli_gives_one_line_and_status_2(tmp_path, capsys):
    from mwd import cli

    f = _scenario(tmp_path, aiding={"heading_while_drilling": True, "hwd_window_s": 20})
    assert cli.main(["simulate", str(f), "--filter", "ekf"]) == 2
    err = capsys.readouterr().err
    assert "aiding.hwd_window_s: 20 s is shorter than one turn" in err and err.count("\n") == 1


def test_defaults_leave_the_thesis_cases_as_they_were():
    from mwd import montecarlo, results

    for name in ("case1", "case1_consistent"):
        scn = scenarios.load_scenario(name)
        assert scn.g_compensation is None and not scn.rotation_noise and not scn.aiding.heading_while_drilling
        assert montecarlo.scenario_hash(scn) == results.load(f"{name}_ekf").manifest["scenario_hash"]


def test_the_cached_heading_draws_are_what_the_package_computes():
    # data/results/heading_while_drilling.csv (tools/results_hwd.py): rerun seed 1 of both remedies
    from mwd import montecarlo

    draws, epochs, verdicts = heading.read_results()
    assert set(draws.label) == {j[0] for j in heading.RESULT_JOBS}
    assert (draws.groupby("label").size() >= 20).all() and set(verdicts.index) == set(draws.label)
    stored = draws[(draws.label == "Both") & (draws.seed == 1)].iloc[0]
    row, _ = montecarlo.draw(scenarios.load_scenario("case1_hwd_gcomp"), "ekf", 1)
    for k, v in row.items():
        if k in montecarlo.MACHINE_COLUMNS or k == "divergence":
            continue
        assert stored[k] == v, k
    assert np.isfinite(epochs.azimuth_rms_deg).any()
