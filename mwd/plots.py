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
