"""The schematic diagrams of chapters 1 and 2 draw what the package computes.

The diagrams find their directions geometrically (projections of the readings,
the borehole vectors of thesis eq. 3.9); these tests read the drawn artists back
and compare them with the package's survey (eqs. 1.1-1.3) and attitude, which
are computed by other code.
"""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mwd import attitude, magnetics, plots  # noqa: E402
from mwd.magnetics import MagneticField  # noqa: E402
from mwd.units import DEG  # noqa: E402

# a field like the thesis' site (dip about 73 deg), declination zero so that azimuths are magnetic
FIELD = MagneticField(declination=0.0, dip=73.0 * DEG, total=55000.0)


def _clockwise_from_top(ann):
    """Screen angle (rad, [0, 2 pi)) of an arrow from the centre, clockwise from 12 o'clock."""
    x, y = ann.xy
    return np.mod(np.arctan2(x, y), 2 * np.pi)


def _arrows(fig):
    return {t.get_gid(): t for t in fig.axes[0].texts if t.get_gid()}


def _angle_diff(a, b):
    return abs(np.angle(np.exp(1j * (a - b))))


@pytest.mark.parametrize("inc_deg, azi_deg, tf_deg", [(50, 208, 120), (10, 35, 300), (88, 270, 15)])
def test_drawn_gravity_toolface_is_the_survey_toolface(inc_deg, azi_deg, tf_deg):
    f_b, B_b = magnetics.sensor_readings(inc_deg * DEG, azi_deg * DEG, tf_deg * DEG, FIELD, 9.81)
    fig = plots.diagram_toolface(f_b, B_b)
    arrows = _arrows(fig)
    _, _, tf = magnetics.survey_from_readings(f_b, B_b)
    drawn = _clockwise_from_top(arrows["tool-mark"]) - _clockwise_from_top(arrows["high-side"])
    assert _angle_diff(drawn, tf) < 1e-9
    assert _angle_diff(fig.toolface["gravity"], tf) < 1e-9
    # body x is drawn 90 deg clockwise of the tool mark (x is the right side at toolface 0)
    assert _angle_diff(_clockwise_from_top(arrows["body-x"]) - _clockwise_from_top(arrows["tool-mark"]),
                       np.pi / 2) < 1e-9
    plt.close(fig)


def test_vertical_tool_draws_the_magnetic_toolface_of_the_zero_inclination_rule():
    """Vertical: no high side; the tool mark's angle from projected magnetic north is the package's toolface."""
    f_b, B_b = magnetics.sensor_readings(0.0, 0.0, 233 * DEG, FIELD, 9.81)
    fig = plots.diagram_toolface(f_b, B_b)
    arrows = _arrows(fig)
    assert "high-side" not in arrows and np.isnan(fig.toolface["gravity"])
    _, _, tf = magnetics.survey_from_readings(f_b, B_b)
    drawn = _clockwise_from_top(arrows["tool-mark"]) - _clockwise_from_top(arrows["magnetic-north"])
    assert _angle_diff(drawn, tf) < 1e-9 and _angle_diff(tf, 233 * DEG) < 1e-9
    plt.close(fig)


def test_near_vertical_magnetic_toolface_is_azimuth_plus_toolface():
    """Near vertical the magnetic toolface tends to A_m + T, the drillers' rule for switching."""
    f_b, B_b = magnetics.sensor_readings(0.01 * DEG, 70 * DEG, 100 * DEG, FIELD, 9.81)
    fig = plots.diagram_toolface(f_b, B_b)
    assert _angle_diff(fig.toolface["magnetic"], 170 * DEG) < 1e-5
    plt.close(fig)


def test_toolface_diagram_rejects_bad_shapes():
    with pytest.raises(ValueError, match="f_b"):
        plots.diagram_toolface(np.zeros(2), np.zeros(3))


@pytest.mark.parametrize("inc_deg, azi_deg, tf_deg", [(55, 45, 40), (90, 208.2, 120), (5, 300, 270)])
def test_drawn_body_axes_are_the_columns_of_C_bn(inc_deg, azi_deg, tf_deg):
    fig = plots.diagram_frames(inc_deg * DEG, azi_deg * DEG, tf_deg * DEG)
    lines = {ln.get_gid(): ln for ln in fig.axes[0].lines if ln.get_gid()}
    C_bn = attitude.C_bn_from_inc_azi_tf(inc_deg * DEG, azi_deg * DEG, tf_deg * DEG)
    for j, name in enumerate("xyz"):
        xs, ys, zs = lines[f"body-{name}"].get_data_3d()
        drawn = np.array([xs[1] - xs[0], ys[1] - ys[0], zs[1] - zs[0]])
        assert np.allclose(drawn / np.linalg.norm(drawn), C_bn[:, j], atol=1e-12), name
    # the high side is drawn upward and normal to the tool axis
    xs, ys, zs = lines["high-side"].get_data_3d()
    h = np.array([xs[1] - xs[0], ys[1] - ys[0], zs[1] - zs[0]])
    assert abs(h @ C_bn[:, 1]) < 1e-12 and h[2] >= 0
    plt.close(fig)


def test_frames_diagram_rejects_a_vertical_tool():
    with pytest.raises(ValueError, match="inc"):
        plots.diagram_frames(0.0, 0.0, 0.0)
