"""Figures of the angle-of-repose scene (matplotlib, no display): one run's heap profile with
the fitted line, a picture of the heap, its history; the sweep's angle against mu_r."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from studies.repose.measures import COL


def _fig(w=6.0, h=4.2, **kw):
    from matplotlib.figure import Figure
    return Figure(figsize=(w, h), **kw)


def heap_figures(outdir: Path, cfg, info, x, r, prof, fit, rows):
    mm = 1e3
    # profile and fit
    fig = _fig()
    ax = fig.add_subplot(111)
    rc = prof["centres_m"] * mm
    for k, hs in enumerate(prof["height_by_sector_m"]):
        ax.plot(rc, hs * mm, "-", color="0.75", lw=0.7, label="per sector" if k == 0 else None)
    ax.plot(rc, prof["height_m"] * mm, "ko", ms=3.5, label="sector mean")
    n, t = cfg["n_bins"], cfg["trim_bins"]
    ax.plot(rc[:t], prof["height_m"][:t] * mm, "o", mfc="w", mec="k", ms=3.5)
    ax.plot(rc[n - t:], prof["height_m"][n - t:] * mm, "o", mfc="w", mec="k", ms=3.5, label="trimmed bins")
    if math.isfinite(fit["slope"]):
        xs = np.array(fit["fit_range_m"])
        ax.plot(xs * mm, (fit["intercept_m"] + fit["slope"] * xs) * mm, "r-", lw=1.5,
                label=f"fit: {fit['angle_deg']:.2f}° ± {fit['angle_fit_error_deg']:.2f}°")
    ax.axvline(cfg["cylinder_radius_m"] * mm, color="b", ls=":", lw=0.8, label="cylinder radius")
    ax.set_xlabel("distance from the cylinder axis r [mm]")
    ax.set_ylabel("surface height above the base [mm]")
    ax.set_title(f"{cfg['label']}: thesis {cfg['thesis_angle_deg']}°", fontsize=9)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(outdir / "heap_profile.png", dpi=130)
    # a picture: a side view of the slice |y| < 1.5 d through the axis, and the top view, coloured by height
    fig = _fig(10.0, 4.0)
    rel = x - np.asarray(info["axis_m"])
    d = cfg["diameter_m"]
    sl = np.abs(rel[:, 1]) < 1.5 * d
    ax = fig.add_subplot(1, 2, 1)
    sc = ax.scatter(rel[sl, 0] * mm, rel[sl, 2] * mm, c=rel[sl, 2] * mm, s=9, cmap="viridis", linewidths=0)
    xs = np.linspace(-prof["toe_m"], prof["toe_m"], 3)
    ax.plot(xs * mm, (fit["intercept_m"] + fit["slope"] * np.abs(xs)) * mm, "r-", lw=0.8, label="fitted cone")
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("z [mm]")
    ax.set_title("side view, slice |y| < 1.5 d", fontsize=8)
    ax.legend(fontsize=7)
    ax = fig.add_subplot(1, 2, 2)
    o = np.argsort(rel[:, 2])
    sc = ax.scatter(rel[o, 0] * mm, rel[o, 1] * mm, c=rel[o, 2] * mm, s=5, cmap="viridis", linewidths=0)
    ax.set_aspect("equal")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_title("top view", fontsize=8)
    fig.colorbar(sc, ax=ax, label="height z [mm]", shrink=0.9)
    fig.suptitle(f"heap, {cfg['label']} ({len(r)} particles)", fontsize=9)
    fig.savefig(outdir / "heap.png", dpi=130)
    # history
    fig = _fig(6.0, 5.0)
    t = rows[:, COL["t_s"]]
    ax = fig.add_subplot(211)
    ax.semilogy(t, np.maximum(rows[:, COL["ke_ratio"]], 1e-12), "k-", lw=0.8)
    ax.axhline(cfg["rest_fraction"], color="r", ls=":", lw=0.8)
    ax.set_ylabel("KE / peak of phase")
    ax2 = fig.add_subplot(212, sharex=ax)
    ax2.plot(t, rows[:, COL["angle_deg"]], "k-", lw=0.8)
    ax2.set_ylabel("angle [deg]")
    ax2.set_xlabel("t [s]")
    for p, c in ((1, "b"), (2, "g")):
        on = np.nonzero(rows[:, COL["phase"]] >= p)[0]
        if len(on):
            for a in (ax, ax2):
                a.axvline(t[on[0]], color=c, ls="--", lw=0.6)
    fig.tight_layout()
    fig.savefig(outdir / "history.png", dpi=130)


def sweep_figure(path: Path, points, thesis, calibration=None):
    """Angle against mu_r per campaign: points = [(campaign, mu_r, angle, error, spread)]."""
    fig = _fig()
    ax = fig.add_subplot(111)
    marks = {1: "ko", 2: "bs", 3: "r^"}
    for c in sorted({p[0] for p in points}):
        P = np.array([p[1:] for p in points if p[0] == c], dtype=float)
        err = np.hypot(P[:, 2], np.nan_to_num(P[:, 3]))
        ax.errorbar(P[:, 0], P[:, 1], yerr=err, fmt=marks.get(c, "k.")[0] + ".", ms=3, lw=0.6, capsize=2, alpha=0.6)
        mus = np.unique(P[:, 0])
        means = [P[P[:, 0] == m, 1].mean() for m in mus]
        ax.plot(mus, means, marks.get(c, "k.") + "-", ms=4, lw=0.9, label=f"campaign {c} particles (mean over seeds)")
    for c, (mur, ang) in thesis.items():
        ax.plot([mur], [ang], marks.get(c, "k.")[0] + "*", ms=12, mfc="none", label=f"thesis, campaign {c}")
    if calibration is not None and calibration.get("mu_rolling") is not None:
        ax.axhline(calibration["target_deg"], color="0.5", ls=":", lw=0.8)
        ax.axvline(calibration["mu_rolling"], color="0.5", ls=":", lw=0.8)
    ax.set_xlabel("rolling friction coefficient μ_r")
    ax.set_ylabel("angle of repose [deg]")
    ax.legend(fontsize=7)
    ax.set_title("each run: fit error and azimuthal spread combined; line: mean over seeds", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
