"""The well figures and survey diagrams of chapters 3 and 4 (mwd.plots).

The drawn geometry is checked against independent computations: welleng's
minimum-curvature interpolation (``welleng.utils.MinCurve``) for the plotted
well paths, the closed-form ratio factor RF = (2/beta) tan(beta/2)
(Sawaryn and Thorogood, SPE 84246, eq. 4) and the MCM course step for the
arc diagram, and the circle geometry of the tangent-line construction
(Bourgoyne et al. 1991, sec. 8.1.1) for the well types.
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from welleng.utils import MinCurve  # noqa: E402

import mwd  # noqa: E402
from mwd import plan_file, plots, survey  # noqa: E402
from mwd.units import DEG  # noqa: E402


def _line(ax, label):
    lines = [ln for ln in ax.get_lines() if ln.get_label() == label]
    assert len(lines) == 1, label
    return lines[0]


def _texts(ax):
    return [c for c in ax.get_children() if isinstance(c, matplotlib.text.Annotation)]


@pytest.fixture(scope="module")
def s_well():
    return plan_file.load_plan(mwd.data_path("thesis_table_5_4.yaml"))


@pytest.fixture(scope="module")
def segments_well():
    return plan_file.load_plan(mwd.data_path("example_segments.yaml"))


@pytest.mark.parametrize("which", ["s_well", "segments_well"])
def test_well_figure_section_is_welleng_path_projected(which, request):
    plan = request.getfixturevalue(which)
    fig = plots.well_figure({"w": plan}, n=200)
    ax_plan, ax_sec = fig.axes[:2]
    md = np.linspace(0.0, plan.td, 200)
    w = MinCurve(plan.survey.md, plan.survey.inc, plan.survey.azi)
    nev = w.interpolate(md)[:, [1, 0, 2]]  # welleng gives East, North, TVD
    az = plots.section_azimuth(plan)
    if which == "segments_well":  # no design bearing: the closure azimuth at TD
        assert np.isclose(az, np.arctan2(nev[-1, 1], nev[-1, 0]))
    else:
        assert np.isclose(az / DEG, 208.201, atol=1e-3)  # the bearing of data/thesis_table_5_4.yaml
    x, y = _line(ax_sec, "path").get_data()
    np.testing.assert_allclose(x, nev[:, 0] * np.cos(az) + nev[:, 1] * np.sin(az), atol=1e-6)
    np.testing.assert_allclose(y, nev[:, 2], atol=1e-6)
    x, y = _line(ax_plan, "path").get_data()
    np.testing.assert_allclose(np.column_stack([y, x]), nev[:, :2], atol=1e-6)
    # both views to equal scale, TVD down
    assert ax_plan.get_aspect() == 1.0 and ax_sec.get_aspect() == 1.0
    assert ax_sec.yaxis_inverted()
    plt.close(fig)


def test_well_figure_labels_every_key_point_without_overlap(s_well, segments_well):
    fig = plots.well_figure({"S": s_well, "general": segments_well})
    r = fig.canvas.get_renderer()
    for i, plan in enumerate((s_well, segments_well)):
        for ax in (fig.axes[i], fig.axes[2 + i]):  # plan view above its section
            labels = _texts(ax)
            assert sorted(t.get_text() for t in labels) == sorted(plan.points)
            boxes = [t.get_window_extent(r) for t in labels]
            for a in range(len(boxes)):
                for b in range(a + 1, len(boxes)):
                    assert not boxes[a].overlaps(boxes[b]), (labels[a].get_text(), labels[b].get_text())
    plt.close(fig)


@pytest.mark.parametrize("beta_deg", [10.0, 50.0, 120.0])
def test_min_curvature_diagram_ratio_factor_and_step(beta_deg):
    fig = plots.diagram_min_curvature(beta_deg=beta_deg, inc1_deg=20.0, course_length=1.0)
    ax = fig.axes[0]
    arc = np.column_stack(_line(ax, "arc").get_data())
    legs = np.column_stack(_line(ax, "tangent legs").get_data())
    arc_len = np.linalg.norm(np.diff(arc, axis=0), axis=1).sum()
    legs_len = np.linalg.norm(np.diff(legs, axis=0), axis=1).sum()
    assert np.isclose(arc_len, 1.0, rtol=1e-5)  # the drawn arc is one course length
    beta = beta_deg * DEG
    assert np.isclose(legs_len / arc_len, 2 / beta * np.tan(beta / 2), rtol=1e-5)
    assert np.isclose(legs_len / arc_len, survey.ratio_factor(beta), rtol=1e-5)
    # station 2 is where the MCM step of mwd.survey puts it (a pure build: North = horizontal)
    step = survey.course_displacements([0.0, 1.0], [20 * DEG, 20 * DEG + beta], [0.0, 0.0])[0]
    np.testing.assert_allclose(fig.mwd_stations[1] - fig.mwd_stations[0], step[[0, 2]], atol=1e-12)
    plt.close(fig)


def test_min_curvature_diagram_rejects_bad_dogleg():
    with pytest.raises(ValueError, match="beta_deg"):
        plots.diagram_min_curvature(beta_deg=0.0)


def test_well_types_diagram_construction():
    fig = plots.diagram_well_types()
    type1, type2, type3 = fig.mwd_plans
    assert set(type1.points) == {"KOP", "EOB", "TD"}
    assert set(type2.points) == {"KOP", "EOB", "DOP", "EOD", "TD"}
    assert set(type3.points) == {"KOP", "TD"}
    for ax, plan, centres in zip(fig.axes, fig.mwd_plans, fig.mwd_centres):
        pts = plan.point_table()
        x, y = _line(ax, "key points").get_data()
        np.testing.assert_allclose(x, pts.North)  # every target lies due north: section = North
        np.testing.assert_allclose(y, pts.TVD)
        arcs = [s for s in plan.sections if s.kind in ("build", "drop")]
        assert len(centres) == len(arcs)
        for c, sec in zip(centres, arcs):
            _, _, ends, _ = plan.at(np.array([sec.md_start, 0.5 * (sec.md_start + sec.md_end), sec.md_end]))
            d = np.hypot(ends[:, 0] - c[0], ends[:, 2] - c[1])
            np.testing.assert_allclose(d, sec.radius, rtol=1e-9)  # the drawn centre is the arc's
        # each well ends on the common target
        np.testing.assert_allclose(plan.survey.positions()[-1], [600.0, 0.0, 2000.0], atol=1e-6)
    # Type 1: the hold is the tangent from the build circle to the target (Bourgoyne's closed form)
    R, H, Dv = type1.design["build_radius"], 600.0, 1700.0
    rho = np.hypot(H - R, Dv)
    theta = np.arctan2(H - R, Dv) + np.arcsin(R / rho)
    assert np.isclose(type1.design["hold_inclination"], theta)
    plt.close(fig)


def test_imu_figure_draws_each_axis_with_its_legend():
    rng = np.random.default_rng(3)
    t = np.arange(50) * 0.5
    w, f = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    fig = plots.imu_figure({"run": (t, w, f)})
    assert len(fig.axes) == 6
    for k, ax in enumerate(fig.axes):
        (line,) = ax.get_lines()
        row, col = divmod(k, 2)
        name = "xyz"[row]
        assert ax.get_legend().get_texts()[0].get_text().startswith(name)
        data = w if col == 0 else f
        scale = 180 / np.pi if col == 0 else 1.0
        np.testing.assert_allclose(line.get_ydata(), data[:, row] * scale)
        np.testing.assert_allclose(line.get_xdata(), t / 3600)
    plt.close(fig)
    fig = plots.imu_figure({"a": (t, w, f), "b": (t[:20], w[:20], f[:20])}, gyro_scale=1.0)
    assert len(fig.axes) == 12
    (line,) = fig.axes[5 * 2 + 1].get_lines()  # row 5 (accelerometer z), column b
    np.testing.assert_allclose(line.get_ydata(), f[:20, 2])
    plt.close(fig)
