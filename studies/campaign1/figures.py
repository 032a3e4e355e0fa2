"""Campaign 1's figures of one run (matplotlib, written next to its time series)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from studies.campaign1 import directions
from studies.campaign1.measures import COL, ROSE_BIN_DEG, ROSE_PLANES
from studies.campaign1.paths import I_LIMIT
from studies.physics import inertial


def _fig(w=6.0, h=4.2, **kw):
    from matplotlib.figure import Figure
    return Figure(figsize=(w, h), **kw)


def make_figures(outdir, rows, roses, cfg):
    A = np.asarray(rows, dtype=float)
    c = {n: A[:, k] for n, k in COL.items()}
    outdir = Path(outdir)
    lab = cfg["label"]
    # 3-D stress path
    fig = _fig(7.0, 5.5)
    ax = fig.add_subplot(111, projection="3d")
    if cfg["family"] == "rayleigh":
        x, y, lx, ly = 0.5 * (c["szz_kPa"] - c["sxx_kPa"]), c["szx_kPa"], "(σz−σx)/2 [kPa]", "τzx [kPa]"
    else:
        x, y, lx, ly = c["sxy_kPa"], c["syz_kPa"], "τxy [kPa]", "τyz [kPa]"
    ax.plot(x, y, c["p_kPa"], "k-", lw=0.6)
    ax.set_xlabel(lx)
    ax.set_ylabel(ly)
    ax.set_zlabel("p' [kPa]")
    ax.set_title(f"{lab}: 3-D stress path", fontsize=9)
    fig.savefig(outdir / "stress_path_3d.png", dpi=110)
    # ESRR vs eps*_eqv; von Mises vs p'; ESRR vs NDE
    for fname, xk, yk, xl, yl in (("esrr_vs_eqv.png", "eps_eqv", "ESRR", "ε*_eqv [-]", "ESRR = 1 − p'/p'0"),
                                  ("vonmises_vs_p.png", "p_kPa", "von_mises_kPa", "p' [kPa]", "von Mises [kPa]"),
                                  ("esrr_vs_nde.png", "NDE", "ESRR", "NDE = W/p'0 [-]", "ESRR")):
        fig = _fig()
        ax = fig.add_subplot(111)
        ax.plot(c[xk], c[yk], "k-", lw=0.7)
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
        ax.set_title(lab, fontsize=9)
        ax.grid(alpha=0.3)
        fig.savefig(outdir / fname, dpi=110)
    # Z vs time and vs p'
    fig = _fig(9.0, 4.0)
    ax = fig.add_subplot(121)
    ax.plot(c["t_s"], c["Z"], "k-", lw=0.7, label="Z")
    ax.plot(c["t_s"], c["Zm"], "b-", lw=0.7, label="Zm")
    ax.axhline(2.0, color="r", lw=0.6, ls=":")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("coordination number")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(122)
    pp = np.maximum(c["p_kPa"], 1e-7)
    ax.semilogx(pp, c["Z"], "k-", lw=0.7)
    ax.axhline(2.0, color="r", lw=0.6, ls=":")
    ax.set_xlabel("p' [kPa] (log)")
    ax.set_ylabel("Z")
    ax.grid(alpha=0.3, which="both")
    fig.suptitle(lab, fontsize=9)
    fig.savefig(outdir / "z_vs_time_and_p.png", dpi=110)
    # Phi_d vs time (quarter-cycle marks: zero and extreme strain positions)
    fig = _fig()
    ax = fig.add_subplot(111)
    ax.plot(c["t_s"], c["Phi_d"], "k-", lw=0.7)
    cyc = c["cycle"]
    q = np.abs(cyc * 4 - np.round(cyc * 4)) < 0.5 / max(1.0, 1.0 / (cfg["output_interval_s"] * cfg["frequency_hz"]) / 4)
    even = (np.round(cyc * 4).astype(int) % 2 == 0)
    ax.plot(c["t_s"][q & even], c["Phi_d"][q & even], "bo", ms=2.5, label="zero strain (cycle k/2)")
    ax.plot(c["t_s"][q & ~even], c["Phi_d"][q & ~even], "r^", ms=2.5, label="extreme strain (cycle k/2+1/4)")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("Φ_d (Eq. 2.10)")
    ax.legend(fontsize=7)
    ax.set_title(lab, fontsize=9)
    ax.grid(alpha=0.3)
    fig.savefig(outdir / "phid_vs_time.png", dpi=110)
    # f_s (and f_r) vs time
    fig = _fig()
    ax = fig.add_subplot(111)
    ax.plot(c["t_s"], c["f_s"], "k-", lw=0.7, label="f_s sliding")
    ax.plot(c["t_s"], c["f_r"], "g-", lw=0.7, label="f_r rolling limit")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("fraction of contacts")
    ax.legend(fontsize=8)
    ax.set_title(lab, fontsize=9)
    ax.grid(alpha=0.3)
    fig.savefig(outdir / "fs_vs_time.png", dpi=110)
    # inertial number
    fig = _fig()
    ax = fig.add_subplot(111)
    I = np.where(np.isfinite(c["I"]), c["I"], np.nan)
    ax.semilogy(c["t_s"], np.maximum(I, 1e-12), "k-", lw=0.6)
    ax.axhline(I_LIMIT, color="r", lw=0.6, ls=":")
    ax.axhline(inertial.I_LIMIT_PT, color="r", lw=0.6)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("I (Eq. 3.32)")
    ax.set_title(lab, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    fig.savefig(outdir / "inertial_vs_time.png", dpi=110)
    # rose diagrams
    tags = sorted([t for t in roses if t != "final"], key=lambda t: float(roses[t]["cycle"]))
    tags += ["final"] if "final" in roses else []
    nb = int(round(180.0 / ROSE_BIN_DEG))
    th = np.radians(np.arange(2 * nb) * ROSE_BIN_DEG + ROSE_BIN_DEG / 2)
    T = directions.tensors(c)["sigma"]
    fig = _fig(2.2 * len(tags) + 1, 7.0, constrained_layout=True)
    for col, t in enumerate(tags):
        k_row = int(np.argmin(np.abs(c["t_s"] - float(roses[t]["t_s"])))) if "t_s" in roses[t] else None
        for row, pl in enumerate(ROSE_PLANES):
            ax = fig.add_subplot(3, len(tags), row * len(tags) + col + 1, projection="polar")
            sh = np.asarray(roses[t][pl]["share"])
            ax.bar(th, np.concatenate([sh, sh]), width=np.radians(ROSE_BIN_DEG), color="0.5", edgecolor="k", lw=0.3)
            if k_row is not None:   # the in-plane sigma_1 direction at the snapshot (red)
                a1 = np.radians(float(directions.plane_angle_deg(T[k_row], pl)))
                ax.plot([a1, a1 + np.pi], [sh.max()] * 2, "r-", lw=1.0)
            ax.set_xticklabels([])
            ax.set_yticklabels([])
            if row == 0:
                ax.set_title(f"{t}: c={roses[t]['cycle']:.2f}", fontsize=7)
            if col == 0:
                ax.set_ylabel(pl, fontsize=8)
    fig.suptitle(f"{lab}: contact-normal roses (share per 10° bin; plane xy from +x, yz from +y, zx from +z; "
                 "red: the in-plane σ1 direction)",
                 fontsize=8)
    fig.savefig(outdir / "rose.png", dpi=100)


