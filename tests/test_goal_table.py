"""metrics.goal_table: the benchmark figures against the goals the issues set, and the committed records."""

import importlib.util
import json
from pathlib import Path

import pytest

from mwd import metrics

BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
RECORDS = BENCHMARKS / "records"


def _script(name):
    spec = importlib.util.spec_from_file_location(name, BENCHMARKS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _fig(key, value, goal, goal_is="max", unit="s"):
    return {"key": key, "label": key.replace("_", " "), "value": value, "unit": unit, "goal": goal,
            "goal_is": goal_is}


def test_met_and_missed_with_their_margins():
    table = metrics.goal_table([_fig("ukf", 9.59, 6.0), _fig("ekf", 1.1, 1.2), _fig("parts", 0.9, None),
                                _fig("ratio", 121.0, 80.0, "min", "x"), _fig("red", 290.0, 300.0, "min", "x")])
    assert list(table.index) == ["ukf", "ekf", "ratio", "red"]  # figures without a goal left out
    assert table.loc["ukf", "verdict"] == "missed by 3.59 s (60 %)"
    assert table.loc["ukf", "goal"] == "<= 6 s" and table.loc["ukf", "measured"] == "9.59 s"
    assert table.loc["ekf", "verdict"] == "met" and table.loc["ekf", "met"]
    assert table.loc["ratio", "goal"] == ">= 80x" and table.loc["ratio", "verdict"] == "met"
    assert table.loc["red", "verdict"] == "missed by 10x (3 %)" and not table.loc["red", "met"]


def test_a_goal_exactly_reached_is_met():
    table = metrics.goal_table([_fig("a", 6.0, 6.0), _fig("b", 80.0, 80.0, "min", "x")])
    assert table.met.all()


@pytest.mark.parametrize("bad, message", [
    ({"value": float("nan")}, "value nan is not a finite number"),
    ({"goal": "six"}, "goal 'six' is not a finite number"),
    ({"goal_is": "below"}, "goal_is 'below'"),
])
def test_bad_figures_name_the_source_the_figure_and_the_field(bad, message):
    fig = dict(_fig("case1_ukf_s", 9.59, 6.0), **bad)
    with pytest.raises(ValueError, match=f"bench.json: figure 'case1_ukf_s': {message}"):
        metrics.goal_table([fig], source="bench.json")
    missing = _fig("case1_ukf_s", 9.59, 6.0)
    del missing["unit"]
    with pytest.raises(ValueError, match="bench.json: figure 'case1_ukf_s': no 'unit'"):
        metrics.goal_table([missing], source="bench.json")


@pytest.mark.parametrize("name", ["bench_filters", "bench_cli"])
def test_the_committed_records_hold_the_goals_of_their_scripts(name):
    """Each record the book reads is a whole run of its script, with the goals the script sets today."""
    path = RECORDS / f"{name}.json"
    record = json.loads(path.read_text(encoding="utf-8"))
    assert record["script"] == f"{name}.py" and record["cpus"] >= 1 and record["commit"]
    goals = {f["key"]: f["goal"] for f in record["figures"] if f["goal"] is not None}
    metrics.goal_table(record["figures"], source=str(path))  # every figure well formed
    s = _script(name)
    if name == "bench_filters":
        want = {f"case1_{n}_s": g for n, g in s.GOAL_S.items()}
        want |= {"case1_filter_share": s.GOAL_SHARE, "memory_bytes_per_sample": s.GOAL_BYTES,
                 "ratio_ukf_same_fix": s.GOAL_RATIO["ukf"]}
        want |= {f"ratio_{n}_run_filter": g for n, g in s.GOAL_RATIO.items()}
    else:
        want = {"over_ukf_s": s.GOAL_OVER_S, "cold_ukf_s": s.GOAL_COLD_S}
    assert goals == want, f"{path}: rerun benchmarks/{name}.py --record"
