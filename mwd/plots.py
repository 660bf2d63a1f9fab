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
