"""Well planning: Type 1, 2 and 3 designs and general segment plans (thesis section 3.3.2).

A plan is a short list of *key points* (surface, kick-off, end of build,
drop-off, end of drop, target) joined by courses that are each exactly one
minimum-curvature course: a straight hold, or one circular arc of constant
curvature and toolface. The key points therefore make a :class:`mwd.survey.Survey`
whose minimum-curvature interpolation (thesis eqs. 3.11-3.13) *is* the plan,
with no approximation anywhere between stations.

Designs
-------
``build-hold``        Type 1, slant well (thesis Fig. 3-8): vertical to the
                      kick-off point (KOP), one build arc of radius ``R1`` to
                      the hold inclination, straight hold into the target.
``build-hold-drop``   Type 2, S-well (thesis Fig. 3-9): build ``R1``, hold,
                      drop ``R2`` to a final inclination, optionally a final
                      hold; either target-driven, or designed to a given hold
                      inclination and drop-start TVD (how thesis Table 5-4
                      specifies its well).
``deep-build``        Type 3: a deep KOP and either a build-hold at a given
                      rate, or one arc straight from the KOP into the target.
``segments``          the general well of thesis Fig. 3-10: holds and
                      constant-toolface arcs applied from the surface.

The target-driven designs are solved in the vertical plane through the
target's bearing. Radii follow thesis eqs. 3.14-3.15,
``R = (course length) / (rate in rad per course)``, e.g. ``R = 5400 / (pi q)``
metres for ``q`` in deg/30 m.

Units
-----
Lengths are in the plan's unit (``"m"`` or ``"ft"``, as in :mod:`mwd.survey`),
angles are radians and curvatures are radii; only the plan files
(:mod:`mwd.plan_file`, the YAML edge), :func:`radius_from_dls`,
:func:`dls_from_radius` and the listings speak degrees and deg/30 m or
deg/100 ft. The well frame is North, East, TVD (down) with the origin at the
wellhead (the surface location): the first station is MD 0, TVD 0, N = E = 0.

Errors
------
A plan that cannot be met raises :class:`ValueError` whose message names the
field or constraint and says by how much it fails, e.g.
``"target: 35.2 m inside the build circle of radius 204.6 m"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from .attitude import VERTICAL_EPS, borehole_frame_nev
from .earth import SurfaceLocation
from .survey import LISTING_COLUMNS, Survey, direction_nev, dogleg, inc_azi_from_direction, listing_grid
from .units import DEG, DLS_COURSE_LENGTH, LENGTH_UNIT, check_length_units, wrap_2pi

#: names of key points, in drilling order
POINT_NAMES = ("KOP", "EOB", "DOP", "EOD", "TD")
#: columns of :meth:`PlannedWell.listing`
PLAN_LISTING_COLUMNS = LISTING_COLUMNS + ("Point",)

#: relative tolerance on lengths below which a course is treated as zero-length
_LENGTH_TOL = 1e-9
#: tolerance (rad) when comparing design angles with limits
_ANGLE_TOL = 1e-12


# --------------------------------------------------------------------------
# rates and radii (the degree edge)
# --------------------------------------------------------------------------

def radius_from_dls(dls_deg, units="m"):
    """Radius of curvature of a constant-rate arc, thesis eqs. 3.14-3.15.

    ``R = C / (q pi / 180)`` with ``C`` the DLS course length (30 m or 100 ft),
    so ``R = 5400 / (pi q)`` m for ``q`` in deg/30 m.

    Parameters
    ----------
    dls_deg : float
        Dogleg severity ``q`` in deg/30 m (``units="m"``) or deg/100 ft (``"ft"``).
    units : {"m", "ft"}
        Length unit of the result.

    Returns
    -------
    float
        Radius in ``units``.
    """
    check_length_units(units)
    return DLS_COURSE_LENGTH[units] / (float(dls_deg) * DEG)


def dls_from_radius(radius, units="m"):
    """Dogleg severity (deg/30 m or deg/100 ft) of an arc of ``radius`` (plan units).

    Inverse of :func:`radius_from_dls`: ``q = C / R`` in rad per course, in degrees.
    """
    check_length_units(units)
    return DLS_COURSE_LENGTH[units] / float(radius) / DEG


# --------------------------------------------------------------------------
# the plan
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Section:
    """One course of a plan: a straight hold or one circular arc.

    Attributes
    ----------
    kind : str
        ``"vertical"``, ``"hold"`` (straight), ``"build"``, ``"drop"`` or
        ``"turn"`` (an arc whose end inclination equals its start).
    md_start, md_end : float
        Measured depth of its ends (plan units).
    dogleg : float
        Total change of direction (rad); 0 for a straight course.
    toolface : float or None
        Constant gravity toolface of an arc (rad, clockwise from the high
        side, thesis eq. 3.9); None for a straight course and for an arc
        leaving a vertical hole, where the high side does not exist.
    azimuth : float or None
        For an arc leaving a vertical hole, the bearing it kicks off toward (rad).
    """

    kind: str
    md_start: float
    md_end: float
    dogleg: float = 0.0
    toolface: float | None = None
    azimuth: float | None = None

    @property
    def length(self) -> float:
        """Course length (plan units)."""
        return self.md_end - self.md_start

    @property
    def radius(self) -> float:
        """Radius of curvature (plan units); ``inf`` for a straight course."""
        return self.length / self.dogleg if self.dogleg > 0 else math.inf


@dataclass
class PlannedWell:
    """A planned well: its key points as a minimum-curvature :class:`~mwd.survey.Survey`.

    Attributes
    ----------
    survey : Survey
        Stations at the key points (plan units), tied on at the wellhead:
        MD 0, TVD 0, North = East = 0. Every course is one hold or one arc.
        Vertical stations above the KOP carry the build azimuth.
    points : dict
        Key point name (:data:`POINT_NAMES`) -> MD; only the points the
        design has.
    units : {"m", "ft"}
        Length unit of MD and positions; rates in deg/30 m or deg/100 ft.
    surface : SurfaceLocation or None
        Geodetic position of the wellhead, when the plan gives it.
    name : str
        Name of the plan.
    sections : list of Section
        The courses in drilling order.
    design : dict
        Derived design quantities (radii, hold inclination in rad, hold
        lengths, horizontal reach, bearing in rad, and ``*_dls_deg`` rates).
    target : array (3,) or None
        The design target (North, East, TVD) in plan units, if it has one.
    """

    survey: Survey
    points: dict
    units: str
    surface: SurfaceLocation | None = None
    name: str = "plan"
    sections: list = field(default_factory=list)
    design: dict = field(default_factory=dict)
    target: np.ndarray | None = None

    @property
    def td(self) -> float:
        """Measured depth at total depth (plan units)."""
        return float(self.survey.md[-1])

    def at(self, md):
        """Inclination, azimuth (rad), position ``(m, 3)`` (N, E, TVD) and DLS at ``md``.

        See :meth:`mwd.survey.Survey.at`.
        """
        return self.survey.at(md)

    def _dls_above(self, md):
        """DLS (deg/course) of the course ending at (or containing) each depth; 0 at the surface."""
        k = np.searchsorted(self.survey.md, md, side="left")
        return self.survey.dls()[np.clip(k, 0, self.survey.md.size - 1)]

    def listing(self, step=None):
        """Listing sampled every ``step`` from MD 0 to TD plus one row at each key point.

        Parameters
        ----------
        step : float, optional
            Sampling interval in plan units; default the DLS course length
            (30 m or 100 ft).

        Returns
        -------
        pandas.DataFrame
            Columns :data:`PLAN_LISTING_COLUMNS`: MD, Inc, Azi (deg), TVD,
            North, East (plan units), DLS (deg/30 m or deg/100 ft, of the
            course ending at the row, as drillers list it: 0 at the KOP,
            the build rate at the end of build) and Point (key point
            name(s), joined by "/" where two coincide, or "").
        """
        if step is None:
            step = DLS_COURSE_LENGTH[self.units]
        grid = listing_grid(0.0, self.td, step)
        md = np.unique(np.concatenate([grid, [self.td], list(self.points.values())]))
        inc, azi, pos, _ = self.survey.at(md)
        labels = []
        for s in md:
            labels.append("/".join(n for n in POINT_NAMES if n in self.points and self.points[n] == s))
        return pd.DataFrame(
            {"MD": md, "Inc": inc / DEG, "Azi": wrap_2pi(azi) / DEG, "TVD": pos[:, 2],
             "North": pos[:, 0], "East": pos[:, 1], "DLS": self._dls_above(md), "Point": labels},
            columns=list(PLAN_LISTING_COLUMNS),
        )

    def point_table(self):
        """The key points: a DataFrame indexed by name with MD, Inc, Azi (deg), TVD, North, East."""
        names = [n for n in POINT_NAMES if n in self.points]
        md = np.array([self.points[n] for n in names], dtype=float)
        inc, azi, pos, _ = self.survey.at(md)
        return pd.DataFrame({"MD": md, "Inc": inc / DEG, "Azi": azi / DEG, "TVD": pos[:, 2],
                             "North": pos[:, 0], "East": pos[:, 1]}, index=pd.Index(names, name="Point"))

    def survey_m(self) -> Survey:
        """The plan's survey in metres (MD and tie-on times 0.3048 for a feet plan)."""
        f = LENGTH_UNIT[self.units]
        return Survey(self.survey.md * f, self.survey.inc, self.survey.azi, "m",
                      tuple(f * v for v in self.survey.tie_on))


class _Builder:
    """Accumulates stations and sections; zero-length courses are dropped."""

    def __init__(self, units):
        self.units = units
        self.md = [0.0]
        self.inc = [0.0]
        self.azi = [0.0]
        self.sections = []
        self.points = {}

    @property
    def here(self):
        return self.md[-1], self.inc[-1], self.azi[-1]

    def _zero(self, length):
        return abs(length) <= _LENGTH_TOL * max(1.0, abs(self.md[-1]))

    def straight(self, length):
        if self._zero(length):
            return
        md0, inc0, azi0 = self.here
        self.md.append(md0 + length)
        self.inc.append(inc0)
        self.azi.append(azi0)
        kind = "vertical" if math.sin(inc0) < VERTICAL_EPS else "hold"
        self.sections.append(Section(kind, md0, md0 + length))

    def arc(self, length, beta, inc1, azi1, toolface=None, azimuth=None):
        if self._zero(length):
            return
        md0, inc0, _ = self.here
        d = inc1 - inc0
        kind = "build" if d > _ANGLE_TOL else "drop" if d < -_ANGLE_TOL else "turn"
        self.md.append(md0 + length)
        self.inc.append(inc1)
        self.azi.append(azi1)
        self.sections.append(Section(kind, md0, md0 + length, float(beta),
                                     None if toolface is None else float(wrap_2pi(toolface)),
                                     None if azimuth is None else float(wrap_2pi(azimuth))))

    def mark(self, name):
        self.points[name] = self.md[-1]

    def finish(self, name, surface, design, target=None):
        inc = np.array(self.inc)
        azi = wrap_2pi(np.array(self.azi))
        # vertical stations take the azimuth of the arc that leaves them (the
        # kick-off bearing), else that of the station above: the attitude is
        # then continuous at the KOP; at zero inclination the dogleg does not
        # depend on azimuth, so positions are unchanged.
        vertical = np.sin(inc) < VERTICAL_EPS
        i = 0
        n = inc.size
        while i < n:
            if not vertical[i]:
                i += 1
                continue
            j = i
            while j + 1 < n and vertical[j + 1]:
                j += 1
            if j + 1 < n:
                azi[i:j + 1] = azi[j + 1]
            elif i > 0:
                azi[i:j + 1] = azi[i - 1]
            i = j + 1
        survey = Survey(np.array(self.md), inc, azi, self.units, tie_on=(0.0, 0.0, 0.0))
        return PlannedWell(survey, dict(self.points), self.units, surface, name, list(self.sections), design,
                           None if target is None else np.asarray(target, dtype=float))


# --------------------------------------------------------------------------
# argument checks shared by the design functions
# --------------------------------------------------------------------------

def _finite(name, value):
    v = float(value)
    if not np.isfinite(v):
        raise ValueError(f"{name}: must be a finite number, got {value!r}")
    return v


def _positive(name, value):
    v = _finite(name, value)
    if v <= 0:
        raise ValueError(f"{name}: must be positive, got {value!r}")
    return v


def _nonnegative(name, value):
    v = _finite(name, value)
    if v < 0:
        raise ValueError(f"{name}: must not be negative, got {value!r}")
    return v


def _check_max_inclination(max_inclination):
    m = _finite("max_inclination", max_inclination)
    if not 0 < m <= math.pi + _ANGLE_TOL:
        raise ValueError(f"max_inclination: {m / DEG:g} deg is outside (0, 180] deg")
    return m


def _check_inclination_limit(what, inc, max_inclination):
    if inc > max_inclination + _ANGLE_TOL:
        raise ValueError(f"{what} {inc / DEG:.1f} deg exceeds max_inclination {max_inclination / DEG:g} deg "
                         f"by {(inc - max_inclination) / DEG:.1f} deg")


def _kop_target(kop_tvd, target_tvd, units):
    kop = _nonnegative("kop_tvd", kop_tvd)
    tvd = _positive("target_tvd", target_tvd)
    if kop >= tvd:
        raise ValueError(f"kop_tvd: the KOP at TVD {kop:.2f} {units} is not above target_tvd {tvd:.2f} {units} "
                         f"(below it by {kop - tvd:.2f} {units})")
    return kop, tvd


def _reach(target_north, target_east, units):
    n = _finite("target_north", target_north)
    e = _finite("target_east", target_east)
    H = math.hypot(n, e)
    if H <= _LENGTH_TOL * max(1.0, abs(n), abs(e)):
        raise ValueError(f"target: horizontal displacement {H:g} {units}: the target is straight below the "
                         f"wellhead, a vertical well needs no directional design")
    return H, wrap_2pi(math.atan2(e, n))


# --------------------------------------------------------------------------
# Type 1: build and hold
# --------------------------------------------------------------------------

def _build_hold_solution(H, Dv, R, units):
    """Hold inclination and hold length of a build-hold from vertical.

    Build circle centre at ``(R, 0)`` from the KOP (horizontal, down); the
    hold is the tangent from the target to it, thesis Fig. 3-8:
    ``theta = atan2(H - R, Dv) + asin(R / rho)``,
    ``L = sqrt(rho^2 - R^2)`` with ``rho = sqrt((H - R)^2 + Dv^2)``.
    """
    rho = math.hypot(H - R, Dv)
    if rho < R:
        raise ValueError(f"target: {R - rho:.1f} {units} inside the build circle of radius {R:.1f} {units} "
                         f"(build_rate too high, or KOP too deep, for a {H:.1f} {units} reach)")
    theta = math.atan2(H - R, Dv) + math.asin(min(1.0, R / rho))
    return theta, math.sqrt(max(rho * rho - R * R, 0.0))


def design_build_hold(kop_tvd, target_tvd, target_north, target_east, build_radius, units="m",
                      max_inclination=math.pi / 2, name="build-hold", surface=None, kind="build-hold"):
    """Type 1 (slant) well: vertical to the KOP, build, hold into the target (thesis 3.3.2.1).

    With ``H`` the target's horizontal displacement, ``Dv`` its TVD below the
    KOP and ``R1`` the build radius (eq. 3.14), the hold inclination and
    length are ``theta = atan2(H - R1, Dv) + asin(R1 / rho)`` and
    ``L = sqrt(rho^2 - R1^2)``, ``rho = sqrt((H - R1)^2 + Dv^2)``
    (Bourgoyne et al. 1991, sec. 8.1.1, in the tangent-to-circle form of
    thesis Fig. 3-8).

    Parameters
    ----------
    kop_tvd : float
        TVD (= MD) of the kick-off point, plan units.
    target_tvd, target_north, target_east : float
        Target position relative to the wellhead, plan units.
    build_radius : float
        Build radius ``R1`` (plan units); see :func:`radius_from_dls`.
    units : {"m", "ft"}
    max_inclination : float
        Largest allowed inclination (rad).
    name : str
    surface : SurfaceLocation, optional
    kind : str
        Stored in ``design["type"]`` (``"deep-build"`` reuses this design).

    Returns
    -------
    PlannedWell
        Points KOP, EOB, TD.

    Raises
    ------
    ValueError
        Target inside the build circle, KOP not above the target, hold
        inclination above ``max_inclination``, non-finite or non-positive input.
    """
    check_length_units(units)
    kop, tvd = _kop_target(kop_tvd, target_tvd, units)
    R = _positive("build_radius", build_radius)
    max_inc = _check_max_inclination(max_inclination)
    H, A = _reach(target_north, target_east, units)
    theta, L = _build_hold_solution(H, tvd - kop, R, units)
    _check_inclination_limit("hold inclination", theta, max_inc)
    b = _Builder(units)
    b.straight(kop)
    b.mark("KOP")
    b.arc(R * theta, theta, theta, A, azimuth=A)
    b.mark("EOB")
    b.straight(L)
    b.mark("TD")
    design = {"type": kind, "build_radius": R, "build_dls_deg": dls_from_radius(R, units), "hold_inclination": theta,
              "hold_length": L, "horizontal_displacement": H, "azimuth": A}
    return b.finish(name, surface, design, (target_north, target_east, tvd))


# --------------------------------------------------------------------------
# Type 2: build, hold and drop
# --------------------------------------------------------------------------

def design_build_hold_drop(kop_tvd, target_tvd, target_north, target_east, build_radius, drop_radius,
                           final_inclination, drop_end_tvd=None, units="m", max_inclination=math.pi / 2,
                           name="build-hold-drop", surface=None):
    """Type 2 (S) well to a target: build ``R1``, hold, drop ``R2`` to ``theta_f`` (thesis 3.3.2.2).

    In the vertical plane of the target bearing, with the target at
    horizontal ``H`` and ``Dv`` below the KOP, the end point of
    build-hold-drop is
    ``H = R1 (1 - cos t) + L sin t + R2 (cos tf - cos t)`` and
    ``Dv = R1 sin t + L cos t + R2 (sin t - sin tf)``. With
    ``H' = H - R1 - R2 cos tf``, ``D' = Dv + R2 sin tf`` (the vector between
    the two circle centres) and ``Rs = R1 + R2`` this is
    ``L sin t - Rs cos t = H'``, ``L cos t + Rs sin t = D'``, so
    ``L = sqrt(H'^2 + D'^2 - Rs^2)`` and
    ``t = atan2(H', D') + asin(Rs / sqrt(H'^2 + D'^2))``: the hold is the
    inner tangent of the two circles of thesis Fig. 3-9 (eq. 3.15 for the radii).

    With ``drop_end_tvd`` the drop ends there and a final hold at ``tf`` of
    ``L2 = (target_tvd - drop_end_tvd) / cos tf`` reaches the target; the
    construction above is then aimed at the target moved back by
    ``L2 (sin tf, cos tf)``.

    Parameters
    ----------
    kop_tvd, target_tvd, target_north, target_east : float
        Plan units, relative to the wellhead.
    build_radius, drop_radius : float
        ``R1`` and ``R2`` (plan units).
    final_inclination : float
        Inclination at the end of the drop ``tf`` (rad).
    drop_end_tvd : float, optional
        TVD of the end of the drop (plan units); default: the drop ends at
        the target.
    units, max_inclination, name, surface
        As :func:`design_build_hold`.

    Returns
    -------
    PlannedWell
        Points KOP, EOB, DOP, EOD, TD.

    Raises
    ------
    ValueError
        The two circles overlap (no tangent hold), the hold inclination is
        below the final inclination (the drop cannot reach it), it exceeds
        ``max_inclination``, the KOP is not above the target, and bad input.
    """
    check_length_units(units)
    kop, tvd = _kop_target(kop_tvd, target_tvd, units)
    R1 = _positive("build_radius", build_radius)
    R2 = _positive("drop_radius", drop_radius)
    thf = _finite("final_inclination", final_inclination)
    if not 0 <= thf < math.pi:
        raise ValueError(f"final_inclination: {thf / DEG:g} deg is outside [0, 180) deg")
    max_inc = _check_max_inclination(max_inclination)
    H, A = _reach(target_north, target_east, units)
    H_eff, tvd_eff, L2 = H, tvd, 0.0
    if drop_end_tvd is not None:
        z2 = _finite("drop_end_tvd", drop_end_tvd)
        if z2 > tvd:
            raise ValueError(f"drop_end_tvd: {z2:.2f} {units} is below target_tvd {tvd:.2f} {units} "
                             f"by {z2 - tvd:.2f} {units}")
        if z2 <= kop:
            raise ValueError(f"drop_end_tvd: {z2:.2f} {units} is not below the KOP at TVD {kop:.2f} {units} "
                             f"(above it by {kop - z2:.2f} {units})")
        if math.cos(thf) <= 1e-12:
            raise ValueError(f"final_inclination: a final hold from drop_end_tvd down to target_tvd needs a final "
                             f"inclination below 90 deg, got {thf / DEG:g} deg")
        L2 = (tvd - z2) / math.cos(thf)
        H_eff, tvd_eff = H - L2 * math.sin(thf), z2
        if H_eff <= 0:
            raise ValueError(f"drop_end_tvd: the final hold at {thf / DEG:g} deg from TVD {z2:.2f} {units} covers "
                             f"{L2 * math.sin(thf):.1f} {units} horizontally, more than the target's "
                             f"{H:.1f} {units} reach by {-H_eff:.1f} {units}")
    Dv = tvd_eff - kop
    Hp = H_eff - R1 - R2 * math.cos(thf)
    Dp = Dv + R2 * math.sin(thf)
    Rs = R1 + R2
    d = math.hypot(Hp, Dp)
    if d < Rs:
        raise ValueError(f"target: the build and drop circles (radii {R1:.1f} and {R2:.1f} {units}) have centres "
                         f"{d:.1f} {units} apart, {Rs - d:.1f} {units} less than R1 + R2 = {Rs:.1f} {units}: "
                         f"no hold can join them (rates too low or target too close)")
    theta = math.atan2(Hp, Dp) + math.asin(min(1.0, Rs / d))
    L = math.sqrt(max(d * d - Rs * Rs, 0.0))
    if theta < thf + _ANGLE_TOL:
        raise ValueError(f"final_inclination: the hold inclination {theta / DEG:.2f} deg is below final_inclination "
                         f"{thf / DEG:g} deg by {(thf - theta) / DEG:.2f} deg: a drop cannot reach the final "
                         f"inclination before the target")
    _check_inclination_limit("hold inclination", theta, max_inc)
    b = _Builder(units)
    b.straight(kop)
    b.mark("KOP")
    b.arc(R1 * theta, theta, theta, A, azimuth=A)
    b.mark("EOB")
    b.straight(L)
    b.mark("DOP")
    b.arc(R2 * (theta - thf), theta - thf, thf, A, toolface=math.pi)
    b.mark("EOD")
    b.straight(L2)
    b.mark("TD")
    design = {"type": "build-hold-drop", "build_radius": R1, "drop_radius": R2,
              "build_dls_deg": dls_from_radius(R1, units), "drop_dls_deg": dls_from_radius(R2, units),
              "hold_inclination": theta, "final_inclination": thf, "hold_length": L, "final_hold_length": L2,
              "horizontal_displacement": H, "azimuth": A}
    return b.finish(name, surface, design, (target_north, target_east, tvd))


def design_build_hold_drop_to_inclination(kop_tvd, azimuth, build_radius, hold_inclination, drop_start_tvd,
                                          drop_radius, final_inclination, target_tvd, units="m",
                                          max_inclination=math.pi / 2, name="build-hold-drop", surface=None):
    """Type 2 (S) well designed to a given hold inclination and drop-start TVD (thesis Table 5-4).

    Build at ``R1`` from the KOP to ``theta`` (end of build at TVD
    ``kop + R1 sin theta``, departure ``R1 (1 - cos theta)``), hold until
    ``drop_start_tvd`` (length ``(drop_start_tvd - TVD_EOB) / cos theta``),
    drop at ``R2`` to ``tf`` (TVD gain ``R2 (sin theta - sin tf)``), then hold
    at ``tf`` down to ``target_tvd``. The reach follows from the geometry.

    Parameters
    ----------
    kop_tvd : float
        Plan units.
    azimuth : float
        Direction of the well (rad).
    build_radius, drop_radius : float
        ``R1``, ``R2`` (plan units).
    hold_inclination, final_inclination : float
        ``theta`` and ``tf`` (rad), ``0 <= tf < theta < 90 deg``.
    drop_start_tvd, target_tvd : float
        Plan units.
    units, max_inclination, name, surface
        As :func:`design_build_hold`.

    Returns
    -------
    PlannedWell
        Points KOP, EOB, DOP, EOD, TD.

    Raises
    ------
    ValueError
        Build ending below ``drop_start_tvd``, drop ending below
        ``target_tvd``, ``final_inclination`` not below the hold inclination,
        hold inclination over ``max_inclination``, and bad input; each
        message says by how much.
    """
    check_length_units(units)
    kop, tvd = _kop_target(kop_tvd, target_tvd, units)
    A = wrap_2pi(_finite("azimuth", azimuth))
    R1 = _positive("build_radius", build_radius)
    R2 = _positive("drop_radius", drop_radius)
    theta = _positive("hold_inclination", hold_inclination)
    thf = _nonnegative("final_inclination", final_inclination)
    z_dop = _finite("drop_start_tvd", drop_start_tvd)
    max_inc = _check_max_inclination(max_inclination)
    _check_inclination_limit("hold inclination", theta, max_inc)
    if theta >= math.pi / 2:
        raise ValueError(f"hold_inclination: {theta / DEG:g} deg must be below 90 deg to hold down to "
                         f"drop_start_tvd")
    if thf >= theta - _ANGLE_TOL:
        raise ValueError(f"final_inclination: {thf / DEG:g} deg is not below the hold inclination "
                         f"{theta / DEG:g} deg (by {(thf - theta) / DEG:g} deg): a drop cannot reach it")
    if z_dop < kop:
        raise ValueError(f"drop_start_tvd: {z_dop:.2f} {units} is above the KOP at TVD {kop:.2f} {units} "
                         f"by {kop - z_dop:.2f} {units}")
    z_eob = kop + R1 * math.sin(theta)
    if z_eob > z_dop * (1 + _LENGTH_TOL):
        raise ValueError(f"drop_start_tvd: the build to {theta / DEG:g} deg at radius {R1:.1f} {units} "
                         f"({dls_from_radius(R1, units):.3g} deg/{DLS_COURSE_LENGTH[units]:g} {units}) ends at "
                         f"TVD {z_eob:.2f} {units}, {z_eob - z_dop:.2f} {units} below drop_start_tvd "
                         f"{z_dop:.2f} {units}: the hold would have negative length")
    L = max(z_dop - z_eob, 0.0) / math.cos(theta)
    z_eod = z_dop + R2 * (math.sin(theta) - math.sin(thf))
    if z_eod > tvd * (1 + _LENGTH_TOL):
        raise ValueError(f"target_tvd: the drop from {theta / DEG:g} to {thf / DEG:g} deg at radius {R2:.1f} {units} "
                         f"ends at TVD {z_eod:.2f} {units}, {z_eod - tvd:.2f} {units} below target_tvd "
                         f"{tvd:.2f} {units}: the drop cannot reach the final inclination before the target")
    L2 = max(tvd - z_eod, 0.0) / math.cos(thf)
    b = _Builder(units)
    b.straight(kop)
    b.mark("KOP")
    b.arc(R1 * theta, theta, theta, A, azimuth=A)
    b.mark("EOB")
    b.straight(L)
    b.mark("DOP")
    b.arc(R2 * (theta - thf), theta - thf, thf, A, toolface=math.pi)
    b.mark("EOD")
    b.straight(L2)
    b.mark("TD")
    H = (R1 * (1 - math.cos(theta)) + L * math.sin(theta) + R2 * (math.cos(thf) - math.cos(theta))
         + L2 * math.sin(thf))
    design = {"type": "build-hold-drop", "build_radius": R1, "drop_radius": R2,
              "build_dls_deg": dls_from_radius(R1, units), "drop_dls_deg": dls_from_radius(R2, units),
              "hold_inclination": theta, "final_inclination": thf, "hold_length": L, "final_hold_length": L2,
              "horizontal_displacement": H, "azimuth": A}
    return b.finish(name, surface, design, (H * math.cos(A), H * math.sin(A), tvd))


# --------------------------------------------------------------------------
# Type 3: deep build
# --------------------------------------------------------------------------

def design_deep_build(kop_tvd, target_tvd, target_north, target_east, build_radius=None, units="m",
                      max_inclination=math.pi / 2, name="deep-build", surface=None):
    """Type 3 well: a deep KOP, then a build-hold or one arc straight into the target.

    With ``build_radius`` this is :func:`design_build_hold`. Without it the
    single arc tangent to the vertical at the KOP and passing through the
    target has ``(H - R)^2 + Dv^2 = R^2``, i.e. ``R = (H^2 + Dv^2) / (2 H)``,
    and reaches the target at inclination ``theta`` with
    ``cos theta = (R - H) / R``, ``sin theta = Dv / R``; its rate is
    reported in ``design["build_dls_deg"]``.

    Parameters
    ----------
    kop_tvd, target_tvd, target_north, target_east : float
        Plan units, relative to the wellhead.
    build_radius : float, optional
        Build radius (plan units).
    units, max_inclination, name, surface
        As :func:`design_build_hold`.

    Returns
    -------
    PlannedWell
        Points KOP, TD (and EOB with a build radius).
    """
    if build_radius is not None:
        return design_build_hold(kop_tvd, target_tvd, target_north, target_east, build_radius, units,
                                 max_inclination, name, surface, kind="deep-build")
    check_length_units(units)
    kop, tvd = _kop_target(kop_tvd, target_tvd, units)
    max_inc = _check_max_inclination(max_inclination)
    H, A = _reach(target_north, target_east, units)
    Dv = tvd - kop
    R = (H * H + Dv * Dv) / (2 * H)
    theta = math.atan2(Dv, R - H)
    _check_inclination_limit("final inclination", theta, max_inc)
    b = _Builder(units)
    b.straight(kop)
    b.mark("KOP")
    b.arc(R * theta, theta, theta, A, azimuth=A)
    b.mark("TD")
    design = {"type": "deep-build", "build_radius": R, "build_dls_deg": dls_from_radius(R, units),
              "final_inclination": theta, "horizontal_displacement": H, "azimuth": A}
    return b.finish(name, surface, design, (target_north, target_east, tvd))


# --------------------------------------------------------------------------
# general segments (thesis Fig. 3-10)
# --------------------------------------------------------------------------

@dataclass(frozen=True)
class Hold:
    """A straight course of ``length`` (plan units) along the current direction."""

    length: float


@dataclass(frozen=True)
class Arc:
    """A constant-curvature, constant-toolface arc.

    ``t(s) = cos(s/R) t0 + sin(s/R) n0`` with ``n0 = cos T h + sin T r``
    (``h``, ``r`` high and right side at the start, thesis eq. 3.9). Give
    ``radius`` and one of

    * ``toolface`` (rad) and ``to_inclination`` (rad) or ``length``;
    * ``azimuth`` (rad, the bearing it kicks off toward) and
      ``to_inclination`` or ``length``, when the arc starts from vertical,
      where the high side and the toolface do not exist;
    * ``to_inclination`` and ``to_azimuth`` (rad): the end direction; the
      toolface follows and the length is the dogleg times ``radius``.
    """

    radius: float
    toolface: float | None = None
    azimuth: float | None = None
    to_inclination: float | None = None
    length: float | None = None
    to_azimuth: float | None = None


def _inc_range_on_arc(t0z, n0z, u1):
    """Smallest and largest inclination (rad) on ``u in [0, u1]`` of ``cos I = t0z cos u + n0z sin u``."""
    amp = math.hypot(t0z, n0z)
    phi = math.atan2(n0z, t0z)
    cands = [0.0, u1]
    for c in (phi, phi + math.pi):
        c %= 2 * math.pi
        if c <= u1:
            cands.append(c)
    cosI = [max(-1.0, min(1.0, amp * math.cos(u - phi))) for u in cands]
    return math.acos(max(cosI)), math.acos(min(cosI))


def _solve_to_inclination(t0z, n0z, inc1):
    """Smallest ``u in (0, pi)`` with ``t0z cos u + n0z sin u = cos inc1``, or None."""
    amp = math.hypot(t0z, n0z)
    c = math.cos(inc1)
    if amp == 0 or abs(c) > amp * (1 + 1e-15):
        return None
    phi = math.atan2(n0z, t0z)
    delta = math.acos(max(-1.0, min(1.0, c / amp)))
    best = None
    for k in (-1, 0, 1, 2):
        for u in (phi + delta + 2 * math.pi * k, phi - delta + 2 * math.pi * k):
            if 1e-12 < u < math.pi - 1e-9 and (best is None or u < best):
                best = u
    return best


def _segment_arc(b, seg, where, max_inc):
    """Append one arc to builder ``b``; return nothing."""
    md0, inc0, azi0 = b.here
    R = _positive(f"{where}: radius", seg.radius)
    t0, h, r = borehole_frame_nev(inc0, azi0)
    vertical = math.sin(inc0) < VERTICAL_EPS
    toolface = None
    kick_azi = None
    if seg.to_azimuth is not None:
        if seg.to_inclination is None:
            raise ValueError(f"{where}: to_azimuth needs to_inclination")
        for key in ("toolface", "azimuth", "length"):
            if getattr(seg, key) is not None:
                raise ValueError(f"{where}: {key}: not used with to_inclination and to_azimuth (the toolface and "
                                 f"length follow from the two directions)")
        inc1 = _finite(f"{where}: to_inclination", seg.to_inclination)
        azi1 = wrap_2pi(_finite(f"{where}: to_azimuth", seg.to_azimuth))
        if not 0 <= inc1 <= math.pi:
            raise ValueError(f"{where}: to_inclination {inc1 / DEG:g} deg is outside [0, 180] deg")
        beta = float(dogleg(inc0, azi0, inc1, azi1))
        if beta < 1e-12:
            raise ValueError(f"{where}: to_inclination and to_azimuth equal the start direction "
                             f"(dogleg {beta / DEG:g} deg): use a hold")
        if beta > math.pi - 1e-9:
            raise ValueError(f"{where}: the end direction is opposite the start direction (dogleg 180 deg)")
        t1 = direction_nev(inc1, azi1)
        n0 = (t1 - math.cos(beta) * t0) / math.sin(beta)
        if vertical:
            kick_azi = azi1
        else:
            toolface = math.atan2(float(n0 @ r), float(n0 @ h))
        u = beta
        lo, hi = _inc_range_on_arc(float(t0[2]), float(n0[2]), u)
        if inc1 == 0:
            azi1 = azi0
    else:
        if vertical:
            if seg.toolface is not None:
                raise ValueError(f"{where}: the arc starts from vertical (inclination {inc0 / DEG:g} deg), where "
                                 f"the high side and toolface do not exist: give azimuth (the bearing it kicks "
                                 f"off toward) instead of toolface")
            if seg.azimuth is None:
                raise ValueError(f"{where}: an arc from vertical needs azimuth (the bearing it kicks off toward)")
            kick_azi = wrap_2pi(_finite(f"{where}: azimuth", seg.azimuth))
            n0 = np.array([math.cos(kick_azi), math.sin(kick_azi), 0.0])
        else:
            if seg.azimuth is not None:
                raise ValueError(f"{where}: azimuth is only for an arc leaving a vertical hole; here the "
                                 f"inclination is {inc0 / DEG:.3g} deg: give toolface")
            if seg.toolface is None:
                raise ValueError(f"{where}: missing toolface")
            toolface = _finite(f"{where}: toolface", seg.toolface)
            n0 = math.cos(toolface) * h + math.sin(toolface) * r
        if (seg.length is None) == (seg.to_inclination is None):
            raise ValueError(f"{where}: give exactly one of length and to_inclination")
        tf_text = (f"toolface {toolface / DEG % 360:g} deg" if toolface is not None
                   else f"kick-off azimuth {kick_azi / DEG:g} deg")
        if seg.length is not None:
            length = _positive(f"{where}: length", seg.length)
            u = length / R
            if u >= math.pi - 1e-9:
                raise ValueError(f"{where}: length {length:g} at radius {R:.1f} turns {u / DEG:.1f} deg; one arc "
                                 f"must turn less than 180 deg (by {(u - math.pi) / DEG + 1e-7:.1f} deg too much)")
            t1 = math.cos(u) * t0 + math.sin(u) * n0
            inc1, azi1 = (float(v) for v in inc_azi_from_direction(t1, azi_if_vertical=azi0))
        else:
            inc1 = _finite(f"{where}: to_inclination", seg.to_inclination)
            if not 0 <= inc1 <= math.pi:
                raise ValueError(f"{where}: to_inclination {inc1 / DEG:g} deg is outside [0, 180] deg")
            u = _solve_to_inclination(float(t0[2]), float(n0[2]), inc1)
            if u is None:
                lo, hi = _inc_range_on_arc(float(t0[2]), float(n0[2]), math.pi)
                gap = min(abs(inc1 - lo), abs(inc1 - hi))
                raise ValueError(f"{where}: to_inclination {inc1 / DEG:g} deg cannot be reached with {tf_text} "
                                 f"from inclination {inc0 / DEG:g} deg: within half a turn this arc only reaches "
                                 f"inclinations {lo / DEG:.2f} to {hi / DEG:.2f} deg ({gap / DEG:.2f} deg short)")
            t1 = math.cos(u) * t0 + math.sin(u) * n0
            _, azi1 = (float(v) for v in inc_azi_from_direction(t1, azi_if_vertical=azi0))
        lo, hi = _inc_range_on_arc(float(t0[2]), float(n0[2]), u)
    _check_inclination_limit(f"{where}: inclination", max(hi, inc1), max_inc)
    b.arc(u * R, u, inc1, azi1, toolface=toolface, azimuth=kick_azi)


def design_segments(segments, units="m", max_inclination=math.pi / 2, name="segments", surface=None):
    """A general well (thesis Fig. 3-10): holds and constant-toolface arcs applied from the surface.

    The well starts vertical at the wellhead (MD 0). Each :class:`Hold`
    continues straight; each :class:`Arc` is one minimum-curvature course
    ``t(s) = cos(s/R) t0 + sin(s/R) n0``, ``n0 = cos T h + sin T r`` (thesis
    eq. 3.9, Sawaryn and Thorogood 2005). For ``to_inclination`` the
    smallest positive ``s`` at which ``cos I(s) = cos I0 cos(s/R) - cos T sin I0 sin(s/R)``
    equals ``cos I_target`` is taken.

    Key points: KOP at the start of the first arc, EOB at the end of the
    first arc if it builds, DOP and EOD at the ends of the last dropping
    arc after that, TD at the end.

    Parameters
    ----------
    segments : sequence of Hold or Arc
    units, max_inclination, name, surface
        As :func:`design_build_hold`.

    Returns
    -------
    PlannedWell
    """
    check_length_units(units)
    max_inc = _check_max_inclination(max_inclination)
    segments = list(segments)
    if not segments:
        raise ValueError("segments: the list is empty")
    b = _Builder(units)
    owner = []  # the segment label of each section
    for i, seg in enumerate(segments, start=1):
        if isinstance(seg, Hold):
            label = f"segments[{i}].hold"
            b.straight(_positive(label, seg.length))
        elif isinstance(seg, Arc):
            label = f"segments[{i}].arc"
            _segment_arc(b, seg, label, max_inc)
        else:
            raise ValueError(f"segments[{i}]: expected a Hold or an Arc, got {type(seg).__name__}")
        owner += [label] * (len(b.sections) - len(owner))
    arcs = [s for s in b.sections if s.dogleg > 0]
    if arcs:
        b.points["KOP"] = arcs[0].md_start
        if arcs[0].kind == "build":
            b.points["EOB"] = arcs[0].md_end
        drops = [s for s in arcs[1:] if s.kind == "drop"]
        if drops:
            b.points["DOP"], b.points["EOD"] = drops[-1].md_start, drops[-1].md_end
    b.mark("TD")
    well = b.finish(name, surface, {"type": "segments"})
    _check_below_wellhead(well, owner)
    return well


def _check_below_wellhead(well, owner):
    """ValueError naming the first section (label ``owner[k]``) whose path rises above the wellhead (TVD < 0).

    The TVD of an arc is smallest at an end or where the hole is horizontal:
    with ``t(u) = (sin(beta - u) t0 + sin(u) t1) / sin(beta)`` that is
    ``tan u = -sin(beta) t0z / (t1z - cos(beta) t0z)`` for ``u`` in ``(0, beta)``.
    """
    s = well.survey
    t = direction_nev(s.inc, s.azi)
    tol = _LENGTH_TOL * max(1.0, float(s.md[-1]))
    for k, sec in enumerate(well.sections):
        md = [sec.md_end]
        if sec.dogleg > 0:
            beta = sec.dogleg
            u = math.atan2(-math.sin(beta) * t[k, 2], t[k + 1, 2] - math.cos(beta) * t[k, 2]) % math.pi
            if 0 < u < beta:
                md.append(sec.md_start + u * sec.radius)
        _, _, p, _ = s.at(np.array(md))
        j = int(np.argmin(p[:, 2]))
        if p[j, 2] < -tol:
            raise ValueError(f"{owner[k]}: the well climbs above the wellhead, to TVD {p[j, 2]:.2f} {well.units} "
                             f"at MD {md[j]:.2f} {well.units}")
