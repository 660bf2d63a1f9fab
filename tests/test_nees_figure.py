"""The NEES figure draws the averages it is given against their bounds (chi-square bounds from scipy)."""

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from scipy.stats import chi2  # noqa: E402

from mwd import consistency, plots  # noqa: E402


def test_nees_figure_draws_the_average_and_counts_the_epochs_inside():
    rng = np.random.default_rng(3)
    runs, t = 20, np.arange(0.0, 7200.0, 10.0)
    rows = [{"seed": s, "t_s": tt, "position": rng.chisquare(3), "heading": 4.0 * rng.chisquare(1)}
            for s in range(runs) for tt in t]
    avg = consistency.average_nees(pd.DataFrame(rows), runs, {"position": 3, "heading": 1})
    assert avg["position_lo"].iloc[0] == chi2.ppf(0.025, 60) / 20
    fig = plots.nees_figure(avg, groups=("position", "heading"))
    ax_pos, ax_head = fig.axes
    line = ax_pos.get_lines()[0]
    np.testing.assert_array_equal(line.get_ydata(), avg["position"].to_numpy())
    inside = np.mean(avg["position_inside"])
    assert f"({100 * inside:.0f} % inside)" in ax_pos.get_legend().get_texts()[1].get_text()
    assert inside > 0.85 and np.mean(avg["heading_inside"]) < 0.05  # consistent vs four times too confident
