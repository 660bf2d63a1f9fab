"""Monte Carlo draws of a scenario (mwd.montecarlo) and the montecarlo command, on the short scenario."""

import json
import os
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from mwd import cli, metrics, montecarlo, scenarios


@pytest.fixture(scope="module")
def shared(short_scenario):
    return scenarios.error_free(short_scenario)


@pytest.fixture(scope="module")
def one_draw(short_scenario, shared):
    return montecarlo.draw(short_scenario, "ekf", 4, shared)


def _science(row):
    return {k: v for k, v in row.items() if k not in montecarlo.MACHINE_COLUMNS}


def test_a_draw_is_scenarios_run_with_its_seed(short_scenario, one_draw):
    row, epochs = one_draw
    one = scenarios.run(short_scenario, "ekf", seed=4)
    assert np.array_equal([row[c] for c in metrics.RMS_COLUMNS], one.rms[list(metrics.RMS_COLUMNS)].to_numpy())
    assert row["positive_definite"] and row["divergence"] == ""
    assert {k: row[f"nis_count_{k}"] for k in one.estimates.updates[0]} == one.estimates.updates[0]
    # the kept epochs: the first of every 10 s, and the station epochs
    t = epochs.t_s.to_numpy()
    tens = np.unique(np.floor(one.estimates.t / 10 + 1e-9))
    assert np.isin(tens, np.floor(t / 10 + 1e-9)).all()
    m = one.measurements
    filter_epochs = np.nonzero(m.k > round(one.scenario.alignment_s * one.ref.rate_hz))[0]
    assert epochs.station.sum() == np.isin(m.station_epoch, filter_epochs).sum() > 5
    assert len(epochs) < 0.15 * len(one.estimates.t)
    # the error state's position and velocity are the navigation errors (North, East, Up) at those epochs
    # (positions within 10 um: metres through the radii of curvature against the local level frame)
    err = one.errors.set_index("t_s").loc[t]
    np.testing.assert_allclose(epochs.err_pos_n, err.lat_m, atol=1e-5)
    np.testing.assert_allclose(epochs.err_pos_e, err.lon_m, atol=1e-5)
    np.testing.assert_allclose(epochs.err_vel_n, err.vn_mps, atol=1e-12)
    np.testing.assert_allclose(epochs.err_vel_u, -err.vd_mps.to_numpy(), atol=1e-12)
    np.testing.assert_allclose(np.degrees(epochs.azimuth_error_rad), err.azimuth_deg, atol=1e-9)
    # the heading NEES is the azimuth error over the sigma of the vertical attitude error
    np.testing.assert_allclose(epochs.nees_heading, (epochs.azimuth_error_rad / epochs.sigma_att_u) ** 2, rtol=1e-12)


def test_the_bias_truth_is_the_drawn_turn_on_bias(short_scenario, shared):
    # with the turn-on bias as the only error term the bias truth is the drawn constant, and the bias
    # part of the error state is the estimate minus it
    scn = replace(short_scenario, terms=("bias",))
    res = scenarios.run(scn, "ekf", seed=9, shared=shared)
    k = np.array([100, 5000, 20000])
    bg, ba = montecarlo.true_biases(scn, shared, 9, res.measured, k)
    np.testing.assert_allclose(bg, np.broadcast_to(res.measured.constants["gyro_bias"], (3, 3)), rtol=1e-9)
    np.testing.assert_allclose(ba, np.broadcast_to(res.measured.constants["accel_bias"], (3, 3)), rtol=1e-9)


def test_the_bias_truth_of_compensated_gyros_is_the_residual_g_sensitivity(short_scenario, shared):
    # g-sensitivity the only term, compensated with 30 % of the coefficient left: the gyro truth is what the
    # measured (compensated) increments carry, 0.3 c_G f per axis (eq. 4.8 less the compensation), not c_G f
    from mwd import heading

    scn = replace(short_scenario, terms=("g_sensitivity",), g_compensation=heading.GCompensation(residual=0.3))
    res = scenarios.run(scn, "ekf", seed=9, shared=shared)
    k = np.array([100, 5000, 20000])
    bg, ba = montecarlo.true_biases(scn, shared, 9, res.measured, k)
    dt = shared.ideal.dt
    np.testing.assert_allclose(bg, (res.measured.imu.dtheta[k] - shared.ideal.dtheta[k]) / dt, rtol=1e-9, atol=1e-15)
    f = shared.ideal.dv[k] / dt
    np.testing.assert_allclose(bg, 0.3 * scn.model.gyro.g_sensitivity * f, rtol=1e-6, atol=1e-15)
    assert np.abs(bg).max() > 1e-7 and not ba.any()


def test_results_do_not_depend_on_the_number_of_workers(short_scenario):
    seeds = [11, 12, 13]
    one = montecarlo.run_draws(short_scenario, "ekf", seeds, workers=1)
    two = montecarlo.run_draws(short_scenario, "ekf", seeds, workers=2, local_first=False)
    for (ra, ea), (rb, eb), s in zip(one, two, seeds):
        assert ra["seed"] == rb["seed"] == s
        assert _science(ra).keys() == _science(rb).keys()
        for key, va in _science(ra).items():
            assert va == rb[key] or (va != va and rb[key] != rb[key]), key  # bit for bit (NaN where NaN)
        pd.testing.assert_frame_equal(ea, eb, check_exact=True)
        # every draw of `two` ran in a worker process (the first of `one` ran in this process, whose peak
        # is the whole test session's): a worker stays under 1.5 GB
        assert 0 < rb["peak_memory_mb"] < 1500


def _scenario_file(tmp_path, speed=0.2):
    plan = tmp_path / "plan.yaml"
    plan.write_text("name: short\ntype: build-hold\nunits: m\nsurface_lat: 51.2123\nsurface_lon: -114.0248\n"
                    "surface_elevation: 1119\nkop_tvd: 20\nbuild_rate: 8.4\ntarget_tvd: 220\ntarget_north: -80\n"
                    "target_east: -60\n")
    f = tmp_path / f"short_{speed}.yaml"
    f.write_text(f"name: short\nplan: {plan}\nseed: 1\nschedule: {{speed_mps: {speed}, stop_s: 120, initial_s: 300}}\n"
                 "sensors: {preset: thesis_table_5_1}\n")
    return f


def test_a_job_saves_each_draw_and_resumes(tmp_path, short_scenario):
    out = tmp_path / "mc"
    draws, epochs = montecarlo.run_job(short_scenario, "ekf", 2, out, first_seed=4, workers=1)
    assert list(draws.seed) == [4, 5]
    man = json.loads((out / "manifest.json").read_text())
    assert man["scenario_hash"] == montecarlo.scenario_hash(short_scenario) and man["filter"] == "ekf"
    assert man["package_version"]
    # the tables read as Parquet datasets; a hidden partial file (an interrupted write) is never read
    (out / "draws" / ".draw_0000000099.parquet.123.tmp").write_bytes(b"partial")
    assert list(pd.read_parquet(out / "draws").sort_values("seed").seed) == [4, 5]
    # an interrupted job lost draw 5: --resume runs it (and 6) again and nothing else
    os.remove(out / "draws" / "draw_0000000005.parquet")
    seen = []
    draws2, epochs2 = montecarlo.run_job(short_scenario, "ekf", 3, out, first_seed=4, workers=1, resume=True,
                                         progress=lambda i, n: seen.append((i, n)))
    assert seen == [(1, 3), (2, 3), (3, 3)]
    assert list(draws2.seed) == [4, 5, 6]
    assert not list((out / "draws").glob(".*.tmp"))  # the half-written part is cleared on resuming
    pd.testing.assert_frame_equal(draws2.drop(columns=list(montecarlo.MACHINE_COLUMNS)).iloc[:2],
                                  draws.drop(columns=list(montecarlo.MACHINE_COLUMNS)), check_exact=True)
    pd.testing.assert_frame_equal(epochs2[epochs2.seed < 6].reset_index(drop=True), epochs, check_exact=True)
    text = montecarlo.summary_text(draws2, epochs2, short_scenario, "ekf")
    assert "covariance not positive definite in 0 of 3 draws" in text and "heading" in text
    # without --resume a folder with results is refused, and so is one of another scenario or filter
    with pytest.raises(ValueError, match="already holds 3 draws.*--resume"):
        montecarlo.run_job(short_scenario, "ekf", 3, out, first_seed=4)
    with pytest.raises(ValueError, match="another filter"):
        montecarlo.run_job(short_scenario, "ukf", 1, out, resume=True)
    other = replace(short_scenario, alignment_s=30.0)
    with pytest.raises(ValueError, match="another scenario"):
        montecarlo.run_job(other, "ekf", 1, out, resume=True)


def test_a_diverged_draw_is_counted_with_time_and_update(short_scenario, shared):
    scn = replace(short_scenario, filter=replace(short_scenario.filter, p0=(float("nan"),) + (0.1,) * 14))
    row, epochs = montecarlo.draw(scn, "ekf", 3, shared)
    assert not row["positive_definite"] and epochs.empty
    assert "not positive definite at t = 61.00 s after zupt" in row["divergence"]
    text = montecarlo.summary_text(pd.DataFrame([row]), epochs, scn, "ekf")
    assert "covariance not positive definite in 1 of 1 draws" in text and "seed 3: covariance" in text


def _cli(capsys, *args):
    status = cli.main(["montecarlo", *map(str, args)])
    cap = capsys.readouterr()
    return status, cap.out, cap.err


def test_command_runs_and_prints_the_summary(tmp_path, capsys):
    f = _scenario_file(tmp_path)
    status, out, err = _cli(capsys, f, "--runs", 1, "--filter", "ekf", "--first-seed", 7, "--out", tmp_path / "o")
    assert status == 0, err
    assert "short (EKF): 1 draws, seeds 7-7" in out and "5%" in out and "95%" in out
    assert "Average NEES" in out and "NIS of each update kind" in out
    assert "covariance not positive definite in 0 of 1 draws" in out
    assert (tmp_path / "o" / "draws" / "draw_0000000007.parquet").is_file()


@pytest.mark.parametrize("args, message", [
    (("--runs", 0), "--runs: 0 must be at least 1"),
    (("--runs", 2, "--first-seed", -3), "--first-seed: -3 must be a non-negative integer"),
    (("--runs", 2, "--first-seed", "1.5"), "--first-seed: invalid _seed_number value|'1.5' is not a whole number"),
    (("--runs", 2, "--workers", 0), "--workers: 0 must be at least 1"),
    (("--runs", 2, "--scheduler", "tcp://127.0.0.1:9", "--timeout", 1), "--scheduler: cannot reach tcp://127.0.0.1:9"),
])
def test_command_bad_input_is_one_line_and_status_2(tmp_path, capsys, args, message):
    import re

    f = _scenario_file(tmp_path)
    out = tmp_path / "o"
    try:
        status, _, err = _cli(capsys, f, *args, "--out", out)
    except SystemExit as exc:  # argparse's own errors
        status, err = exc.code, capsys.readouterr().err
    assert status == 2
    assert err.count("\n") == 1 and re.search(message, err), err
    assert not (out / "draws").exists() or not any((out / "draws").iterdir())


def test_command_refuses_another_scenarios_folder(tmp_path, capsys):
    out = tmp_path / "o"
    status, _, err = _cli(capsys, _scenario_file(tmp_path), "--runs", 1, "--filter", "ekf", "--out", out)
    assert status == 0, err
    status, _, err = _cli(capsys, _scenario_file(tmp_path, speed=0.25), "--runs", 1, "--filter", "ekf", "--out", out,
                          "--resume")
    assert status == 2 and err.count("\n") == 1
    assert "holds the results of another scenario" in err


def test_the_nis_verdict_of_each_kind_says_which_way_it_fails(short_scenario, one_draw):
    row, epochs = one_draw
    rows = dict(row)
    # NIS sums made to sit inside, above and below the bounds of their kind (chi-square, Bar-Shalom et al.
    # 2001 eq. 5.4.2-7: 1,000 three-row updates average within 3 +- 0.34 at 95 %)
    rows.update(nis_sum_velocity=3.0 * 1000, nis_count_velocity=1000, nis_sum_cupt=4.0 * 1000, nis_count_cupt=1000,
                nis_sum_zupt=2.0 * 1000, nis_count_zupt=1000)
    text = montecarlo.summary_text(pd.DataFrame([rows]), epochs, short_scenario, "ekf")
    table = {ln.split()[0]: ln.split() for ln in text.splitlines() if ln.split() and ln.split()[0] in
             ("velocity", "cupt", "zupt")}
    assert table["velocity"][-2] == "inside" and table["cupt"][-2] == "overconfident"
    assert table["zupt"][-2] == "overcautious"
    assert montecarlo.nis_word(3.0, 2.7, 3.3) == "inside"
