"""Error-free IMU and magnetometer data from a reference trajectory (thesis §3.4-3.5, §5.2.2).

Two generators:

* :func:`ideal_imu` inverts the strapdown mechanization of
  :mod:`mwd.strapdown` step by step (thesis eqs. 3.16-3.21 in discrete
  form): the gyro increment is the body rotation over a sample, less the
  navigation frame's rotation (Earth rate plus transport rate), less the
  coning term; the accelerometer increment is the velocity change less
  Coriolis and gravity, resolved in body axes, less the rotation and sculling
  terms. The forward mechanization fed with these increments reproduces the
  reference to rounding, which is the point: any error seen later comes from
  the sensor models, not from the generator.
* :func:`line_arc_rates`, the thesis' alternative of §3.5 (eqs. 3.22-3.27)
  for wells made of straight lines and build/drop arcs in one vertical plane:
  on an arc of radius ``R`` the tool turns at ``v / R`` about its right-side
  axis (eq. 3.22) and feels the centripetal acceleration ``v^2 / R`` toward
  the high side (eq. 3.23); velocity is resolved from the trajectory frame
  (eq. 3.27), and gyro and accelerometer rates follow from eqs. 3.16 and
  3.20-3.21 in continuous form.

Increments are per sample: ``dtheta[k]`` and ``dv[k]`` cover the interval
from ``t[k]`` to ``t[k + 1]`` of the reference (rad and m/s, body axes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from . import attitude, earth, magnetics
from ._kernels.imu import inverse_mechanization, nav_to_body
from .kinematics import DrillingSchedule, Reference, motion_profile
from .survey import Survey
from .units import wrap_pi

#: columns of :meth:`IMUData.to_frame`, units in the names
IMU_COLUMNS = ("t_s", "dtheta_x_rad", "dtheta_y_rad", "dtheta_z_rad", "dv_x_mps", "dv_y_mps", "dv_z_mps")


@dataclass
class IMUData:
    """Gyro and accelerometer increments in body axes.

    Attributes
    ----------
    t : (n,) end time of each sample interval (s)
    dtheta : (n, 3) angle increments (rad)
    dv : (n, 3) velocity increments (m/s)
    dt : sample interval (s)
    """

    t: np.ndarray
    dtheta: np.ndarray
    dv: np.ndarray
    dt: float

    def __len__(self):
        return self.t.size

    @property
    def omega_ib_b(self):
        """Mean angular rate over each interval (rad/s), ``(n, 3)``."""
        return self.dtheta / self.dt

    @property
    def f_b(self):
        """Mean specific force over each interval (m/s^2), ``(n, 3)``."""
        return self.dv / self.dt

    def to_frame(self) -> pd.DataFrame:
        """The samples as a DataFrame with the columns :data:`IMU_COLUMNS` (SI units)."""
        return pd.DataFrame(np.column_stack([self.t, self.dtheta, self.dv]), columns=list(IMU_COLUMNS))


def ideal_imu(ref: Reference) -> IMUData:
    """Error-free increments that reproduce ``ref`` through :func:`mwd.strapdown.mechanize`."""
    dtheta, dv = inverse_mechanization(ref.lat, ref.lon, ref.h, ref.v_n, ref.q_bn, ref.dt)
    return IMUData(ref.t[1:], dtheta, dv, ref.dt)  # a view: the times are the reference's


def with_constant_bias(data: IMUData, gyro_bias=(0.0, 0.0, 0.0), accel_bias=(0.0, 0.0, 0.0)) -> IMUData:
    """The increments of ``data`` plus constant biases: ``dtheta + b_g dt`` and ``dv + b_a dt``.

    The simplest sensor error, for experiments with one error at a time (the
    full error models are :func:`mwd.sensors.corrupt`'s).

    Parameters
    ----------
    data : IMUData
        Increments to add the biases to (not changed).
    gyro_bias : (3,) array_like
        Gyro bias in body axes (rad/s).
    accel_bias : (3,) array_like
        Accelerometer bias in body axes (m/s^2).

    Returns
    -------
    IMUData
        New increments on the same times.

    Raises
    ------
    ValueError
        If a bias is not three finite numbers.
    """
    biases = []
    for name, b in (("gyro_bias", gyro_bias), ("accel_bias", accel_bias)):
        b = np.asarray(b, dtype=float)
        if b.shape != (3,) or not np.all(np.isfinite(b)):
            raise ValueError(f"{name}: must be three finite numbers (body x, y, z), got {b.tolist()!r}")
        biases.append(b)
    return IMUData(data.t, data.dtheta + biases[0] * data.dt, data.dv + biases[1] * data.dt, data.dt)


def ideal_magnetometer(ref: Reference, date, md_step: float = 100.0) -> np.ndarray:
    """Error-free magnetometer readings (nT) in body axes at every reference sample, ``(n, 3)``.

    The IGRF-14 field (:mod:`mwd.magnetics`) is evaluated at the reference
    positions every ``md_step`` metres of MD (and at both ends) and
    interpolated linearly in MD in between: the main field's gradient is a few
    tens of nT per km, so over 100 m the field changes by a few nT and the
    linear interpolation errs by far less.
    """
    md_knots = np.unique(np.append(np.arange(ref.md[0], ref.md[-1], md_step), ref.md[-1]))
    k = np.clip(np.searchsorted(ref.md, md_knots), 0, len(ref) - 1)
    at = ref.at(k)  # the knots' samples alone (a lean reference computes them without the rest)
    b_knots = earth.enu_from_nev(magnetics.igrf_nev(at.lat, at.lon, at.h, date))
    if md_knots.size == 1:
        b_n = np.repeat(b_knots, len(ref), axis=0)
    else:
        b_n = np.empty((len(ref), 3))
        for j in range(3):
            b_n[:, j] = np.interp(ref.md, at.md, b_knots[:, j])
    return nav_to_body(ref.q_bn, b_n)


def _planar_arcs(survey_m: Survey):
    """Signed curvature (1/m) of each course of a well in one vertical plane; ValueError otherwise."""
    azi_horiz = survey_m.azi[survey_m.inc > 1e-9]
    if azi_horiz.size and np.ptp(wrap_pi(azi_horiz - azi_horiz[0])) > 1e-9:
        raise ValueError("well: the line/arc method needs a well in one vertical plane "
                         "(straight lines and build or drop arcs at constant azimuth)")
    return np.diff(survey_m.inc) / np.diff(survey_m.md)


def line_arc_rates(survey_m: Survey, schedule: DrillingSchedule, origin, t):
    """Gyro and accelerometer rates by the line/arc method (thesis §3.5, eqs. 3.22-3.27).

    Parameters
    ----------
    survey_m : Survey
        A well of lines and arcs in one vertical plane, in metres.
    schedule : DrillingSchedule
    origin : SurfaceLocation
    t : (n,) times (s) at which to evaluate

    Returns
    -------
    omega_ib_b, f_b : (n, 3)
        Angular rate (rad/s) and specific force (m/s^2) in body axes.
    """
    kappa = _planar_arcs(survey_m)
    prof = motion_profile(survey_m.md[0], survey_m.md[-1], schedule)
    md, v, a, _ = prof.evaluate(np.asarray(t, dtype=float))
    md = np.clip(md, survey_m.md[0], survey_m.md[-1])
    k = np.clip(np.searchsorted(survey_m.md, md, side="right") - 1, 0, survey_m.md.size - 2)
    inc, azi, pos, _ = survey_m.at(md)
    tf = schedule.initial_toolface + schedule.toolface_rate * (md - survey_m.md[0]) / schedule.speed
    # trajectory-frame kinematics: on an arc of radius R = 1/|kappa| the
    # inclination changes at v / R (eq. 3.22) and the centripetal
    # acceleration v^2 / R points to the high side for a build, the low side
    # for a drop (eq. 3.23)
    inc_rate = kappa[k] * v
    tf_rate = schedule.toolface_rate * v / schedule.speed
    ct, st = np.cos(tf), np.sin(tf)
    omega_wb_b = np.column_stack([inc_rate * ct, tf_rate, inc_rate * st])  # body x, y, z
    t_w, h_w, _ = attitude.borehole_frame_nev(inc, azi)
    a_w = a[:, None] * t_w + (v * v * kappa[k])[:, None] * h_w  # along-hole + centripetal (NEV)
    v_w = v[:, None] * t_w
    # into the local ENU frame (eq. 3.27 and the tangent-plane rotation)
    lat, lon, h = earth.geodetic_from_local(pos, origin)
    R = earth.C_en(lat, lon) @ earth.C_en(origin.lat, origin.lon).T
    C_bn = R @ attitude.C_bn_from_inc_azi_tf(inc, azi, tf)
    v_n = np.einsum("nij,nj->ni", R, earth.enu_from_nev(v_w))
    a_n = np.einsum("nij,nj->ni", R, earth.enu_from_nev(a_w))
    w_ie = earth.earth_rate_n(lat)
    # eq. 3.21 in an Earth-fixed frame: f = a + 2 w_ie x v - g
    f_n = a_n + 2.0 * np.cross(w_ie, v_n) - earth.gravity_n(lat, h)
    C_nb = np.swapaxes(C_bn, -1, -2)
    f_b = np.einsum("nij,nj->ni", C_nb, f_n)
    # eq. 3.16: the tangent frame is Earth-fixed, so w_ib = C_nb w_ie + w_wb
    omega_ib_b = np.einsum("nij,nj->ni", C_nb, w_ie) + omega_wb_b
    return omega_ib_b, f_b
