"""Principal directions of campaign 1's tensors (thesis Fig. 4.29-4.37), from a run's time series.

Tensors, all compression-positive so that "major" is the most compressive direction:
- sigma: the Love-Weber stress (columns s.._kPa);
- eps: the strain, eps_ii = -ln F_ii and eps_ij = -(F_ij + F_ji)/2 for the shear columns
  (gxy = F[1,0], gyz = F[1,2], gzx = F[0,2]; the other off-diagonal terms are zero on these paths);
- Phi: the fabric tensor <n n> (Eq. 2.8; columns Phi_..);
- d_sigma, d_eps, d_Phi: their increments over one output interval (ending at the output).

On each plane (xy from +x towards +y, yz from +y towards +z, zx from +z towards +x: the roses'
convention) the major direction of the in-plane 2x2 block is 0.5 atan2(2 T_ab, T_aa - T_bb),
folded to (-90, 90] degrees. In 3-D the major axes are compared by the angle between them, in
[0, 90] degrees (axes have no sense)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from engine_ext.atomic_io import atomic_write_text

from studies.campaign1.measures import ROSE_PLANES, collapse_index
from studies.physics.fabric import axis_angle_deg, major_direction

TENSORS = ("sigma", "eps", "Phi", "d_sigma", "d_eps", "d_Phi")


def tensors(c):
    """{name: (n, 3, 3) array} from the time-series columns c (name -> array); Phi and d_Phi
    only when the series stores the fabric tensor."""
    n = len(c["t_s"])
    S = np.zeros((n, 3, 3))
    for (i, j), k in {(0, 0): "sxx", (1, 1): "syy", (2, 2): "szz", (0, 1): "sxy", (1, 2): "syz", (2, 0): "szx"}.items():
        S[:, i, j] = S[:, j, i] = c[k + "_kPa"]
    E = np.zeros((n, 3, 3))
    E[:, 0, 0], E[:, 1, 1], E[:, 2, 2] = c["exx"], c["eyy"], c["ezz"]
    for (i, j), k in {(0, 1): "gxy", (1, 2): "gyz", (2, 0): "gzx"}.items():
        E[:, i, j] = E[:, j, i] = -0.5 * c[k]
    out = dict(sigma=S, eps=E)
    if "Phi_xx" in c:
        P = np.zeros((n, 3, 3))
        for (i, j), k in {(0, 0): "xx", (1, 1): "yy", (2, 2): "zz", (0, 1): "xy", (1, 2): "yz", (2, 0): "zx"}.items():
            P[:, i, j] = P[:, j, i] = c["Phi_" + k]
        out["Phi"] = P
    for k in list(out):
        d = np.zeros_like(out[k])
        d[1:] = np.diff(out[k], axis=0)
        out["d_" + k] = d
    return out


def plane_angle_deg(T, plane):
    """Major in-plane direction of T (..., 3, 3) on plane ('xy', 'yz', 'zx'), in (-90, 90]."""
    a, b = ROSE_PLANES[plane]
    th = 0.5 * np.degrees(np.arctan2(2.0 * T[..., a, b], T[..., a, a] - T[..., b, b]))
    return np.where(th <= -90.0, th + 180.0, th)


def _tilt_from_z(T):
    v = major_direction(T)
    return axis_angle_deg(v, np.array([0.0, 0.0, 1.0]))


def analyse(c, liquefied=True):
    """(per-output angles {f'{tensor}_{plane}_deg': array}, findings dict) of a time series; the
    angles just before liquefaction only for a run that liquefied."""
    T = tensors(c)
    ang = {f"{k}_{pl}_deg": plane_angle_deg(T[k], pl) for k in T for pl in ROSE_PLANES}
    for k in ang:
        if k.startswith("d_"):
            ang[k][0] = np.nan                                      # no increment before the first output
    res = dict(initial_tilt_from_z_deg={k: _tilt_from_z(T[k][0]) for k in ("sigma", "Phi") if k in T},
               initial_plane_angle_deg={f"{k}_{pl}": float(plane_angle_deg(T[k][0], pl))
                                        for k in ("sigma", "Phi") if k in T for pl in ROSE_PLANES})
    j = collapse_index(c["p_kPa"])
    if liquefied and j is not None and j >= 1 and "Phi" in T:
        # just before liquefaction: the output at the start of the collapse, increments over the interval before it
        res["before_liquefaction"] = dict(
            cycle=float(c["cycle"][j]), p_kPa=float(c["p_kPa"][j]),
            d_eps1_to_d_Phi1_deg=axis_angle_deg(major_direction(T["d_eps"][j]), major_direction(T["d_Phi"][j])),
            d_sigma1_to_d_Phi1_deg=axis_angle_deg(major_direction(T["d_sigma"][j]), major_direction(T["d_Phi"][j])),
            eps1_to_Phi1_deg=axis_angle_deg(major_direction(T["eps"][j]), major_direction(T["Phi"][j])),
            sigma1_to_Phi1_deg=axis_angle_deg(major_direction(T["sigma"][j]), major_direction(T["Phi"][j])))
    if "Phi" in T:
        # the same angles at every output, averaged per cycle: how the axes approach one another
        dd = [axis_angle_deg(major_direction(T["d_eps"][k]), major_direction(T["d_Phi"][k])) for k in range(1, len(c["t_s"]))]
        res["mean_d_eps1_to_d_Phi1_deg_per_cycle"] = _per_cycle(c["cycle"][1:], np.asarray(dd))
    return ang, res


def _nan_to_none(x):
    if isinstance(x, dict):
        return {k: _nan_to_none(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_nan_to_none(v) for v in x]
    return None if isinstance(x, float) and not math.isfinite(x) else x


def _per_cycle(cyc, v):
    out = {}
    for k in range(int(math.floor(cyc[-1])) + 1):
        m = (cyc > k) & (cyc <= k + 1)
        if m.any():
            out[str(k + 1)] = float(np.nanmean(v[m]))
    return out


def half_cycle_phid(c):
    """(cycles, Phi_d, ESRR) at every half cycle (zero-strain positions k/2)."""
    cyc = c["cycle"]
    ks = np.arange(0, int(math.floor(cyc[-1] * 2)) + 1)
    idx = np.unique([int(np.argmin(np.abs(cyc - k / 2.0))) for k in ks])
    return cyc[idx], c["Phi_d"][idx], c["ESRR"][idx]


def write(outdir, rows, columns, label="", figures=True, liquefied=True):
    """directions.csv, directions.json and the figures directions.png and phid_halfcycle.png;
    returns the findings without the half-cycle series (for summary.json)."""
    outdir = Path(outdir)
    A = np.asarray(rows, dtype=float)
    c = {n: A[:, k] for k, n in enumerate(columns)}
    ang, res = analyse(c, liquefied)
    names = list(ang)
    hdr = ["# principal directions (degrees, folded to (-90, 90]) on planes xy (from +x to +y), yz (from +y "
           "to +z), zx (from +z to +x) of the compression-positive tensors; d_ = increment over the output "
           "interval ending at the row; see studies/campaign1/directions.py", "cycle," + ",".join(names)]
    body = [",".join([f"{c['cycle'][k]:.6g}"] + [f"{ang[n][k]:.4f}" for n in names]) for k in range(len(A))]
    atomic_write_text(outdir / "directions.csv", "\n".join(hdr + body) + "\n")
    hc, phid, esrr = half_cycle_phid(c)
    res["conventions"] = "degrees; compression-positive tensors; planes as the roses"
    full = dict(res, phi_d_half_cycles=dict(cycle=hc.tolist(), Phi_d=phid.tolist(), ESRR=esrr.tolist()))
    atomic_write_text(outdir / "directions.json", json.dumps(_nan_to_none(full), indent=1, sort_keys=True,
                                                             allow_nan=False))
    if figures:
        _figures(outdir, c, ang, hc, phid, esrr, label)
    return _nan_to_none(res)


def _figures(outdir, c, ang, hc, phid, esrr, label):
    from matplotlib.figure import Figure
    fig = Figure(figsize=(9.0, 8.0), constrained_layout=True)
    style = dict(sigma=("k", "-"), eps=("b", "-"), Phi=("r", "-"), d_sigma=("k", ":"), d_eps=("b", ":"),
                 d_Phi=("r", ":"))
    for row, pl in enumerate(ROSE_PLANES):
        ax = fig.add_subplot(3, 1, row + 1)
        for k, (col, ls) in style.items():
            key = f"{k}_{pl}_deg"
            if key in ang and not (k == "d_Phi" and "Phi_xx" not in c):
                ax.plot(c["cycle"], ang[key], color=col, ls=ls, lw=0.6 if k.startswith("d_") else 1.0,
                        label=k.replace("_", " "), marker="." if k.startswith("d_") else None, ms=1.5)
        ax.set_ylim(-92, 92)
        ax.set_yticks([-90, -45, 0, 45, 90])
        ax.set_ylabel(f"{pl}: major direction [°]")
        ax.grid(alpha=0.3)
        if row == 0:
            ax.legend(fontsize=6, ncol=6)
    ax.set_xlabel("cycle")
    fig.suptitle(f"{label}: principal directions on each plane (compression-positive; increments dotted)", fontsize=8)
    fig.savefig(outdir / "directions.png", dpi=110)
    fig = Figure(figsize=(9.0, 3.6), constrained_layout=True)
    ax = fig.add_subplot(121)
    ax.plot(hc, phid, "ko-", ms=2.5, lw=0.6)
    ax.set_xlabel("cycle (every half cycle: zero strain)")
    ax.set_ylabel("Φ_d (Eq. 2.10)")
    ax.grid(alpha=0.3)
    ax = fig.add_subplot(122)
    ax.plot(esrr, phid, "ko-", ms=2.5, lw=0.6)
    ax.set_xlabel("ESRR = 1 − p'/p'0")
    ax.set_ylabel("Φ_d")
    ax.grid(alpha=0.3)
    fig.suptitle(f"{label}: Φ_d every half cycle", fontsize=8)
    fig.savefig(outdir / "phid_halfcycle.png", dpi=110)
