"""What chapter 7 measures its goals with (mwd.survey_mode): the paired sigma ratio and its bootstrap
interval, the budget rows on their own seeds, and the split of a run's position RMS into its outages,
drilling and stops; and the cached smoother runs of the outage cases rerun bit for bit."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from mwd import metrics, scenarios, survey_mode


def test_sigma_ratio_of_a_scaled_copy_is_exact():
    rng = np.random.default_rng(1)
    a = rng.normal(size=200)
    r, lo, hi = survey_mode.sigma_ratio(0.5 * a, a)
    assert r == pytest.approx(0.5, rel=1e-12) and lo == pytest.approx(0.5, rel=1e-12)
    assert hi == pytest.approx(0.5, rel=1e-12)
    with pytest.raises(ValueError, match="paired"):
        survey_mode.sigma_ratio(a, a[:10])


def test_sigma_ratio_interval_covers_the_true_ratio():
    # independent normal draws with sigma 1 and 2: the 95 % interval of the ratio holds 0.5 in about
    # 95 % of 200 experiments (the binomial 95 % interval of 200 Bernoulli(0.95) draws is 92-98 %)
    rng = np.random.default_rng(2)
    hits = 0
    for _ in range(200):
        x, y = rng.normal(0, 1, 100), rng.normal(0, 2, 100)
        _, lo, hi = survey_mode.sigma_ratio(x, y, n_boot=400, seed=int(rng.integers(1 << 30)))
        hits += lo <= 0.5 <= hi
    assert 0.88 <= hits / 200 <= 0.99


def _draws(seeds, scale, rng):
    rows = []
    for s in seeds:
        row = {"seed": s}
        for m in ("stations", "forward"):
            e = scale * rng.normal(size=3)
            row.update({f"{m}_err_n": e[0], f"{m}_err_e": e[1], f"{m}_err_v": e[2],
                        f"{m}_inc_td": np.pi / 2, f"{m}_azi_td": 0.0})
        rows.append(row)
    return pd.DataFrame(rows)


def test_budget_rows_use_the_seeds_each_run_shares_with_the_full_one():
    rng = np.random.default_rng(3)
    full = _draws(range(1, 101), 1.0, rng)
    off = {"declination": _draws(range(1, 11), 1.0, rng)}
    sens = _draws(range(1, 101), 1.0, rng)
    b = survey_mode.budget_table(full, off, sens)
    assert b.draws.to_dict() == {"all shared terms": 100, "without declination": 10, "sensors only": 100}
    # horizontal hole to the north: lateral is East, TVD the vertical error
    e = full.forward_err_e.to_numpy()
    assert b.lateral["all shared terms"] == pytest.approx(np.std(e, ddof=1))
    d = full.forward_err_v.to_numpy()[:10] - off["declination"].forward_err_v.to_numpy()
    assert b.tvd_share["without declination"] == pytest.approx(np.std(d, ddof=1))
    assert np.isnan(b.lateral_share["sensors only"])
    # the same axes for two methods of the same draws
    np.testing.assert_allclose(survey_mode.axis_errors(full, "forward", "lateral"), e)
    np.testing.assert_allclose(survey_mode.axis_errors(full, "stations", "along"), full.stations_err_n)
    with pytest.raises(ValueError, match="axis"):
        survey_mode.axis_errors(full, "forward", "up")


def test_rms_parts_add_up_to_the_runs_mean_square(short_scenario):
    scn = replace(short_scenario, aiding=replace(short_scenario.aiding, outages=((700.0, 760.0),)))
    res = scenarios.run(scn, "ekf", smooth=True)
    row = survey_mode.rms_parts(res)
    assert sum(row[f"share_{p}"] for p in survey_mode.RUN_PARTS) == pytest.approx(1.0)
    assert row["share_outages"] == pytest.approx(60 / row["epochs"], abs=1e-9)
    for sol, err in (("forward", res.errors), ("smoothed", res.smoothed_errors)):
        rms = metrics.rms(err)
        for col, ax in (("lat_m", "north"), ("lon_m", "east"), ("height_m", "height")):
            assert row[f"{sol}_{ax}"] == pytest.approx(float(rms[col]), rel=1e-12)
            parts = sum(row[f"{sol}_{ax}_ms_{p}"] for p in survey_mode.RUN_PARTS)
            assert parts == pytest.approx(row[f"{sol}_{ax}"] ** 2, rel=1e-12)
        assert row[f"{sol}_pos"] ** 2 == pytest.approx(sum(row[f"{sol}_{a}"] ** 2 for a in ("north", "east",
                                                                                           "height")))
    assert row["ratio_pos"] == pytest.approx(row["smoothed_pos"] / row["forward_pos"])
    with pytest.raises(ValueError, match="smooth=True"):
        survey_mode.rms_parts(scenarios.run(scn, "ekf"))


def test_cached_smoother_runs_rerun_bit_for_bit():
    rows, prov = survey_mode.read_smoother_results()
    assert prov["filter"] == "ekf" and set(rows.scenario) == set(survey_mode.SMOOTHER_CASES)
    assert rows.groupby("scenario").seed.nunique().min() >= 20
    scn = scenarios.load_scenario("case4")
    got = survey_mode.rms_parts(scenarios.run(scn, "ekf", seed=2, smooth=True))
    want = rows[(rows.scenario == "case4") & (rows.seed == 2)].iloc[0]
    for k, v in got.items():
        if isinstance(v, float):
            assert want[k] == pytest.approx(v, rel=1e-12, abs=1e-15), k  # the CSV's 17 digits
        else:
            assert want[k] == v, k
