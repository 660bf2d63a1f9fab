"""Figures shared by the chapter 5 notebooks and ``python -m mwd simulate``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import earth
from .units import HOUR

_PANELS = (
    ("position error (m)", ("lat_m", "lon_m", "height_m"), ("north", "east", "height")),
    ("velocity error (m/s)", ("vn_mps", "ve_mps", "vd_mps"), ("north", "east", "down")),
    ("attitude error (deg)", ("inclination_deg", "toolface_deg", "azimuth_deg"),
     ("inclination", "toolface", "azimuth")),
)


def error_figure(errors, title="", outages=(), zoom=None):
    """Position, velocity and attitude errors against time (the thesis' Figs. 5-10, 5-12, 5-14).

    ``outages`` (start, end) windows are shaded; ``zoom`` (t0, t1) in seconds
    restricts the time axis (the thesis' "enlarged" views).
    """
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(3, 1, figsize=(10, 7.5), sharex=True)
    e = errors
    if zoom is not None:
        e = e[(e.t_s >= zoom[0]) & (e.t_s <= zoom[1])]
    t = e.t_s.to_numpy() / (HOUR if zoom is None else 1.0)
    for ax, (label, cols, names) in zip(axs, _PANELS):
        for c, n in zip(cols, names):
            ax.plot(t, e[c].to_numpy(), lw=0.7, label=n)
        for a, b in outages:
            if zoom is None or (b > zoom[0] and a < zoom[1]):
                s = HOUR if zoom is None else 1.0
                ax.axvspan(a / s, b / s, color="0.85", zorder=0)
        ax.set_ylabel(label)
        ax.legend(loc="upper right", fontsize=8, ncol=3)
        ax.grid(alpha=0.3)
    axs[-1].set_xlabel("time (h)" if zoom is None else "time (s)")
    if title:
        axs[0].set_title(title)
    fig.tight_layout()
    return fig


def trajectory_figure(res):
    """Estimated against reference path, plan and section views (the thesis' Figs. 5-9, 5-15)."""
    import matplotlib.pyplot as plt

    est = res.estimates
    pos = earth.local_from_geodetic(est.pos[:, 0], est.pos[:, 1], est.pos[:, 2], res.ref.origin)
    ref = res.ref.pos_w[:: max(1, len(res.ref) // 5000)]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    ax1.plot(ref[:, 1], ref[:, 0], lw=2, color="0.7", label="reference")
    ax1.plot(pos[:, 1], pos[:, 0], lw=0.8, label=res.filter_name.upper())
    ax1.set_xlabel("East (m)")
    ax1.set_ylabel("North (m)")
    ax1.set_aspect("equal", adjustable="datalim")
    ax1.legend()
    hd = np.hypot(ref[:, 0], ref[:, 1])
    ax2.plot(hd, ref[:, 2], lw=2, color="0.7")
    ax2.plot(np.hypot(pos[:, 0], pos[:, 1]), pos[:, 2], lw=0.8)
    ax2.invert_yaxis()
    ax2.set_xlabel("horizontal displacement (m)")
    ax2.set_ylabel("TVD (m)")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return fig


def save_result_figures(res, out_dir):
    """Write ``trajectory.png`` and ``errors.png`` for a run; returns the file names."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    names = []
    for name, fig in (("trajectory.png", trajectory_figure(res)),
                      ("errors.png", error_figure(res.errors, f"{res.scenario.name} ({res.filter_name.upper()})",
                                                  res.scenario.aiding.outages))):
        p = out_dir / name
        fig.savefig(p, dpi=110)
        plt.close(fig)
        names.append(str(p))
    return names


# --------------------------------------------------------------------------
# book figures of chapters 3 and 4: wells as drillers draw them, IMU triads,
# and the survey diagrams
# --------------------------------------------------------------------------

AXIS_COLORS = {"x": "C0", "y": "C1", "z": "C2"}
"""One colour per body axis, the same in every IMU figure."""


def section_azimuth(plan):
    """Azimuth of a plan's vertical section (rad): the design bearing, else the closure at TD.

    Parameters
    ----------
    plan : mwd.planning.PlannedWell

    Returns
    -------
    float
        Bearing from true north (rad) onto which the vertical section projects.
    """
    az = plan.design.get("azimuth")
    if az is not None:
        return float(az)
    end = plan.survey.positions()[-1]
    return float(np.arctan2(end[1], end[0]))


def vertical_section(pos, azimuth):
    """Vertical-section coordinate of well positions (horizontal displacement along ``azimuth``).

    Parameters
    ----------
    pos : array (n, 3)
        North, East, TVD (any length unit).
    azimuth : float
        Section bearing (rad from true north).

    Returns
    -------
    array (n,)
        ``North cos(azimuth) + East sin(azimuth)``, same unit as ``pos``.
    """
    pos = np.atleast_2d(np.asarray(pos, dtype=float))
    return pos[:, 0] * np.cos(azimuth) + pos[:, 1] * np.sin(azimuth)


def _boxes_overlap(a, b, pad=1.0):
    return not (a.x1 + pad <= b.x0 or b.x1 + pad <= a.x0 or a.y1 + pad <= b.y0 or b.y1 + pad <= a.y0)


def label_points(ax, xy, labels, path_xy=None, fontsize=8, radii=(10, 18, 28, 40, 55)):
    """Label points with annotations that overlap neither each other nor the drawn path.

    Each label tries offsets around its point (eight directions at growing
    distances, in points) and takes the first whose box clears the labels
    already placed and the path's vertices. Call it after the axes' limits
    and the figure layout are final.

    Parameters
    ----------
    ax : matplotlib Axes
    xy : array (m, 2)
        Data coordinates of the points.
    labels : sequence of str, length m
    path_xy : array (k, 2), optional
        Vertices (data coordinates) the labels must not cover.

    Returns
    -------
    list of matplotlib.text.Annotation
    """
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    to_disp = ax.transData.transform
    path_disp = to_disp(np.asarray(path_xy, dtype=float)) if path_xy is not None else np.empty((0, 2))
    dirs = [(1, 0), (-1, 0), (1, 1), (-1, 1), (1, -1), (-1, -1), (0, 1), (0, -1)]
    placed, out = [], []
    axbox = ax.get_window_extent(renderer)
    for (x, y), text in zip(np.asarray(xy, dtype=float), labels):
        best = None
        for r in radii:
            for dx, dy in dirs:
                n = np.hypot(dx, dy)
                off = (r * dx / n, r * dy / n)
                ann = ax.annotate(text, (x, y), xytext=off, textcoords="offset points", fontsize=fontsize,
                                  ha="left" if dx > 0 else ("right" if dx < 0 else "center"),
                                  va="bottom" if dy > 0 else ("top" if dy < 0 else "center"),
                                  arrowprops=dict(arrowstyle="-", color="0.5", lw=0.5, shrinkA=0, shrinkB=2))
                box = ann.get_window_extent(renderer)
                inside = (box.x0 >= axbox.x0 and box.x1 <= axbox.x1 and box.y0 >= axbox.y0 and box.y1 <= axbox.y1)
                hits_path = np.any((path_disp[:, 0] > box.x0 - 1) & (path_disp[:, 0] < box.x1 + 1)
                                   & (path_disp[:, 1] > box.y0 - 1) & (path_disp[:, 1] < box.y1 + 1))
                clear = inside and not hits_path and not any(_boxes_overlap(box, p) for p in placed)
                if clear:
                    best = (ann, box)
                    break
                ann.remove()
            if best is not None:
                break
        if best is None:  # nowhere clear: the farthest right-hand offset, still clear of the other labels
            for r in radii[::-1]:
                ann = ax.annotate(text, (x, y), xytext=(r, 0), textcoords="offset points", fontsize=fontsize,
                                  va="center", arrowprops=dict(arrowstyle="-", color="0.5", lw=0.5))
                box = ann.get_window_extent(renderer)
                if not any(_boxes_overlap(box, p) for p in placed):
                    break
                ann.remove()
            best = (ann, box)
        placed.append(best[1])
        out.append(best[0])
    return out


def well_figure(plans, stations=None, n=600):
    """Wells as drillers draw them: plan view (East, North) over vertical section (VS, TVD).

    Both views are to equal scale; the key points (KOP, EOB, DOP, EOD, TD)
    are marked and labelled without overlap.

    Parameters
    ----------
    plans : dict
        Title -> :class:`mwd.planning.PlannedWell`.
    stations : float, optional
        Mark survey stations this far apart in MD (plan units), from the surface, and TD.
    n : int
        Points drawn along each path.

    Returns
    -------
    matplotlib Figure
        For one plan, ``fig.axes[0]`` is the plan view and ``fig.axes[1]`` the
        section; for ``k`` plans, ``fig.axes[i]`` and ``fig.axes[k + i]`` are
        those of the i-th. The path is the line labelled ``"path"``.
    """
    import matplotlib.pyplot as plt

    k = len(plans)
    if k == 1:
        fig, axs = plt.subplots(1, 2, figsize=(10, 4.6), squeeze=False)
        pairs = [(axs[0, 0], axs[0, 1])]
    else:
        fig, axs = plt.subplots(2, k, figsize=(2.9 * k, 8.6), squeeze=False, height_ratios=(1, 1.6))
        pairs = [(axs[0, i], axs[1, i]) for i in range(k)]
    drawn = []
    for (ax_p, ax_s), (title, plan) in zip(pairs, plans.items()):
        unit = plan.units
        md = np.linspace(0.0, plan.td, n)
        _, _, pos, _ = plan.at(md)
        az = section_azimuth(plan)
        vs = vertical_section(pos, az)
        pts = plan.point_table()
        pts_vs = vertical_section(pts[["North", "East", "TVD"]].to_numpy(), az)
        ax_p.plot(pos[:, 1], pos[:, 0], lw=1.6, label="path")
        ax_p.plot(pts.East, pts.North, "ko", ms=3.5, label="key points")
        ax_s.plot(vs, pos[:, 2], lw=1.6, label="path")
        ax_s.plot(pts_vs, pts.TVD, "ko", ms=3.5, label="key points")
        if stations:
            smd = np.append(np.arange(0.0, plan.td, stations), plan.td)
            _, _, spos, _ = plan.at(smd)
            for ax, x, y in ((ax_p, spos[:, 1], spos[:, 0]), (ax_s, vertical_section(spos, az), spos[:, 2])):
                ax.plot(x, y, "o", mfc="none", mec="0.35", ms=3.5, mew=0.7, label=f"stations every {stations:g} {unit}")
        ax_p.plot(0, 0, "k^", ms=5, label="wellhead")
        ax_p.set_xlabel(f"East ({unit})")
        ax_p.set_ylabel(f"North ({unit})")
        ax_s.set_xlabel(f"vertical section along {np.degrees(az) % 360:.1f}° ({unit})")
        ax_s.set_ylabel(f"TVD ({unit})")
        ax_p.set_title(title, fontsize=9)
        for ax, (x, y) in ((ax_p, (pos[:, 1], pos[:, 0])), (ax_s, (vs, pos[:, 2]))):
            span = max(np.ptp(x), np.ptp(y), 1.0)
            cx, cy = 0.5 * (x.max() + x.min()), 0.5 * (y.max() + y.min())
            half_x = 0.5 * max(np.ptp(x), 0.12 * span) + 0.18 * span
            half_y = 0.5 * max(np.ptp(y), 0.12 * span) + 0.08 * span
            ax.set_xlim(cx - half_x, cx + half_x)
            ax.set_ylim(cy - half_y, cy + half_y)
            ax.set_aspect("equal", adjustable="box")
            ax.grid(alpha=0.3)
        ax_s.invert_yaxis()
        drawn.append((ax_p, ax_s, pts, pts_vs, pos, vs))
    fig.tight_layout()
    for ax_p, ax_s, pts, pts_vs, pos, vs in drawn:
        label_points(ax_p, np.column_stack([pts.East, pts.North]), list(pts.index),
                     np.column_stack([pos[:, 1], pos[:, 0]]))
        label_points(ax_s, np.column_stack([pts_vs, pts.TVD]), list(pts.index), np.column_stack([vs, pos[:, 2]]))
    handles, names = pairs[0][0].get_legend_handles_labels()
    keep = [i for i, nm in enumerate(names) if nm != "path"]
    pairs[0][1].legend([handles[i] for i in keep], [names[i] for i in keep], fontsize=7, loc="lower left")
    return fig


def imu_figure(columns, gyro_label="angular rate (deg/s)", accel_label="specific force (m/s$^2$)",
               gyro_scale=180.0 / np.pi, accel_scale=1.0, time_label="time (h)", time_scale=1.0 / HOUR):
    """Gyro and accelerometer triads as small multiples: one panel per axis, x/y/z legends.

    Parameters
    ----------
    columns : dict
        Title -> ``(t, omega, f)``: time (s) shape (n,), angular rate (rad/s)
        shape (n, 3), specific force (m/s^2) shape (n, 3), body axes.
        One entry gives a 3 x 2 grid (rows x, y, z; gyro left, accelerometer
        right); several give 6 rows (gyro x, y, z, then accelerometer) and
        one column per entry.
    gyro_label, accel_label : str
        Axis labels of the gyro and accelerometer panels (with units).
    gyro_scale, accel_scale : float
        Factors from rad/s and m/s^2 to the plotted units.
    time_label : str
    time_scale : float
        Factor from seconds to the plotted time unit.

    Returns
    -------
    matplotlib Figure
        Every panel holds one line, labelled with its axis name.
    """
    import matplotlib.pyplot as plt

    k = len(columns)
    if k == 1:
        fig, axs = plt.subplots(3, 2, figsize=(10, 6.2), sharex=True, squeeze=False)
        cells = {(0, "g", j): axs[j, 0] for j in range(3)} | {(0, "a", j): axs[j, 1] for j in range(3)}
    else:
        fig, axs = plt.subplots(6, k, figsize=(3.7 * k, 10), sharex="col", squeeze=False)
        cells = {(c, s, j): axs[j + (3 if s == "a" else 0), c] for c in range(k) for s in "ga" for j in range(3)}
    for c, (title, (t, w, f)) in enumerate(columns.items()):
        tt = np.asarray(t) * time_scale
        for j, name in enumerate("xyz"):
            for s, data, scale, lab in (("g", w, gyro_scale, gyro_label), ("a", f, accel_scale, accel_label)):
                ax = cells[(c, s, j)]
                ax.plot(tt, np.asarray(data)[:, j] * scale, lw=0.5, color=AXIS_COLORS[name],
                        label=f"{name} {'gyro' if s == 'g' else 'accelerometer'}")
                ax.legend(loc="upper right", fontsize=7, handlelength=1.2)
                ax.grid(alpha=0.3)
                if c == 0:
                    ax.set_ylabel(lab, fontsize=8)
        top = cells[(c, "g", 0)] if k > 1 else None
        if top is not None:
            top.set_title(title, fontsize=9)
        for ax in (axs[-1, c] if k > 1 else axs[-1, 0], axs[-1, c] if k > 1 else axs[-1, 1]):
            ax.set_xlabel(time_label)
    if k == 1:
        fig.suptitle(next(iter(columns)), fontsize=10)
    fig.tight_layout()
    return fig


def diagram_min_curvature(beta_deg=50.0, inc1_deg=20.0, course_length=1.0):
    """The minimum-curvature course: arc, tangent legs, dogleg and ratio factor (thesis eqs. 3.1-3.4).

    Drawn in the vertical plane of a pure build (horizontal displacement
    right, TVD down): two stations ``course_length`` apart along a circular
    arc of dogleg ``beta``, the station directions ``t1`` and ``t2``, the two
    tangent legs (each ``R tan(beta/2)`` long) meeting at the corner, the
    radii to the centre enclosing ``beta``, and the chord.

    Parameters
    ----------
    beta_deg : float
        Dogleg (deg), in (0, 180).
    inc1_deg : float
        Inclination at the upper station (deg).
    course_length : float
        Course length (arc length) between the stations (any unit).

    Returns
    -------
    matplotlib Figure
        Lines labelled ``"arc"``, ``"tangent legs"``, ``"chord"``, ``"radii"``;
        ``fig.mwd_stations`` holds the stations, array (2, 2) of
        (horizontal, TVD).
    """
    import matplotlib.pyplot as plt

    if not 0.0 < beta_deg < 180.0:
        raise ValueError(f"diagram_min_curvature: beta_deg must lie in (0, 180), got {beta_deg}")
    beta = np.radians(beta_deg)
    i1 = np.radians(inc1_deg)
    R = course_length / beta
    t1 = np.array([np.sin(i1), np.cos(i1)])  # (horizontal, TVD down)
    nrm = np.array([np.cos(i1), -np.sin(i1)])  # toward the centre of a build
    p1 = np.zeros(2)
    centre = p1 + R * nrm
    ang = np.linspace(0.0, beta, 400)
    arc = centre - R * (np.outer(np.cos(ang), nrm) - np.outer(np.sin(ang), t1))
    p2 = arc[-1]
    t2 = np.array([np.sin(i1 + beta), np.cos(i1 + beta)])
    corner = p1 + R * np.tan(beta / 2) * t1
    rf = 2.0 / beta * np.tan(beta / 2)
    fig, ax = plt.subplots(figsize=(6.4, 5.2))
    ax.plot(arc[:, 0], arc[:, 1], lw=2.2, color="C0", label="arc")
    ax.plot(*np.array([p1, corner, p2]).T, "--", color="C1", lw=1.3, label="tangent legs")
    ax.plot(*np.array([p1, p2]).T, ":", color="0.35", lw=1.2, label="chord")
    ax.plot(*np.array([p1, centre, p2]).T, "-", color="0.65", lw=0.9, label="radii")
    ax.plot(*np.array([p1, p2]).T, "ko", ms=5)
    ax.plot(*centre, "k+", ms=8)
    sc = 0.28 * course_length
    for p, t, name in ((p1, t1, "$t_1$"), (p2, t2, "$t_2$")):
        ax.annotate("", p + sc * t, p, arrowprops=dict(arrowstyle="->", color="k", lw=1.2))
        ax.text(*(p + 1.15 * sc * t), name, fontsize=11, ha="center", va="center")
    ext = corner + 0.45 * course_length * t1  # t1 carried on past the corner: beta is the turn from it to t2
    ax.plot(*np.array([corner, ext]).T, "-", color="C1", lw=0.6, alpha=0.6)
    a0 = np.arctan2(t1[1], t1[0])  # data-coordinate angle of t1; t2 is at a0 - beta
    rr = 0.3 * course_length
    ww = np.linspace(a0 - beta, a0, 60)
    ax.plot(corner[0] + rr * np.cos(ww), corner[1] + rr * np.sin(ww), color="C3", lw=1)
    ax.text(corner[0] + 1.2 * rr * np.cos(a0 - beta / 2), corner[1] + 1.2 * rr * np.sin(a0 - beta / 2),
            r"$\beta$", color="C3", fontsize=12, ha="center", va="center")
    c0 = np.arctan2(p1[1] - centre[1], p1[0] - centre[0])  # angle of the radius to station 1; station 2 at c0 - beta
    cc = np.linspace(c0 - beta, c0, 60)
    ax.plot(centre[0] + 0.22 * R * np.cos(cc), centre[1] + 0.22 * R * np.sin(cc), color="C3", lw=1)
    ax.text(centre[0] + 0.3 * R * np.cos(c0 - beta / 2), centre[1] + 0.3 * R * np.sin(c0 - beta / 2),
            r"$\beta$", color="C3", fontsize=12, ha="center", va="center")
    mid_r = 0.5 * (p1 + centre)
    ax.annotate(r"$R = \Delta MD/\beta$", mid_r, xytext=(0, 6), textcoords="offset points", fontsize=9,
                ha="center", va="bottom")
    ax.annotate("station 1", p1, xytext=(-6, 0), textcoords="offset points", ha="right", va="center", fontsize=9)
    ax.annotate("station 2", p2, xytext=(0, -8), textcoords="offset points", ha="center", va="top", fontsize=9)
    ax.set_title(f"$\\beta$ = {beta_deg:g}°:  RF = $\\frac{{2}}{{\\beta}}\\tan\\frac{{\\beta}}{{2}}$ = "
                 f"(tangent legs) / (arc) = {rf:.4f}", fontsize=10)
    allp = np.vstack([arc, [corner, ext, centre]])
    pad = 0.25 * course_length
    ax.set_xlim(allp[:, 0].min() - 1.6 * pad, allp[:, 0].max() + pad)
    ax.set_ylim(allp[:, 1].min() - pad, allp[:, 1].max() + pad)
    ax.set_aspect("equal")
    ax.invert_yaxis()
    ax.set_xlabel("horizontal displacement (course lengths)")
    ax.set_ylabel("TVD (course lengths)")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(alpha=0.25)
    fig.tight_layout()
    fig.mwd_stations = np.array([p1, p2])
    return fig


def diagram_well_types(kop_tvd=(300.0, 300.0, 1200.0), target_tvd=2000.0, reach=600.0, dls_deg=3.0,
                       final_inclination_deg=15.0, drop_end_tvd=1700.0):
    """The Type 1, 2 and 3 constructions in the vertical plane (thesis Figs. 3-8, 3-9, §3.3.2).

    Type 1 builds on a circle of radius ``R1`` from the KOP and holds along the
    tangent from that circle to the target; Type 2 builds, holds along the
    inner tangent of the build and drop circles, drops to the final
    inclination and holds to the target; Type 3 kicks off deep and reaches the
    target on one arc. The wells are designed by :mod:`mwd.planning`; circle
    centres, radii and the hold inclination are drawn from its results.

    Parameters
    ----------
    kop_tvd : tuple of 3 float
        KOP depth of Types 1, 2, 3 (m).
    target_tvd, reach : float
        Target TVD and horizontal displacement (m), the same for all three.
    dls_deg : float
        Build and drop rate of Types 1 and 2 (deg/30 m).
    final_inclination_deg, drop_end_tvd : float
        Type 2's final inclination (deg) and the TVD where its drop ends (m).

    Returns
    -------
    matplotlib Figure
        One panel per type; ``fig.mwd_plans`` holds the three PlannedWell objects
        and ``fig.mwd_centres`` the drawn circle centres (list of arrays (2,) of
        (section, TVD) per type).
    """
    import matplotlib.pyplot as plt

    from . import planning

    R = planning.radius_from_dls(dls_deg)
    plans = [
        planning.design_build_hold(kop_tvd[0], target_tvd, reach, 0.0, R),
        planning.design_build_hold_drop(kop_tvd[1], target_tvd, reach, 0.0, R, R, np.radians(final_inclination_deg),
                                        drop_end_tvd=drop_end_tvd),
        planning.design_deep_build(kop_tvd[2], target_tvd, reach, 0.0),
    ]
    titles = ("Type 1: build and hold", "Type 2: build, hold, drop (S)", "Type 3: deep kick-off")
    fig, axs = plt.subplots(1, 3, figsize=(11, 5.0), sharey=True)
    centres_all = []
    drawn = []
    for ax, plan, title in zip(axs, plans, titles):
        md = np.linspace(0.0, plan.td, 600)
        _, _, pos, _ = plan.at(md)
        vs = pos[:, 0]
        ax.plot(vs, pos[:, 2], lw=2, color="C0", label="well path")
        pts = plan.point_table()
        centres = []
        avoid = list(np.column_stack([vs, pos[:, 2]]))
        for sec in plan.sections:
            if sec.kind not in ("build", "drop"):
                continue
            inc0, _, p0, _ = plan.at(np.array([sec.md_start]))
            r = sec.radius
            side = 1.0 if sec.kind == "build" else -1.0
            # centre: from the arc's start, a radius along the normal toward which it curves
            c = np.array([p0[0, 0] + side * r * np.cos(inc0[0]), p0[0, 2] - side * r * np.sin(inc0[0])])
            centres.append(c)
            _, _, p_end, _ = plan.at(np.array([sec.md_end]))
            ax.plot([c[0], p0[0, 0], c[0], p_end[0, 0]], [c[1], p0[0, 2], c[1], p_end[0, 2]], color="0.6",
                    lw=0.8, label="radius")
            circ = np.linspace(0.0, 2 * np.pi, 200)
            ax.plot(c[0] + r * np.cos(circ), c[1] + r * np.sin(circ), ":", color="0.6", lw=0.8,
                    label="build/drop circle")
            ax.plot(*c, "+", color="0.4", ms=7)
            ax.text(c[0], c[1], f"  R = {r:.0f} m", fontsize=7, color="0.35",
                    va="bottom" if sec.kind == "build" else "top")
            for q in (p0[0], p_end[0]):
                avoid.extend(np.linspace([c[0], c[1]], [q[0], q[2]], 40))
        centres_all.append(centres)
        ax.plot(pts.North, pts.TVD, "ko", ms=4, label="key points")
        ax.plot(reach, target_tvd, marker="*", color="C3", ms=11, ls="none", label="target")
        hold = plan.design.get("hold_inclination", plan.design.get("final_inclination"))
        ax.set_title(f"{title}\n" + (f"hold {np.degrees(hold):.1f}°" if "hold_inclination" in plan.design
                                     else f"arc to {np.degrees(hold):.1f}°"), fontsize=9)
        ax.set_xlim(-700, 1500)
        ax.set_ylim(-100, target_tvd + 150)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("horizontal displacement (m)")
        ax.grid(alpha=0.25)
        drawn.append((ax, pts, np.array(avoid)))
    axs[0].invert_yaxis()
    axs[0].set_ylabel("TVD (m)")
    handles, names = axs[1].get_legend_handles_labels()
    uniq = dict(zip(names, handles))
    fig.legend(uniq.values(), uniq.keys(), fontsize=8, loc="lower center", ncol=len(uniq))
    # the design's figures are said once, here, from the arguments (the caption names none)
    fig.suptitle(f"one target {reach:.0f} m away at TVD {target_tvd:.0f} m; Types 1 and 2 build (and drop) at "
                 f"{dls_deg:g}°/30 m; Type 2 drops to {final_inclination_deg:g}° (EOD at TVD {drop_end_tvd:.0f} m)",
                 fontsize=9)
    fig.tight_layout(rect=(0, 0.07, 1, 0.97))
    for ax, pts, avoid in drawn:
        label_points(ax, np.column_stack([pts.North, pts.TVD]), list(pts.index), avoid)
    fig.mwd_plans = plans
    fig.mwd_centres = centres_all
    return fig


# --------------------------------------------------------------------------
# schematic diagrams for the book (drawn from sensor readings or angles)
# --------------------------------------------------------------------------

def _clockwise_angle(ref, vec, axis):
    """Angle (rad, [0, 2 pi)) from ``ref`` to ``vec`` clockwise when looking along ``axis``.

    All three are 3-vectors; ``ref`` and ``vec`` are first projected onto the
    plane normal to ``axis``. Clockwise looking along ``axis`` is the positive
    sense of the rotation about ``axis`` (right-hand rule).
    """
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    ref = np.asarray(ref, dtype=float) - np.dot(ref, axis) * axis
    vec = np.asarray(vec, dtype=float) - np.dot(vec, axis) * axis
    return float(np.mod(np.arctan2(np.dot(np.cross(ref, vec), axis), np.dot(ref, vec)), 2 * np.pi))


def diagram_toolface(f_b, B_b):
    """The tool's cross-section looking down the hole, and a side view, from one survey reading.

    The cross-section is the driller's view: looking down the hole, the high
    side at 12 o'clock and the right side at 3 o'clock. It draws the tool mark
    (body ``z``) at the gravity toolface, clockwise from the high side, the
    body ``x`` axis 90 deg further on, and the projection of magnetic north
    with the magnetic toolface (tool mark clockwise from that projection).
    All directions are found geometrically from the readings: the high side
    is the part of the specific force (up, at rest) normal to the tool axis,
    magnetic north the horizontal part of the field. In a vertical hole
    (no transverse specific force) the high side does not exist and magnetic
    north is put at 12 o'clock instead. The side view shows the tool in the
    vertical plane through the hole, with inclination, gravity and high side.

    Parameters
    ----------
    f_b : array, shape (3,)
        Specific force in body axes (m/s^2), ``+g`` upward at rest.
    B_b : array, shape (3,)
        Magnetic flux density in body axes (nT).

    Returns
    -------
    matplotlib.figure.Figure
        Two axes: ``axes[0]`` the cross-section, ``axes[1]`` the side view.
        The arrows of the cross-section are annotations with gids
        ``"high-side"``, ``"tool-mark"`` (body ``z``), ``"body-x"`` and
        ``"magnetic-north"``, their heads at ``xy`` and tails at the centre;
        the figure's attribute ``toolface`` holds the drawn angles (rad),
        ``{"gravity": ..., "magnetic": ...}`` (gravity ``nan`` when vertical).
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Arc, Circle

    f_b = np.asarray(f_b, dtype=float)
    B_b = np.asarray(B_b, dtype=float)
    if f_b.shape != (3,) or B_b.shape != (3,):
        raise ValueError(f"diagram_toolface: f_b and B_b must have shape (3,), got {f_b.shape} and {B_b.shape}")
    y_b, z_b, x_b = np.eye(3)[1], np.eye(3)[2], np.eye(3)[0]
    up = f_b / np.linalg.norm(f_b)
    b_h = B_b - np.dot(B_b, up) * up  # horizontal part of the field: magnetic north
    trans = f_b - np.dot(f_b, y_b) * y_b
    vertical = np.linalg.norm(trans) <= 1e-12 * np.linalg.norm(f_b)
    ref = b_h if vertical else trans  # what sits at 12 o'clock
    north_angle = _clockwise_angle(ref, b_h, y_b)
    mark_angle = _clockwise_angle(ref, z_b, y_b)
    gtf = np.nan if vertical else mark_angle
    mtf = float(np.mod(mark_angle - north_angle, 2 * np.pi))
    inc = float(np.arctan2(np.linalg.norm(trans), -np.dot(f_b, y_b)))

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.8), gridspec_kw={"width_ratios": [1.15, 1]})
    ax.add_patch(Circle((0, 0), 1.0, fc="0.93", ec="0.3", lw=1.5))
    ax.add_patch(Circle((0, 0), 0.35, fc="white", ec="0.5", lw=1))

    def arrow(angle, length, color, gid, label, lw=2.0, ls="-"):
        head = (length * np.sin(angle), length * np.cos(angle))  # clockwise from 12 o'clock
        ann = ax.annotate("", xy=head, xytext=(0.0, 0.0),
                          arrowprops={"arrowstyle": "-|>", "color": color, "lw": lw, "ls": ls,
                                      "shrinkA": 0, "shrinkB": 0})
        ann.set_gid(gid)
        ax.plot([], [], color=color, lw=lw, ls=ls, label=label)
        return head

    if not vertical:
        arrow(0.0, 1.25, "0.35", "high-side", "high side (from gravity)", lw=1.5, ls="--")
        ax.text(0.0, 1.33, "high side", ha="center", va="bottom", fontsize=9)
        ax.text(1.1, 0.0, "right\nside", ha="left", va="center", fontsize=8, color="0.35")
        ax.text(-1.1, 0.0, "left\nside", ha="right", va="center", fontsize=8, color="0.35")
        ax.text(0.0, -1.1, "low side", ha="center", va="top", fontsize=8, color="0.35")
    arrow(north_angle, 1.15, "C2", "magnetic-north", "magnetic north (projected)", lw=1.5, ls=":")
    arrow(mark_angle, 0.95, "C3", "tool-mark", "tool mark, body z")
    arrow(mark_angle + np.pi / 2, 0.7, "C0", "body-x", "body x", lw=1.5)
    ax.plot([0], [0], marker="o", ms=5, mfc="white", mec="k", ls="none", label="body y (into the page)")
    ax.plot([0], [0], marker="x", ms=4, color="k", ls="none")

    def arc(start, sweep, radius, color, text, text_radius):
        # matplotlib arcs run counter-clockwise from +x; ours run clockwise from 12 o'clock
        t1, t2 = 90.0 - np.degrees(start + sweep), 90.0 - np.degrees(start)
        ax.add_patch(Arc((0, 0), 2 * radius, 2 * radius, theta1=t1, theta2=t2, color=color, lw=1.3))
        mid = start + sweep / 2
        ax.text(text_radius * np.sin(mid), text_radius * np.cos(mid), text, color=color, fontsize=9,
                ha="left" if np.sin(mid) >= 0 else "right", va="bottom" if np.cos(mid) >= 0 else "top")

    if not vertical:
        arc(0.0, gtf, 0.5, "C3", f"gravity toolface {np.degrees(gtf):.0f}°", 0.55)
    arc(north_angle, mtf, 0.8, "C2", f"magnetic toolface {np.degrees(mtf):.0f}°", 1.08)
    ax.set_xlim(-1.75, 1.75)
    ax.set_ylim(-2.35, 1.6)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("cross-section, looking down the hole", fontsize=10)
    ax.legend(loc="lower center", ncol=2, fontsize=8, frameon=False)

    # side view: the vertical plane through the hole, horizontal to the right, down the page
    t_side = np.array([np.sin(inc), -np.cos(inc)])
    h_side = np.array([np.cos(inc), np.sin(inc)])
    L = 1.6
    ax2.plot([0, L * t_side[0]], [0, L * t_side[1]], color="0.55", lw=14, solid_capstyle="butt",
             label="tool (collar)")
    ax2.plot([0, 0], [0.2, -1.9], color="0.3", lw=1, ls="--", label="vertical")
    ax2.annotate("", xy=tuple(1.9 * t_side), xytext=(0, 0),
                 arrowprops={"arrowstyle": "-|>", "color": "k", "lw": 1.5})
    ax2.text(*(1.95 * t_side), " body y, to the bit", fontsize=8, va="top")
    mid = 0.8 * t_side
    ax2.annotate("", xy=tuple(mid + 0.7 * h_side), xytext=tuple(mid),
                 arrowprops={"arrowstyle": "-|>", "color": "0.35", "lw": 1.5, "ls": "--"})
    ax2.text(*(mid + 0.75 * h_side), "high side", fontsize=9, ha="left", va="bottom")
    ax2.annotate("", xy=(1.9, -0.9), xytext=(1.9, -0.1),
                 arrowprops={"arrowstyle": "-|>", "color": "C1", "lw": 1.5})
    ax2.text(1.95, -0.5, "gravity", color="C1", fontsize=9, va="center")
    ax2.plot([], [], color="C1", lw=1.5, label="gravity (down)")
    ax2.add_patch(Arc((0, 0), 1.6, 1.6, theta1=-90.0, theta2=-90.0 + np.degrees(inc), color="C4", lw=1.3))
    ax2.text(-0.05, -0.85, f"inclination {np.degrees(inc):.0f}°", color="C4", fontsize=9, ha="right",
             va="top")
    ax2.set_xlim(-0.6, 2.6)
    ax2.set_ylim(-2.8, 0.6)
    ax2.set_aspect("equal")
    ax2.axis("off")
    ax2.set_title("side view, vertical plane through the hole", fontsize=10)
    ax2.legend(loc="lower center", ncol=3, fontsize=8, frameon=False)
    fig.toolface = {"gravity": gtf, "magnetic": mtf}
    fig.tight_layout()
    return fig


def diagram_frames(inc, azi, tf):
    """The navigation frame (ENU), the well frame (North, East, TVD) and the tool's body axes.

    A 3-D sketch, in orthographic projection, of the tool at inclination
    ``inc``, azimuth ``azi`` and gravity toolface ``tf`` (rad), with the arcs
    of the three angles: inclination from vertical-down to the tool axis,
    azimuth clockwise from north to the tool axis' horizontal projection,
    toolface from the high side to body ``z`` about the tool axis. The body
    axes are built from the well-frame vectors of thesis eq. 3.9 (tangent
    ``t``, high side ``h``, right side ``r``): ``y = t``,
    ``z = cos T h + sin T r``, ``x = cos T r - sin T h``.

    Parameters
    ----------
    inc, azi, tf : float
        Inclination, azimuth and gravity toolface (rad); ``inc`` in (0, pi/2].

    Returns
    -------
    matplotlib.figure.Figure
        One 3-D axes whose plot coordinates are East, North, Up. The body axes
        are lines with gids ``"body-x"``, ``"body-y"``, ``"body-z"`` from the
        origin to the unit axis (scaled by 1.2); the high side is ``"high-side"``.
    """
    import matplotlib.pyplot as plt

    if not 0.0 < inc <= np.pi / 2:
        raise ValueError(f"diagram_frames: inc must be in (0, pi/2] rad for the sketch, got {inc}")
    si, ci, sa, ca = np.sin(inc), np.cos(inc), np.sin(azi), np.cos(azi)
    # eq. 3.9 in NEV, then (E, N, U) = (NEV[1], NEV[0], -NEV[2])
    t_nev = np.array([si * ca, si * sa, ci])
    h_nev = np.array([ci * ca, ci * sa, -si])
    r_nev = np.array([-sa, ca, 0.0])

    def enu(v):
        return np.array([v[1], v[0], -v[2]])

    t, h, r = enu(t_nev), enu(h_nev), enu(r_nev)
    z = np.cos(tf) * h + np.sin(tf) * r
    x = np.cos(tf) * r - np.sin(tf) * h

    fig = plt.figure(figsize=(7.5, 6.0))
    ax = fig.add_subplot(projection="3d", proj_type="ortho")
    L = 1.5
    for vec, name, style in (((1, 0, 0), "East", "-"), ((0, 1, 0), "North", "-"), ((0, 0, 1), "Up", "-")):
        v = L * np.array(vec, dtype=float)
        ax.plot([0, v[0]], [0, v[1]], [0, v[2]], color="0.2", lw=1.5, ls=style)
        ax.text(*(1.07 * v), f"{name}", color="0.2", fontsize=9)
    ax.plot([], [], color="0.2", lw=1.5, label="navigation frame n: East, North, Up")
    ax.plot([0, 0], [0, 0], [0, -L], color="C1", lw=1.5, ls="--")
    ax.text(0, 0, -1.07 * L, "TVD (down)", color="C1", fontsize=9)
    ax.plot([], [], color="C1", lw=1.5, ls="--", label="well frame w: North, East, TVD (down)")
    S = 0.9
    o = 1.1 * t  # the tool, some way down the hole: its body axes start here
    ax.plot([0, o[0]], [0, o[1]], [0, o[2]], color="C3", lw=1.2, ls="--", label="the hole to the tool")
    for vec, name, color in ((x, "x", "C0"), (t, "y", "C3"), (z, "z", "C2")):
        end = o + S * vec
        line, = ax.plot([o[0], end[0]], [o[1], end[1]], [o[2], end[2]], color=color, lw=2.5,
                        label=f"body {name}" + (" (tool axis, to the bit)" if name == "y" else ""))
        line.set_gid(f"body-{name}")
        ax.text(*(o + 1.12 * S * vec), f"{name}$_b$", color=color, fontsize=11)
    hs_end = o + 0.7 * h
    hs, = ax.plot([o[0], hs_end[0]], [o[1], hs_end[1]], [o[2], hs_end[2]], color="0.45", lw=1.2, ls=":",
                  label="high side h")
    hs.set_gid("high-side")
    # horizontal projection of the hole, and the angle arcs
    p = np.array([t[0], t[1], 0.0]) / np.hypot(t[0], t[1])
    ax.plot([0, 1.1 * p[0]], [0, 1.1 * p[1]], [0, 0], color="C4", lw=1, ls="--")
    ax.plot([1.1 * p[0], o[0]], [1.1 * p[1], o[1]], [0, o[2]], color="C4", lw=0.8, ls=":")
    s = np.linspace(0.0, 1.0, 40)
    a_arc = np.array([[np.sin(azi * u), np.cos(azi * u), 0.0] for u in s]) * 0.6  # north towards the hole
    ax.plot(*a_arc.T, color="C4", lw=1.5, label="azimuth A (from North, clockwise)")
    ax.text(*(0.68 * np.array([np.sin(azi / 2), np.cos(azi / 2), 0.0])), "A", color="C4", fontsize=11)
    i_arc = np.array([np.sin(inc * u) * p + np.array([0, 0, -np.cos(inc * u)]) for u in s]) * 0.6
    ax.plot(*i_arc.T, color="C5", lw=1.5, label="inclination I (from down)")
    mid = np.sin(inc / 2) * p + np.array([0, 0, -np.cos(inc / 2)])
    ax.text(*(0.7 * mid), "I", color="C5", fontsize=11)
    tf_arc = np.array([o + 0.4 * (np.cos(tf * u) * h + np.sin(tf * u) * r) for u in s])
    ax.plot(*tf_arc.T, color="C6", lw=1.5, label="toolface T (high side to z, about y)")
    ax.text(*(o + 0.48 * (np.cos(tf / 2) * h + np.sin(tf / 2) * r)), "T", color="C6", fontsize=11)
    pts = np.array([o + S * v for v in (x, t, z)] + [o, np.zeros(3)])
    lo, hi = np.minimum(pts.min(0), -L * np.array([0.3, 0.3, 1.0])), np.maximum(pts.max(0), L)
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    ax.set_axis_off()
    ax.view_init(elev=20, azim=-75)
    ax.legend(loc="upper left", fontsize=8, frameon=False, bbox_to_anchor=(-0.05, 1.0))
    fig.tight_layout()
    return fig



#: the nine panels of the case figures: (RMS column, quantity, unit), rows position, velocity, attitude
_GRID = (
    (("lat_m", "north", "m"), ("lon_m", "east", "m"), ("height_m", "height", "m")),
    (("vn_mps", "north velocity", "m/s"), ("ve_mps", "east velocity", "m/s"), ("vd_mps", "down velocity", "m/s")),
    (("inclination_deg", "inclination", "deg"), ("toolface_deg", "toolface", "deg"),
     ("azimuth_deg", "azimuth", "deg")),
)
_RESULT_NAMES = {"height_m": ("TVD", "m")}


def _time_axis(t_s, zoom):
    """Time (h, or s in a zoomed window) and the mask of the window."""
    t_s = np.asarray(t_s, dtype=float)
    keep = np.ones(t_s.size, bool) if zoom is None else (t_s >= zoom[0]) & (t_s <= zoom[1])
    return (t_s / HOUR if zoom is None else t_s), keep, ("time (h)" if zoom is None else "time (s)")


def _shade(ax, outages, zoom):
    s = HOUR if zoom is None else 1.0
    for a, b in outages:
        if zoom is None or (b > zoom[0] and a < zoom[1]):
            ax.axvspan(a / s, b / s, color="0.85", zorder=0, lw=0)


def error_grid(errors, title="", outages=(), zoom=None, rows=(0, 1, 2), label="error"):
    """Errors of a run, one panel per component: rows position, velocity, attitude; columns the axes.

    Each component has its own panel and axis, so no curve hides another
    (the thesis' position, velocity and attitude error figures, e.g. Figs.
    5-10, 5-12, 5-14).

    Parameters
    ----------
    errors : pandas.DataFrame
        :func:`mwd.metrics.navigation_errors` (``t_s`` in s, m, m/s, deg).
    title : str
        Figure title.
    outages : sequence of (float, float)
        Outage windows (s), shaded.
    zoom : (float, float), optional
        Time window (s); the time axis is then in seconds, else in hours.
    rows : sequence of int
        Which rows to draw: 0 position, 1 velocity, 2 attitude.
    label : str
        Legend text after each component's name.

    Returns
    -------
    matplotlib.figure.Figure
        ``len(rows)`` by 3 axes, each with a one-entry legend.
    """
    import matplotlib.pyplot as plt

    rows = tuple(rows)
    if not rows or any(r not in (0, 1, 2) for r in rows):
        raise ValueError(f"error_grid: rows: {rows!r} must be a non-empty subset of (0, 1, 2)")
    t, keep, xlabel = _time_axis(errors.t_s, zoom)
    fig, axs = plt.subplots(len(rows), 3, figsize=(10.5, 2.3 * len(rows) + 0.6), sharex=True, squeeze=False)
    for i, r in enumerate(rows):
        for j, (col, name, unit) in enumerate(_GRID[r]):
            ax = axs[i, j]
            ax.plot(t[keep], errors[col].to_numpy()[keep], lw=0.6, color=f"C{j}", label=f"{name} {label}")
            _shade(ax, outages, zoom)
            ax.set_ylabel(f"{name} error ({unit})")
            ax.legend(loc="upper right", fontsize=7, handlelength=1.2)
            ax.grid(alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel(xlabel)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def result_grid(frame, title="", filter_name="UKF", outages=(), rows=(0, 1, 2)):
    """Estimates against the reference, one panel per component (the thesis' "result of the system" figures).

    The reference is a thin black dashed line over the estimate, a wider
    coloured one, so both show where they agree. The toolface turns with the
    string, so it is drawn as points (small black ones for the reference).
    Toolface and azimuth are drawn where the reference defines them
    (inclination at least 5 deg, :func:`mwd.metrics.navigation_errors`).

    Parameters
    ----------
    frame : pandas.DataFrame
        :func:`mwd.metrics.estimate_and_reference` of the run.
    title : str
        Figure title.
    filter_name : str
        Legend text of the estimate.
    outages : sequence of (float, float)
        Outage windows (s), shaded.
    rows : sequence of int
        Which rows to draw: 0 position (North, East, TVD), 1 velocity, 2 attitude.

    Returns
    -------
    matplotlib.figure.Figure
        ``len(rows)`` by 3 axes, each with a legend of its two lines.
    """
    import matplotlib.pyplot as plt

    rows = tuple(rows)
    if not rows or any(r not in (0, 1, 2) for r in rows):
        raise ValueError(f"result_grid: rows: {rows!r} must be a non-empty subset of (0, 1, 2)")
    t = frame.t_s.to_numpy() / HOUR
    fig, axs = plt.subplots(len(rows), 3, figsize=(10.5, 2.3 * len(rows) + 0.6), sharex=True, squeeze=False)
    for i, r in enumerate(rows):
        for j, (col, name, unit) in enumerate(_GRID[r]):
            name, unit = _RESULT_NAMES.get(col, (name, unit))
            ax = axs[i, j]
            ref, est = frame[col + "_ref"].to_numpy(), frame[col + "_est"].to_numpy()
            est = np.where(np.isfinite(ref), est, np.nan)  # compared only where the reference defines it
            if col == "toolface_deg":
                ax.plot(t, est, ".", ms=2.5, color=f"C{j}", alpha=0.8, label=filter_name, rasterized=True)
                ax.plot(t, ref, ".", ms=0.5, color="k", label="reference", rasterized=True)
            else:
                ax.plot(t, est, lw=1.2, color=f"C{j}", alpha=0.8, label=filter_name)
                ax.plot(t, ref, lw=0.8, color="k", ls=(0, (4, 3)), label="reference")
            _shade(ax, outages, None)
            if col == "height_m":
                ax.invert_yaxis()
            ax.set_ylabel(f"{name} ({unit})")
            ax.legend(loc="best", fontsize=7, handlelength=1.2, markerscale=4)
            ax.grid(alpha=0.3)
    for ax in axs[-1]:
        ax.set_xlabel("time (h)")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def path_window_figure(frame, t_center=None, half_width=1.0, filter_name="UKF"):
    """The estimated path against the reference: the whole well in plan, and an enlarged window.

    At the scale of the well a decimetre of error cannot be seen; the
    window, ``2 * half_width`` metres across around the position at
    ``t_center``, shows the estimate's epochs around the reference path in
    plan (centre) and in the vertical section along the hole's direction
    there (right), at equal scale.

    Parameters
    ----------
    frame : pandas.DataFrame
        :func:`mwd.metrics.estimate_and_reference` of the run.
    t_center : float, optional
        Time (s) of the window's centre; the middle epoch by default.
    half_width : float
        Half the window's width (m).
    filter_name : str
        Legend text of the estimate.

    Returns
    -------
    matplotlib.figure.Figure
        Three axes (plan of the well, plan window, section window), each
        with a legend.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    if not half_width > 0:
        raise ValueError(f"path_window_figure: half_width: {half_width!r} must be positive (m)")
    t = frame.t_s.to_numpy()
    k = int(np.argmin(np.abs(t - (t[t.size // 2] if t_center is None else t_center))))
    ref = frame[["lat_m_ref", "lon_m_ref", "height_m_ref"]].to_numpy()
    est = frame[["lat_m_est", "lon_m_est", "height_m_est"]].to_numpy()
    c = ref[k]
    fig, axs = plt.subplots(1, 3, figsize=(11, 3.9))
    ax = axs[0]
    ax.plot(ref[:, 1], ref[:, 0], lw=3, color="0.75", label="reference")
    ax.plot(est[:, 1], est[:, 0], lw=0.7, color="C0", label=filter_name)
    w = max(half_width, 0.01 * np.ptp(ref[:, :2]))
    ax.add_patch(Rectangle((c[1] - w, c[0] - w), 2 * w, 2 * w, fill=False, color="C3", lw=1.2,
                           label="window (enlarged)"))
    ax.set_xlabel("East (m)")
    ax.set_ylabel("North (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("the well in plan", fontsize=9)
    # the hole's direction in plan at the window: the section is drawn along it
    d = ref[min(k + 60, len(ref) - 1), :2] - ref[max(k - 60, 0), :2]
    u = d / np.linalg.norm(d) if np.linalg.norm(d) > 0 else np.array([1.0, 0.0])
    for ax, (x_of, y_of, xl, yl, name) in zip(axs[1:], (
            (lambda p: p[:, 1] - c[1], lambda p: p[:, 0] - c[0], "East from the centre (m)",
             "North from the centre (m)", "plan, enlarged"),
            (lambda p: (p[:, :2] - c[:2]) @ u, lambda p: p[:, 2] - c[2], "along the hole, horizontal (m)",
             "TVD from the centre (m)", "vertical section, enlarged"))):
        xr, yr, xe, ye = x_of(ref), y_of(ref), x_of(est), y_of(est)
        inr = (np.abs(xr) <= half_width) & (np.abs(yr) <= half_width)
        ine = (np.abs(xe) <= half_width) & (np.abs(ye) <= half_width)
        ax.plot(xr[inr], yr[inr], lw=3, color="0.75", label="reference")
        ax.plot(xe[ine], ye[ine], ".", ms=2.5, color="C0", label=f"{filter_name}, each epoch")
        ax.set_xlim(-half_width, half_width)
        ax.set_ylim(-half_width, half_width)
        ax.set_aspect("equal")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(name, fontsize=9)
    axs[2].invert_yaxis()
    for ax in axs:
        ax.grid(alpha=0.3)
        ax.legend(loc="lower left", fontsize=7, handlelength=1.2)
    fig.tight_layout()
    return fig


#: the simulation platform's stages: key, text, module, centre (x, y) in the diagram's units
_PLATFORM_BOXES = (
    ("plan", "well plan\n(Table 5-4)", "mwd.planning", (1.2, 3.0)),
    ("dynamics", "drilling dynamics\n(stands, connections)", "mwd.kinematics", (3.85, 3.0)),
    ("ideal", "error-free IMU and\nmagnetometer", "mwd.imu", (6.5, 3.0)),
    ("errors", "sensor errors\n(Table 5-1)", "mwd.sensors", (9.15, 3.0)),
    ("aiding", "aiding: MD, velocity,\nCUPT, ZUPT, heading,\noutages", "mwd.aiding", (3.85, 1.3)),
    ("alignment", "alignment\n(Table 5-2)", "mwd.alignment", (9.15, 1.3)),
    ("filter", "UKF / EKF\n(15 error states)", "mwd.filters", (6.5, 1.3)),
    ("results", "RMS tables,\nfigures", "mwd.metrics\nmwd.plots", (1.2, 1.3)),
)
#: its arrows: from, to, label (the data that flows)
_PLATFORM_ARROWS = (
    ("plan", "dynamics", "stations"),
    ("dynamics", "ideal", "true motion"),
    ("ideal", "errors", "ideal data"),
    ("dynamics", "aiding", "MD, modes"),
    ("errors", "alignment", "IMU, mag."),
    ("errors", "filter", "100 Hz IMU"),
    ("alignment", "filter", "initial state"),
    ("aiding", "filter", "1 Hz updates"),
    ("filter", "results", "estimates"),
    ("dynamics", "results", "reference"),
)


def diagram_platform():
    """The simulation platform's data flow (the thesis' Fig. 5-5 block diagram), with the modules of each stage.

    Returns
    -------
    matplotlib.figure.Figure
        One axis without frame: a box per stage (well plan, drilling
        dynamics, error-free IMU and magnetometer, sensor errors, aiding,
        alignment, filter, results), an arrow per data flow, the reference
        the errors are taken against dashed.
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyBboxPatch

    w, h = 2.0, 1.15
    fig, ax = plt.subplots(figsize=(10, 4.6))
    centre = {}
    for key, text, module, (x, y) in _PLATFORM_BOXES:
        truth = key in ("plan", "dynamics", "ideal")
        ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.03,rounding_size=0.12",
                                    fc="#e8f0fa" if truth else "#fdf1e3", ec="0.3", lw=1.0, gid=key))
        ax.text(x, y + 0.12, text, ha="center", va="center", fontsize=8.5)
        ax.text(x, y - h / 2 + 0.1, module, ha="center", va="bottom", fontsize=7, family="monospace",
                color="0.25")
        centre[key] = np.array([x, y])
    for a, b, label in _PLATFORM_ARROWS:
        p, q = centre[a], centre[b]
        style = dict(arrowstyle="-|>", color="0.2", lw=1.1, shrinkA=0, shrinkB=0)
        if (a, b) == ("filter", "results"):
            # under the aiding box: down, left, up
            start, end = p - [0.0, h / 2 + 0.05], q - [0.0, h / 2 + 0.05]
            style["connectionstyle"] = "bar,fraction=-0.07"
            m = np.array([(p[0] + q[0]) / 2, p[1] - h / 2 - 0.5])
        else:
            d = q - p
            # leave and enter each box at its edge
            s = min((w / 2 + 0.05) / abs(d[0]) if d[0] else np.inf, (h / 2 + 0.05) / abs(d[1]) if d[1] else np.inf)
            start, end = p + s * d, q - s * d
            m = (start + end) / 2
            if d[1] == 0:
                m = m + [0.0, 0.17]  # above a horizontal arrow
        dashed = (a, b) == ("dynamics", "results")
        if dashed:
            style.update(ls="--", connectionstyle="arc3,rad=0.25")
            m = m + [-0.35, 0.0]
        ax.annotate("", xy=end, xytext=start, gid=f"{a}->{b}", arrowprops=style)
        if label:
            ax.text(*m, label, ha="center", va="center", fontsize=7, color="0.2",
                    bbox=dict(fc="white", ec="none", pad=0.5))
    ax.set_xlim(0.0, 10.35)
    ax.set_ylim(0.0, 3.7)
    ax.set_aspect("equal")
    ax.axis("off")
    fig.tight_layout()
    return fig



def _ellipse(mean, cov, k=2.0, n=200):
    """Points (n, 2) of the ``k``-sigma contour of a 2-D Gaussian."""
    w, V = np.linalg.eigh(np.asarray(cov, float))
    a = np.linspace(0.0, 2.0 * np.pi, n)
    return np.asarray(mean, float) + k * (np.column_stack([np.cos(a), np.sin(a)]) * np.sqrt(np.maximum(w, 0))) @ V.T


def unscented_transform_figure(ut, X_mc, Y_mc, lin_mean, lin_cov, P_in):
    """The unscented transform of a tool-axis tilt: inputs and outputs, in degrees.

    Left: the attitude errors (East, North) with the Monte Carlo draws ``X_mc`` (k, 2), the
    2-sigma ellipse of ``P_in`` and the sigma points ``ut.X``. Right: inclination against
    azimuth of the draws ``Y_mc`` (k, 2), the images ``ut.Y`` of the sigma points, and the
    2-sigma ellipses and means of the draws, of the unscented transform ``ut``
    (:class:`mwd.filters.UnscentedTransform`) and of the linearization (``lin_mean`` (2,),
    ``lin_cov`` (2, 2)). Third panel: the three means and the image of the centre sigma point,
    enlarged. All inputs in radians.
    """
    import matplotlib.pyplot as plt

    from .units import DEG

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1.0, 1.15, 0.55]})
    a1.scatter(X_mc[:, 0] / DEG, X_mc[:, 1] / DEG, s=2, color="0.75", alpha=0.4, label="Monte Carlo draws")
    e = _ellipse(np.zeros(2), P_in) / DEG
    a1.plot(e[:, 0], e[:, 1], color="k", lw=1.2, label="2-sigma ellipse of P")
    a1.scatter(ut.X[:, 0] / DEG, ut.X[:, 1] / DEG, s=60, color="C3", marker="o", edgecolor="k", zorder=3,
               label="sigma points")
    a1.set_xlabel("attitude error East, phi_E (deg)")
    a1.set_ylabel("attitude error North, phi_N (deg)")
    a1.set_aspect("equal", adjustable="datalim")
    a1.set_title("input: attitude error")
    # output: azimuth on x, inclination on y
    sw = [1, 0]
    mc_mean = Y_mc.mean(axis=0)
    mc_cov = np.cov(Y_mc.T)
    a2.scatter(Y_mc[:, 1] / DEG, Y_mc[:, 0] / DEG, s=2, color="0.75", alpha=0.4, label="Monte Carlo images")
    means = []
    for (m, c, style, mk, name) in ((mc_mean, mc_cov, dict(color="k", lw=1.6), "+", "Monte Carlo"),
                                    (ut.mean, ut.cov, dict(color="C3", lw=1.6, ls="--"), "x", "unscented transform"),
                                    (lin_mean, lin_cov, dict(color="C0", lw=1.6, ls=":"), "D", "linearized (EKF)")):
        e = _ellipse(np.asarray(m)[sw], np.asarray(c)[np.ix_(sw, sw)]) / DEG
        a2.plot(e[:, 0], e[:, 1], label=f"{name}: 2-sigma ellipse", **style)
        a2.plot(m[1] / DEG, m[0] / DEG, marker=mk, ms=9, mew=1.8, mfc="none", color=style["color"], ls="none",
                label=f"{name}: mean", zorder=4)
        means.append((m, style["color"], mk, name))
    a2.scatter(ut.Y[:, 1] / DEG, ut.Y[:, 0] / DEG, s=60, color="C3", edgecolor="k", zorder=3,
               label="transformed sigma points")
    a2.set_xlabel("azimuth (deg)")
    a2.set_ylabel("inclination (deg)")
    a2.set_title("output: inclination and azimuth")
    a3.plot(ut.Y[0, 1] / DEG, ut.Y[0, 0] / DEG, ls="none", marker="o", ms=5, color="C3", mec="k",
            label="image of the centre point")
    for m, color, mk, name in means:
        a3.plot(m[1] / DEG, m[0] / DEG, ls="none", marker=mk, ms=11, mew=2, mfc="none", color=color, label=name)
    a3.set_xlabel("azimuth (deg)")
    a3.set_ylabel("inclination (deg)")
    a3.set_title("the means, enlarged")
    a3.margins(0.6)
    a3.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16))
    for ax in (a1, a2, a3):
        ax.grid(alpha=0.3)
    a1.legend(fontsize=8, loc="upper left", framealpha=0.9)
    a2.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)
    fig.tight_layout()
    return fig


def _box(ax, xy, w, h, text, color="0.92"):
    from matplotlib.patches import FancyBboxPatch

    x, y = xy
    ax.add_patch(FancyBboxPatch((x - w / 2, y - h / 2), w, h, boxstyle="round,pad=0.02", fc=color, ec="k", lw=1))
    ax.text(x, y, text, ha="center", va="center", fontsize=8.5)


def _arrow(ax, p, q, text="", **kw):
    ax.annotate("", xy=q, xytext=p, arrowprops=dict(arrowstyle="-|>", color="k", lw=1, **kw))
    if text:
        ax.text((p[0] + q[0]) / 2, (p[1] + q[1]) / 2 + 0.18, text, ha="center", va="bottom", fontsize=7.5)


def diagram_filter_cycle():
    """The filter cycle of :func:`mwd.filters.run_filter`: prediction over the IMU samples of an
    epoch, the epoch's updates by drilling mode, stacked, and the correction by ``[+]``."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 4.8))
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 5)
    ax.axis("off")
    blue, red, grey, green = "#dbe9f6", "#fbe3d6", "0.92", "#e2f0d9"
    _box(ax, (1.3, 4.3), 2.2, 0.9, "IMU increments\n$\\Delta\\theta_k$, $\\Delta v_k$ at 100 Hz", blue)
    _box(ax, (4.7, 4.3), 3.4, 0.9, "predict over the epoch's 100 samples:\nmechanization of the 31 sigma points (UKF)\n"
         "or of the estimate, with $\\Phi P \\Phi^T$ (EKF)", blue)
    _box(ax, (8.5, 4.3), 2.6, 0.9, "prior $\\hat x^-$, $P^-$\nat the epoch (every 1 s)", grey)
    _box(ax, (8.5, 2.5), 2.6, 1.0, "stacked update\n$K$, $P^+$,\n$\\hat x^+ = \\hat x^- \\boxplus K\\nu$", grey)
    _box(ax, (4.7, 2.5), 3.4, 0.9, "posterior $\\hat x^+$, $P^+$:\nthe start of the next prediction", green)
    _box(ax, (3.0, 0.75), 3.8, 1.1, "drilling, MD received:\nvelocity along the tool axis (eqs. 5.4-5.8)\n"
         "CUPT by minimum curvature", red)
    _box(ax, (7.4, 0.75), 3.6, 1.1, "stationary:\nZUPT (eq. 5.10), magnetometer heading\n"
         "(eq. 5.9), station coordinates once", red)
    ax.text(2.6, 1.55, "the epoch's measurements, by drilling mode", ha="center", fontsize=8, style="italic")
    _arrow(ax, (2.4, 4.3), (3.0, 4.3))
    _arrow(ax, (6.4, 4.3), (7.2, 4.3))
    _arrow(ax, (8.5, 3.85), (8.5, 3.0))
    _arrow(ax, (7.2, 2.5), (6.4, 2.5))
    _arrow(ax, (4.7, 2.95), (4.7, 3.85))
    _arrow(ax, (4.9, 1.3), (7.4, 2.0))
    _arrow(ax, (8.3, 1.3), (8.5, 2.0))
    fig.tight_layout()
    return fig


def filter_cycle_figure(t, prior, post, fired, kind_names, rows):
    """Standard deviations before and after each epoch's update, with the updates that fired.

    ``t`` (m,) epoch times (s); ``prior``, ``post`` (m, 15) the filter's standard deviations
    after the prediction and after the update (SI units); ``fired`` (m, K) bool, the update
    kinds of each epoch; ``kind_names`` (K,); ``rows`` a list of ``(label, index, scale)``:
    the panels to draw, each a state index of :data:`mwd.filters.STATE_NAMES` and the factor
    to the plotted unit named in ``label``.
    """
    import matplotlib.pyplot as plt

    n = len(rows)
    fig, axs = plt.subplots(n + 1, 1, figsize=(10, 2.0 * n + 1.6), sharex=True,
                            gridspec_kw={"height_ratios": [2.2] * n + [1.2]})
    for ax, (label, i, scale) in zip(axs, rows):
        tt = np.repeat(t, 2)
        yy = np.column_stack([prior[:, i], post[:, i]]).ravel() * scale
        ax.plot(tt, yy, color="0.6", lw=0.6, label="prediction up, update down")
        ax.plot(t, prior[:, i] * scale, ls="none", marker="^", ms=2.5, color="C1", alpha=0.7,
                label="after the prediction")
        ax.plot(t, post[:, i] * scale, ls="none", marker="v", ms=2.5, color="C0", alpha=0.7,
                label="after the update")
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0)
        ax.grid(alpha=0.3)
    axs[0].legend(fontsize=8, loc="lower left", bbox_to_anchor=(0.0, 1.02), ncol=3, frameon=False)
    ax = axs[-1]
    for c, name in enumerate(kind_names):
        k = np.nonzero(fired[:, c])[0]
        ax.plot(t[k], np.full(k.size, c), ls="none", marker="|", ms=6, color=f"C{c}")
    ax.set_yticks(range(len(kind_names)))
    ax.set_yticklabels(kind_names, fontsize=8)
    ax.set_ylim(-0.7, len(kind_names) - 0.3)
    ax.set_ylabel("update")
    ax.set_xlabel("time (s)")
    ax.grid(alpha=0.3, axis="x")
    fig.tight_layout()
    return fig



def nees_figure(average, groups=("position", "velocity", "attitude", "heading"), title=""):
    """Average NEES of each state group over time against its 95 % bounds (Bar-Shalom et al. 2001, sec. 5.4).

    ``average`` is :func:`mwd.consistency.average_nees`: index ``t_s`` (s);
    columns ``g``, ``g_lo``, ``g_hi`` for each group ``g``. One panel per
    group, logarithmic NEES axis, time in hours; the legend gives the share
    of epochs inside the bounds.
    """
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(len(groups), 1, figsize=(8, 1.9 * len(groups)), sharex=True, squeeze=False)
    t = average.index.to_numpy() / HOUR
    for ax, g in zip(axs[:, 0], groups):
        a, lo, hi = (average[c].to_numpy() for c in (g, f"{g}_lo", f"{g}_hi"))
        ok = np.isfinite(a)
        inside = np.mean((a[ok] >= lo[ok]) & (a[ok] <= hi[ok])) if ok.any() else np.nan
        ax.fill_between(t, lo, hi, color="0.85", step="mid", label="95 % bounds")
        ax.plot(t[ok], a[ok], lw=0.8, color="C0", label=f"average NEES ({100 * inside:.0f} % inside)")
        ax.set_yscale("log")
        ax.set_ylabel(f"{g}\nNEES")
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="upper right", fontsize=8)
    axs[-1, 0].set_xlabel("time (h)")
    if title:
        axs[0, 0].set_title(title)
    fig.tight_layout()
    return fig


def survey_sigma_figure(wells, columns=(("lateral", "lateral"), ("highside", "high side"), ("tvd", "TVD"))):
    """1-sigma position error of surveys against MD: one row per well, one panel per axis.

    ``wells`` maps a well's title to a mapping of curve label to a
    :func:`mwd.iscwsa.sigma_table` (index MD in m; columns ``highside``,
    ``lateral``, ``tvd`` in m). Labels starting with ``"welleng "`` are drawn
    as lines (the linearized model), the others as open markers (Monte Carlo
    draws), so that no curve hides another; a line and the markers of the
    same model (the label after ``"welleng "`` or ``"simulated "``) share a
    colour. The legend is below the panels.
    """
    import matplotlib.pyplot as plt

    def model_of(label):
        for p in ("welleng ", "simulated "):
            if label.startswith(p):
                return label[len(p):]
        return label

    colours = {}
    for curves in wells.values():
        for label in curves:
            colours.setdefault(model_of(label), f"C{len(colours)}")
    fig, axs = plt.subplots(len(wells), len(columns), figsize=(9, 2.7 * len(wells) + 0.8), squeeze=False)
    for row, (title, curves) in zip(axs, wells.items()):
        for ax, (col, name) in zip(row, columns):
            for k, (label, tab) in enumerate(curves.items()):
                md = tab.index.to_numpy()
                colour = colours[model_of(label)]
                if label.startswith("welleng "):
                    ax.plot(md, tab[col], lw=1.4, color=colour, label=label)
                else:
                    ax.plot(md, tab[col], ls="none", marker="o^sDv"[k % 5], ms=3.5, mfc="none", color=colour,
                            markevery=max(1, md.size // 25), label=label)
            ax.set_xlabel("MD (m)")
            ax.set_ylabel(f"1σ {name} (m)")
            ax.set_title(f"{title}: {name}", fontsize=9)
            ax.grid(alpha=0.3)
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig


def td_scatter_figure(errors_ne, ellipses, title=""):
    """The horizontal position errors of Monte Carlo draws at TD with 95 % ellipses.

    ``errors_ne`` (d, 2): North and East errors (m). ``ellipses`` maps a label
    to a horizontal covariance (2, 2) (m^2); each is drawn as its 95 %
    ellipse (``sqrt(chi2_2(0.95))`` = 2.45 sigma) and the label gets the
    share of draws inside it.
    """
    import matplotlib.pyplot as plt

    from .iscwsa import K95_2D, share_inside_ellipse

    e = np.asarray(errors_ne, float)
    fig, ax = plt.subplots(figsize=(5.6, 5.2))
    ax.plot(e[:, 1], e[:, 0], ".", ms=2.5, color="0.45", alpha=0.6, label=f"{e.shape[0]} draws")
    u = np.linspace(0, 2 * np.pi, 200)
    for k, (label, c) in enumerate(ellipses.items()):
        c = np.asarray(c, float)[:2, :2]
        w, v = np.linalg.eigh(c)
        pts = (v @ (np.sqrt(w)[:, None] * K95_2D * np.stack([np.cos(u), np.sin(u)]))).T
        share = share_inside_ellipse(e, c)
        ax.plot(pts[:, 1], pts[:, 0], lw=1.5, ls=("-", "--", ":")[k % 3], color=f"C{k}",
                label=f"95 % ellipse, {label} ({100 * share:.1f} % inside)")
    ax.set_xlabel("East error (m)")
    ax.set_ylabel("North error (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper left")
    if title:
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def shock_figure(errors, window, intervals=(), title=""):
    """Errors of several runs of one shock scenario around its shocks, one panel per quantity.

    ``errors`` maps a label (e.g. "without detection") to
    :func:`mwd.metrics.navigation_errors` of a run; ``window`` (t0, t1) in s;
    ``intervals`` the shock intervals (s) of the detector, shaded. Panels:
    horizontal position error (m), height error (m), inclination and
    azimuth errors (deg); one line per run, with a legend in each panel.
    """
    import matplotlib.pyplot as plt

    panels = (("horizontal position error (m)", lambda e: np.hypot(e.lat_m, e.lon_m)),
              ("height error (m)", lambda e: e.height_m),
              ("inclination error (deg)", lambda e: e.inclination_deg),
              ("azimuth error (deg)", lambda e: e.azimuth_deg))
    fig, axs = plt.subplots(len(panels), 1, figsize=(8.5, 7.2), sharex=True)
    styles = ("-", "--", ":")
    for ax, (name, f) in zip(axs, panels):
        for (label, e), ls, c in zip(errors.items(), styles, ("C3", "C0", "C2")):
            keep = (e.t_s >= window[0]) & (e.t_s <= window[1])
            ax.plot(e.t_s[keep], np.asarray(f(e))[keep.to_numpy()], ls, color=c, lw=1.0, label=label)
        for k, (a, b) in enumerate(intervals):
            if b >= window[0] and a <= window[1]:
                ax.axvspan(a, b, color="0.8", lw=0, label="shock interval" if k == 0 else None)
        ax.set_ylabel(name, fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=7)
    axs[-1].set_xlabel("time (s)")
    if title:
        axs[0].set_title(title)
    fig.tight_layout()
    return fig


def smoother_figure(errors, errors_smoothed, sigma, sigma_smoothed, window, outages=(), title="", linthresh=None):
    """Forward and smoothed position errors with their 1-sigma bands over a time window (s).

    ``errors``, ``errors_smoothed``: :func:`mwd.metrics.navigation_errors` of the
    forward and the smoothed estimates; ``sigma``, ``sigma_smoothed`` (n, 15) their
    standard deviations (``mwd.filters.Estimates.sigma``, East, North, Up first);
    ``window`` (t0, t1) s; ``outages`` shaded. One panel each for North, East and
    height; the bands are +-1 sigma about zero. ``linthresh`` (m): a symmetric-logarithmic
    error axis, linear within +-``linthresh``, for errors of centimetres and metres in one panel.
    """
    import matplotlib.pyplot as plt

    t = errors.t_s.to_numpy()
    m = (t >= window[0]) & (t <= window[1])
    fig, axs = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax, col, j, name in zip(axs, ("lat_m", "lon_m", "height_m"), (1, 0, 2), ("north", "east", "height")):
        s_f, s_s = sigma[m, j], sigma_smoothed[m, j]
        ax.fill_between(t[m], -s_f, s_f, color="C0", alpha=0.15, lw=0, label="forward ±1σ")
        ax.fill_between(t[m], -s_s, s_s, color="C1", alpha=0.35, lw=0, label="smoothed ±1σ")
        ax.plot(t[m], errors[col].to_numpy()[m], color="C0", lw=1.0, label="forward error")
        ax.plot(t[m], errors_smoothed[col].to_numpy()[m], color="C1", lw=1.0, ls="--", label="smoothed error")
        for a, b in outages:
            if b > window[0] and a < window[1]:
                ax.axvspan(a, b, color="0.85", zorder=0)
        ax.set_ylabel(f"{name} error (m)")
        if linthresh is not None:
            ax.set_yscale("symlog", linthresh=linthresh)
        ax.grid(alpha=0.3)
    axs[0].legend(loc="lower left", bbox_to_anchor=(0.0, 1.02), fontsize=8, ncol=4, frameon=False)
    axs[-1].set_xlabel("time (s)")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return fig


def interference_map(maps, inc_deg, azi_mag_deg, labels=None, vmax=2.0):
    """Azimuth RMS of each magnetic correction over hold inclination and magnetic azimuth, one panel each.

    ``maps``: ``{method: (n_inc, n_azi)}`` in degrees (:func:`mwd.interference.correction_map`).
    Each cell is annotated with its value; the method with the smallest value in a cell gets a star
    in that cell of its panel. Colours are clipped at ``vmax`` degrees.
    """
    import matplotlib.pyplot as plt

    names = list(maps)
    labels = labels or {m: m.replace("_", " ") for m in names}
    stack = np.stack([maps[m] for m in names])
    best = np.argmin(stack, axis=0)
    ncol = 2 if len(names) > 1 else 1
    nrow = -(-len(names) // ncol)
    fig, axs = plt.subplots(nrow, ncol, figsize=(3.6 * ncol + 1.0, 3.0 * nrow), sharex=True, sharey=True,
                            constrained_layout=True, squeeze=False)
    x = np.arange(len(azi_mag_deg))
    y = np.arange(len(inc_deg))
    for ax in axs.flat[len(names):]:
        ax.set_visible(False)
    for k, (ax, m) in enumerate(zip(axs.flat, names)):
        im = ax.pcolormesh(x, y, np.minimum(maps[m], vmax), vmin=0.0, vmax=vmax, cmap="viridis", shading="nearest")
        for i in y:
            for j in x:
                v = maps[m][i, j]
                star = "*" if best[i, j] == k else ""
                ax.text(j, i, f"{v:.2f}{star}", ha="center", va="center", fontsize=7,
                        color="white" if v < 0.6 * vmax else "black")
        ax.set_xticks(x, [f"{a:g}" for a in azi_mag_deg])
        ax.set_yticks(y, [f"{i:g}" for i in inc_deg])
        ax.set_title(labels[m], fontsize=9)
        if k // ncol == nrow - 1:
            ax.set_xlabel("magnetic azimuth (deg)")
        if k % ncol == 0:
            ax.set_ylabel("hold inclination (deg)")
    fig.colorbar(im, ax=axs, label="azimuth RMS (deg)", shrink=0.9)
    return fig


def angle_line_deg(a):
    """Angles (rad) as degrees in ``[0, 360)`` for a line plot, NaN where they wrap so the line breaks there.

    Parameters
    ----------
    a : (n,) array_like
        Angles along the plot's x axis (rad).

    Returns
    -------
    (n,) ndarray
        ``a`` in degrees modulo 360, with NaN at each sample that jumps by more than 180 deg from the one before.
    """
    d = np.mod(np.degrees(np.asarray(a, dtype=float)), 360)
    return np.where(np.abs(np.diff(d, prepend=d[0])) > 180, np.nan, d)


def heading_while_drilling_figure(epochs, panels, nees_labels, stops=None, goal_deg=None):
    """Azimuth RMS over the draws and the average heading NEES against time, one line per configuration.

    ``epochs``: :func:`mwd.heading.read_results`' per-epoch table (``label``, ``t_s``, ``azimuth_rms_deg``,
    ``nees_heading`` and its bounds ``nees_heading_lo``/``_hi``); ``panels`` a list of lists of labels, one
    azimuth panel each (so that no curve hides another); ``nees_labels`` the configurations of the NEES
    panel; ``stops`` (s, 2) the connections (s), shaded; ``goal_deg`` a horizontal line on the azimuth panels.
    """
    import matplotlib.pyplot as plt

    n = len(panels) + 1
    fig, axs = plt.subplots(n, 1, figsize=(8, 2.4 * n + 0.4), sharex=True, constrained_layout=True)
    styles = ["-", "--", "-.", ":"]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    order = list(dict.fromkeys([lab for p in panels for lab in p] + list(nees_labels)))
    style = {lab: dict(ls=styles[k % 4], color=colors[k % len(colors)], lw=1.2, alpha=0.9, label=lab)
             for k, lab in enumerate(order)}
    for ax, labs in zip(axs, panels):
        for lab in labs:
            e = epochs[epochs.label == lab]
            ax.plot(e.t_s / HOUR, e.azimuth_rms_deg, **style[lab])
        if goal_deg is not None:
            ax.axhline(goal_deg, color="k", lw=0.8, ls=(0, (1, 3)), label=f"{goal_deg:g} deg")
        ax.set_ylabel("azimuth RMS (deg)")
    ax = axs[-1]
    for lab in nees_labels:
        e = epochs[epochs.label == lab]
        ax.semilogy(e.t_s / HOUR, e.nees_heading, **style[lab])
    e = epochs[epochs.label == nees_labels[0]]
    ax.fill_between(e.t_s / HOUR, e.nees_heading_lo, e.nees_heading_hi, color="0.7", alpha=0.5,
                    label="95 % bounds")
    ax.set_ylabel("average heading NEES")
    ax.set_xlabel("time (h)")
    for ax in axs:
        for a, b in (() if stops is None else stops):
            ax.axvspan(a / HOUR, b / HOUR, color="0.94", lw=0)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=3, loc="upper right")
    return fig


def survey_methods_scatter_figure(errors, covariances):
    """TD horizontal errors of each survey method with the 95 % ellipse of its mean reported covariance.

    ``errors`` maps a method's label to its draws' North, East errors (d, 2) (m); ``covariances`` maps the
    same labels to reported horizontal covariances (d, 2, 2) or (2, 2) (m^2): the ellipse drawn is that of
    their mean, and the label gets the share of draws inside their own (per-draw) ellipse. One panel per
    method, on common axes.
    """
    import matplotlib.pyplot as plt

    from .iscwsa import K95_2D

    labels = list(errors)
    fig, axs = plt.subplots(1, len(labels), figsize=(3.2 * len(labels), 3.6), sharex=True, sharey=True,
                            squeeze=False)
    u = np.linspace(0, 2 * np.pi, 200)
    for k, (ax, label) in enumerate(zip(axs[0], labels)):
        e = np.asarray(errors[label], float)
        c = np.asarray(covariances[label], float)
        c_all = np.broadcast_to(c, (e.shape[0], 2, 2)) if c.ndim == 2 else c
        q = np.einsum("di,dij,dj->d", e, np.linalg.inv(c_all), e)
        share = float(np.mean(q <= K95_2D ** 2))
        ax.plot(e[:, 1], e[:, 0], ".", ms=3, color=f"C{k}", alpha=0.6, label=f"{e.shape[0]} draws")
        w, v = np.linalg.eigh(c_all.mean(axis=0))
        pts = (v @ (np.sqrt(w)[:, None] * K95_2D * np.stack([np.cos(u), np.sin(u)]))).T
        ax.plot(pts[:, 1], pts[:, 0], "k-", lw=1.2, label=f"95 % ellipse ({100 * share:.0f} % inside)")
        ax.set_title(label, fontsize=10)
        ax.set_xlabel("East error (m)")
        ax.set_aspect("equal", adjustable="box")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    axs[0, 0].set_ylabel("North error (m)")
    fig.tight_layout()
    return fig


def survey_budget_figure(table, columns=(("lateral_share", "lateral"), ("tvd_share", "TVD"))):
    """The 1-sigma (m) each shared error group adds at TD, as paired bars per axis.

    ``table``: :func:`mwd.survey_mode.budget_table` (rows ``without <group>``); one bar per group and axis.
    """
    import matplotlib.pyplot as plt

    rows = [i for i in table.index if i.startswith("without ")]
    groups = [i[len("without "):] for i in rows]
    y = np.arange(len(rows))
    fig, ax = plt.subplots(figsize=(6.4, 0.45 * len(rows) + 1.4))
    h = 0.38
    for k, (col, name) in enumerate(columns):
        ax.barh(y + (k - 0.5) * h, table.loc[rows, col], height=h, color=f"C{k}", label=name)
    ax.set_yticks(y, groups)
    ax.invert_yaxis()
    ax.set_xlabel("1σ added at TD (m)")
    ax.grid(axis="x", alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    return fig


def consistency_ablation_figure(tables, goal=90.0):
    """Share of kept epochs inside the NEES bounds (%) under each ablation, per group, one panel per case.

    ``tables``: case title -> :func:`mwd.ablation.term_table` (index the ablations' labels; columns
    ``(group, "with")`` and ``(group, "without")``). Each group has its own marker and colour, drawn a little
    above or below the row so none hides another; the dashed line of its colour is the scenario as it is
    (the share with every term), the grey line the goal.
    """
    import matplotlib.pyplot as plt

    groups = list(dict.fromkeys(g for g, _ in next(iter(tables.values())).columns))
    markers = "osD^v"
    fig, axs = plt.subplots(1, len(tables), figsize=(9.2, 0.42 * len(next(iter(tables.values()))) + 1.9),
                            sharey=True, squeeze=False)
    for ax, (title, t) in zip(axs[0], tables.items()):
        y = np.arange(len(t))
        for k, g in enumerate(groups):
            off = (k - (len(groups) - 1) / 2) * 0.16
            ax.plot(t[(g, "without")], y + off, markers[k % len(markers)], color=f"C{k}", ms=5,
                    label=f"{g}, with the change")
            ax.axvline(float(t[(g, "with")].iloc[0]), color=f"C{k}", ls="--", lw=0.9, alpha=0.8,
                       label=f"{g}, as it is")
        ax.axvline(goal, color="0.5", lw=2, alpha=0.5, label=f"goal ({goal:g} %)")
        ax.set_yticks(y, list(t.index))
        ax.set_xlim(0, 100)
        ax.set_xlabel("epochs inside the 95 % bounds (%)")
        ax.set_title(title)
        ax.grid(axis="x", alpha=0.3)
    axs[0, 0].invert_yaxis()
    handles, labels = axs[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.15, 1, 1))
    return fig


def nees_compare_figure(panels, drilling=None):
    """Average NEES over time of several runs of one scenario, one panel per state group.

    ``panels``: group -> {label: average}, each average in the form :func:`mwd.plots.nees_figure` takes
    (index ``t_s`` in s; columns ``g``, ``g_lo``, ``g_hi``); the 95 % bounds (grey) are the first's. Lines are
    semi-transparent and drawn in order, the first at the back. ``drilling`` (bool per kept epoch of the first
    average of the first panel), when given, marks the drilling epochs with ticks at the bottom of each panel.
    """
    import matplotlib.pyplot as plt
    from matplotlib.ticker import ScalarFormatter

    fig, axs = plt.subplots(len(panels), 1, figsize=(8, 2.3 * len(panels) + 0.4), sharex=True, squeeze=False)
    for ax, (g, averages) in zip(axs[:, 0], panels.items()):
        first = next(iter(averages.values()))
        t0 = first.index.to_numpy() / HOUR
        ax.fill_between(t0, first[f"{g}_lo"], first[f"{g}_hi"], color="0.8", label="95 % bounds")
        for k, (label, a) in enumerate(averages.items()):
            v = a[g].to_numpy()
            ok = np.isfinite(v)
            ax.plot(a.index.to_numpy()[ok] / HOUR, v[ok], lw=0.8, color=f"C{k}", alpha=0.75, label=label)
        if drilling is not None:
            d = np.asarray(drilling, bool)
            ax.plot(t0[d], np.full(d.sum(), 0.03), "|", color="k", ms=3, alpha=0.4, label="drilling",
                    transform=ax.get_xaxis_transform())
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(ScalarFormatter())
        ax.yaxis.set_minor_formatter(plt.NullFormatter())
        ax.set_ylabel(f"{g}\naverage NEES")
        ax.grid(alpha=0.3, which="both")
        ax.legend(loc="upper left", fontsize=7, ncol=2, framealpha=0.9)
    axs[-1, 0].set_xlabel("time (h)")
    fig.tight_layout()
    return fig


class _ReferencePath:
    """The reference path of a run as :func:`trajectory_figure` draws it, without the rest of the reference.

    ``pos_w`` holds the samples :func:`trajectory_figure` takes (every
    ``len // 5000``-th): fewer than 10,000, so that the figure, taking every
    ``len(self) // 5000``-th of these, takes every one of them again.
    """

    def __init__(self, ref):
        self.pos_w = np.ascontiguousarray(ref.pos_w[:: max(1, len(ref) // 5000)])
        self.origin = ref.origin

    def __len__(self):
        return len(self.pos_w)


def result_figure_data(res):
    """What :func:`save_result_figures` draws of a run, small enough to send to another process.

    Parameters
    ----------
    res : mwd.scenarios.Result
        A run.

    Returns
    -------
    types.SimpleNamespace
        With the attributes of ``res`` that the two figures read: ``errors``, ``filter_name``,
        ``estimates.pos`` (n, 3), ``ref`` (the decimated reference path, North/East/TVD in m, and the origin),
        ``scenario.name`` and ``scenario.aiding.outages``. :func:`save_result_figures` of it writes the
        same files as of ``res`` (about 2 MB for Case 1's 17,000 epochs, against the run's 600 MB).
    """
    from types import SimpleNamespace

    scn = res.scenario
    return SimpleNamespace(errors=res.errors, filter_name=res.filter_name,
                           estimates=SimpleNamespace(pos=np.asarray(res.estimates.pos)), ref=_ReferencePath(res.ref),
                           scenario=SimpleNamespace(name=scn.name, aiding=SimpleNamespace(outages=scn.aiding.outages)))
