"""Tests of the chapter 5 case figures of mwd.plots: every panel draws the frame's own column, each
line set has its legend, no stage of the platform diagram names a module that does not exist."""

import importlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from mwd import metrics, plots  # noqa: E402
from mwd.units import HOUR  # noqa: E402


@pytest.fixture
def errors():
    rng = np.random.default_rng(11)
    t = np.arange(0.0, 7200.0, 10.0)
    return pd.DataFrame({"t_s": t, **{c: rng.normal(0.0, 1.0, t.size) for c in metrics.RMS_COLUMNS}})


@pytest.fixture
def frame(errors):
    rng = np.random.default_rng(12)
    out = {"t_s": errors.t_s.to_numpy()}
    for c in metrics.RMS_COLUMNS:
        ref = np.cumsum(rng.normal(0.0, 1.0, len(errors)))
        out[c + "_est"] = ref + errors[c].to_numpy()
        out[c + "_ref"] = ref
    out["azimuth_deg_ref"][:5] = np.nan  # undefined in the vertical
    return pd.DataFrame(out)


def test_error_grid_draws_each_column_in_its_own_panel(errors):
    fig = plots.error_grid(errors, "t", outages=[(100.0, 160.0)])
    axs = np.array(fig.axes).reshape(3, 3)
    for i, row in enumerate(plots._GRID):
        for j, (col, name, _) in enumerate(row):
            (line,) = axs[i, j].get_lines()
            np.testing.assert_array_equal(line.get_ydata(), errors[col].to_numpy())
            np.testing.assert_allclose(line.get_xdata(), errors.t_s / HOUR)
            assert [x.get_text() for x in axs[i, j].get_legend().get_texts()] == [f"{name} error"]
    plt.close(fig)


def test_error_grid_zoom_and_rows(errors):
    fig = plots.error_grid(errors, zoom=(600.0, 1200.0), rows=(0,))
    assert len(fig.axes) == 3
    x = fig.axes[0].get_lines()[0].get_xdata()
    assert x.min() >= 600.0 and x.max() <= 1200.0  # seconds inside the window
    assert fig.axes[0].get_xlabel() == "time (s)"
    plt.close(fig)
    with pytest.raises(ValueError, match="rows"):
        plots.error_grid(errors, rows=(3,))


def test_result_grid_estimate_and_reference(frame):
    fig = plots.result_grid(frame, filter_name="EKF")
    axs = np.array(fig.axes).reshape(3, 3)
    for i, row in enumerate(plots._GRID):
        for j, (col, _, _) in enumerate(row):
            ax = axs[i, j]
            est, ref = ax.get_lines()
            np.testing.assert_array_equal(ref.get_ydata(), frame[col + "_ref"].to_numpy())
            expected = np.where(np.isfinite(frame[col + "_ref"]), frame[col + "_est"], np.nan)
            np.testing.assert_array_equal(est.get_ydata(), expected)
            assert [x.get_text() for x in ax.get_legend().get_texts()] == ["EKF", "reference"]
    assert axs[0, 2].yaxis_inverted() and not axs[0, 0].yaxis_inverted()  # TVD down
    assert np.isnan(axs[2, 2].get_lines()[0].get_ydata()[:5]).all()
    plt.close(fig)


def test_path_window(frame):
    fig = plots.path_window_figure(frame, t_center=3600.0, half_width=5.0)
    plan, window, section = fig.axes
    assert window.get_xlim() == (-5.0, 5.0) and window.get_ylim() == (-5.0, 5.0)
    k = int(np.argmin(np.abs(frame.t_s - 3600.0)))
    ref_line, est_pts = window.get_lines()
    e = frame.lon_m_est.to_numpy() - frame.lon_m_ref[k]
    n = frame.lat_m_est.to_numpy() - frame.lat_m_ref[k]
    inside = (np.abs(e) <= 5.0) & (np.abs(n) <= 5.0)
    np.testing.assert_allclose(est_pts.get_xdata(), e[inside])
    np.testing.assert_allclose(est_pts.get_ydata(), n[inside])
    for ax in fig.axes:
        assert "reference" in [x.get_text() for x in ax.get_legend().get_texts()]
    assert section.yaxis_inverted()
    plt.close(fig)
    with pytest.raises(ValueError, match="half_width"):
        plots.path_window_figure(frame, half_width=0.0)


def test_diagram_platform_names_real_modules():
    fig = plots.diagram_platform()
    ax = fig.axes[0]
    texts = [t.get_text() for t in ax.texts]
    modules = [m for _, _, mods, _ in plots._PLATFORM_BOXES for m in mods.split("\n")]
    for m in modules:
        assert m in "\n".join(texts)
        importlib.import_module(m)  # each stage names a module of the package
    arrows = [c for c in ax.get_children() if c.get_gid() and "->" in str(c.get_gid())]
    assert len(arrows) == len(plots._PLATFORM_ARROWS)
    keys = {k for k, _, _, _ in plots._PLATFORM_BOXES}
    assert all(a in keys and b in keys for a, b, _ in plots._PLATFORM_ARROWS)
    boxes = {p.get_gid() for p in ax.patches}
    assert boxes == keys
    plt.close(fig)


def test_angle_line_deg_breaks_the_line_where_the_angle_wraps():
    a = np.radians([350.0, 355.0, 361.0, 10.0, -5.0, -60.0])
    out = plots.angle_line_deg(a)
    np.testing.assert_allclose(out[[0, 1, 3, 5]], [350.0, 355.0, 10.0, 300.0])
    assert np.isnan(out[2]) and np.isnan(out[4])  # 355 -> 1 and 10 -> 355 wrap
