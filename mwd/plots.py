"""Figures shared by the chapter 5 notebooks and ``python -m mwd simulate``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from . import earth
from .units import HOUR

_PANELS = (
    ("position error (m)", ("lat_m", "lon_m", "height_m"), ("north", "east", "height")),
    ("velocity error (m/s)", ("vn_mps", "ve_mps", "vd_mps"), ("north", "east", "down")),
    ("attitude error (deg)", ("inclination_deg", "toolface_deg", "azimuth_deg"), ("inclination", "toolface", "azimuth")),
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
