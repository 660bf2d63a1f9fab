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
