"""Tests of mwd.reference: the thesis' tables in data/reference/ read as printed, and the
data files built on them (sensor preset, well plan, scenarios) agree with them.

Source of the spot values: the thesis' Tables 3-1, 5-1 to 5-8, read off the thesis text
(each value below was checked against it, not against the CSV files).
"""

import numpy as np
import pytest
import yaml

from mwd import metrics, paths, plan_file, reference, scenarios
from mwd.units import DEG


@pytest.mark.parametrize("name", reference.TABLES)
def test_every_table_reads_and_states_its_provenance(name):
    t = reference.thesis_table(name)
    assert len(t) > 0 and t.notna().all().all()
    head = reference.provenance(name)
    assert head.startswith(f"Thesis Table {name},") and "section" in head and "Transcribed" in head


def test_spot_values_as_printed():
    t31 = reference.thesis_table("3-1")
    assert t31.loc["tangential", "tvd_ft"] == 1628.61 and t31.loc["tangential", "north_diff_ft"] == 43.09
    assert t31.loc["mercury", "north_ft"] == 954.89 and t31.loc["mercury", "north_diff_ft"] == 0.04
    t51 = reference.thesis_table("5-1")
    assert t51.loc[("gyro", "white_noise"), "value"] == 1.5 and t51.loc[("accel", "white_noise"), "value"] == 60
    assert reference.thesis_table("5-3").loc["md", "sigma"] == 0.2
    assert reference.thesis_table("5-4").loc["target_tvd", "value"] == 607.06
    assert reference.thesis_table("5-5").loc[6, "start_s"] == 11000
    assert reference.thesis_table("5-6").loc[1, "end_s"] == 1260
    u, k = reference.thesis_table("5-7"), reference.thesis_table("5-8")
    assert u.loc["Case 5", "toolface_deg"] == 2.07 and u.loc["Case 3", "ve_mps"] == 0.016
    assert k.loc["Case 2", "height_m"] == 1.53 and k.loc["Case 5", "inclination_deg"] == 0.87


@pytest.mark.parametrize("name", ["5-9", "3_1", 5.7, None])
def test_unknown_table_is_a_value_error(name):
    with pytest.raises(ValueError, match="thesis table"):
        reference.table_path(name)


def test_metrics_thesis_table_is_table_5_7_and_5_8():
    u = metrics.thesis_table("ukf")
    assert list(u.columns) == list(metrics.RMS_COLUMNS) and list(u.index) == [f"Case {i}" for i in range(1, 6)]
    np.testing.assert_array_equal(u.to_numpy(), reference.thesis_table("5-7")[list(metrics.RMS_COLUMNS)].to_numpy())
    np.testing.assert_array_equal(metrics.thesis_table("ekf").to_numpy(),
                                  reference.thesis_table("5-8")[list(metrics.RMS_COLUMNS)].to_numpy())
    with pytest.raises(ValueError, match="'pf'"):
        metrics.thesis_table("pf")


def test_preset_writes_table_5_1():
    with open(paths.data_path("presets/thesis_table_5_1.yaml"), encoding="utf-8") as fh:
        preset = yaml.safe_load(fh)
    for (sensor, term), row in reference.thesis_table("5-1").iterrows():
        assert preset[sensor][term] == f"{row.value:g} {row.unit}", (sensor, term)


@pytest.mark.parametrize("case", ["case1", "case2", "case3", "case4", "case5"])
def test_scenarios_use_tables_5_2_5_3_5_5_5_6(case):
    s = scenarios.load_scenario(case)
    acc = reference.thesis_table("5-3").sigma
    assert s.aiding.md_sigma == acc["md"] and s.aiding.zupt_sigma == acc["zupt"]
    assert s.aiding.heading_sigma == pytest.approx(acc["heading"] * DEG, rel=1e-15)
    init = reference.thesis_table("5-2")[["x", "y", "z"]]
    np.testing.assert_array_equal(s.position_error, init.loc["position_error"].to_numpy())
    np.testing.assert_array_equal(s.velocity_error, init.loc["velocity_error"].to_numpy())
    table = {"case2": "5-5", "case4": "5-6"}.get(case)
    outages = [] if table is None else reference.thesis_table(table)[["start_s", "end_s"]].to_numpy().tolist()
    assert [list(w) for w in s.aiding.outages] == outages


def test_plan_keeps_table_5_4s_surface_and_depths():
    t = reference.thesis_table("5-4").value
    w = plan_file.load_plan(paths.data_path("thesis_table_5_4.yaml"))
    assert w.surface.lat == pytest.approx(t["surface_lat"] * DEG, abs=1e-15)
    assert w.surface.lon == pytest.approx(t["surface_lon"] * DEG, abs=1e-15)
    assert w.surface.h == t["surface_height"]
    assert w.survey_m().positions()[-1, 2] == pytest.approx(t["target_tvd"], abs=1e-6)
