"""Campaign 2's figures, of the thesis's kinds (ch. 5): tau-gamma, p'-gamma and tau-p' curves;
layer profiles; the shear band against strain; Phi_d, f_s, Z and D_c against strain (or cycle);
the strain-fabric and stress-fabric angles; the zx volume-fraction map."""
from __future__ import annotations

import numpy as np

from studies.campaign2.measures import COL


def pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def save(plt, fig, path, title=None):
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _x(cfg, R):
    if cfg["programme"] == "monotonic":
        return 100 * R[:, COL["gamma"]], "gamma [%]"
    return R[:, COL["cycle"]], "cycle [-]"


def stress_figure(out, cfg, R):
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(13, 4))
    g = 100 * R[:, COL["gamma"]]
    ax[0].plot(g, R[:, COL["tau_kPa"]], lw=0.8)
    ax[0].set(xlabel="gamma [%]", ylabel="tau = sigma_zx, cube [kPa]")
    ax[1].plot(g, R[:, COL["p_kPa"]], lw=0.8)
    ax[1].set(xlabel="gamma [%]", ylabel="p' cube [kPa]")
    ax[2].plot(R[:, COL["p_kPa"]], R[:, COL["tau_kPa"]], lw=0.8)
    ax[2].set(xlabel="p' [kPa]", ylabel="tau [kPa]")
    for a in ax:
        a.grid(alpha=0.3)
    save(plt, fig, out / "stress_paths.png", f"{cfg['label']}: undrained simple shear (compression-positive)")


def _profile_outputs(cfg, n):
    if cfg["programme"] == "monotonic":
        step = 1.0 / cfg["output_strain"]
        ks = [int(round(p / 100 * step)) for p in (5, 10, 20, 30, 40, 60, 80, 100)]
    else:
        per = cfg["outputs_per_cycle"]
        ks = [c * per + per // 4 for c in range(int(cfg["cycles"]))]
    return [k for k in ks if 0 < k < n]


def layer_figure(out, cfg, info, st, R):
    plt = pyplot()
    L = st["layers"]
    nl = len(L[0][0])
    z = (np.arange(nl) + 0.5) / nl
    fig, ax = plt.subplots(1, 3, figsize=(13, 4.5), sharey=True)
    ks = _profile_outputs(cfg, len(L))
    cmap = plt.get_cmap("viridis")
    for i, k in enumerate(ks):
        c = cmap(i / max(1, len(ks) - 1))
        lab = f"{100 * R[k, COL['gamma']]:.0f} %" if cfg["programme"] == "monotonic" else \
            f"cycle {R[k, COL['cycle']]:.2f}"
        ax[0].plot(np.asarray(L[k][1]) / info["height_m"], z, color=c, label=lab)
        ax[1].plot(np.asarray(L[k][0]), z, color=c)
        ax[2].plot(L[k][2], z, color=c)
    ax[0].set(xlabel="u_x / H [-]", ylabel="z / H (0: bottom wall)")
    ax[1].set(xlabel="v_x [m/s]")
    ax[2].set(xlabel="solid fraction [-]")
    ax[0].legend(fontsize=7)
    for a in ax:
        a.grid(alpha=0.3)
    save(plt, fig, out / "layer_profiles.png", f"{cfg['label']}: profiles over {nl} layers")


def band_figure(out, cfg, info, bands):
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 4))
    g = np.array([100 * b[1] for b in bands]) if cfg["programme"] == "monotonic" else \
        np.array([b[0] / cfg["outputs_per_cycle"] for b in bands])
    z = np.array([np.nan if b[2] is None else b[2] for b in bands])
    w = np.array([np.nan if b[3] is None else b[3] for b in bands])
    if len(g):
        ax.errorbar(g, z, yerr=0.5 * w * info["d_m"] / info["height_m"], fmt="o", ms=3, lw=0.5)
    ax.set(xlabel="gamma [%]" if cfg["programme"] == "monotonic" else "cycle [-]", ylabel="band z / H",
           ylim=(0, 1), title="shear band: centre, bar = width (none: Couette-like)")
    ax.grid(alpha=0.3)
    save(plt, fig, out / "shear_band.png")


def indices_figure(out, cfg, st, R):
    plt = pyplot()
    x, xl = _x(cfg, R)
    fig, ax = plt.subplots(2, 3, figsize=(13, 7))
    for a, (name, lab) in zip(ax.flat, (("Phi_d", "Phi_d (cube)"), ("f_s", "f_s (cube)"), ("Z", "Z (whole)"),
                                        ("angle_de1_phi1_deg", "(d eps)_1 - Phi_1 [deg]"),
                                        ("angle_s1_phi1_deg", "sigma_1 - Phi_1 [deg]"))):
        a.plot(x, R[:, COL[name]], lw=0.7)
        a.set(xlabel=xl, ylabel=lab)
        a.grid(alpha=0.3)
    dc = st["dc"]
    a = ax.flat[5]
    if dc:
        xs = [100 * d["gamma"] if cfg["programme"] == "monotonic" else d["cycle"] for d in dc]
        a.plot(xs, [d["D_c"] for d in dc], "o-", ms=3)
    a.set(xlabel=xl, ylabel="D_c / R50 (cube)")
    a.grid(alpha=0.3)
    save(plt, fig, out / "indices.png", f"{cfg['label']}: fabric and structure")


def map_figure(out, cfg, info, st):
    if not st["maps"]:
        return
    plt = pyplot()
    fig, axes = plt.subplots(1, len(st["maps"]), figsize=(4.5 * len(st["maps"]), 6), squeeze=False)
    for ax, m in zip(axes[0], st["maps"]):
        _map(fig, ax, info, m)
    save(plt, fig, out / "zx_volume_fraction.png")


def _map(fig, ax, info, m):
    M = np.asarray(m["phi"])
    im = ax.imshow(M, origin="lower", extent=(0, info["width_m"] * 1e3, 0, info["height_m"] * 1e3), aspect="auto",
                   cmap="viridis")
    fig.colorbar(im, ax=ax, label="solid fraction")
    ax.set(xlabel="x [mm]", ylabel="z [mm] (bottom wall at 0)", title=m["what"])


def run_figures(out, cfg, info, st, rows, bands):
    R = np.asarray(rows, dtype=float)
    stress_figure(out, cfg, R)
    layer_figure(out, cfg, info, st, R)
    band_figure(out, cfg, info, bands)
    indices_figure(out, cfg, st, R)
    map_figure(out, cfg, info, st)
