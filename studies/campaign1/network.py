"""Campaign 1's contact-network snapshots and force-chain pictures (thesis Fig. 4.19-4.21).

A snapshot (network/<tag>.npz, one per rose snapshot) holds, per force-carrying contact, the
centre of particle i, the branch vector from i to j (periodic images resolved by the engine)
and the normal force, with the cell and the cycle. The picture draws the contacts of a slab
two diameters thick through the middle of the cell, on the xz and yz planes, each as a
segment between the two centres, its width and colour scaled by the normal force over the
snapshot's mean: the strong chains stand out as the thick dark lines (the thesis's convention
of colouring by normal force)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from engine_ext.atomic_io import atomic_savez

SLAB_DIAMETERS = 2.0           # slab thickness, in mean particle diameters
PLANES = {"xz": (0, 2, 1), "yz": (1, 2, 0)}   # (horizontal axis, vertical axis, normal to the slab)


def save(path, sim, cycle):
    c = sim.contacts()
    fn = np.asarray(c["normal_force_N"], dtype=float)
    keep = fn > 0.0
    x = np.asarray(sim.positions_m, dtype=float)
    i = np.asarray(c["i"], dtype=np.int64)[keep]
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    atomic_savez(path, dict(
        centre_i_m=x[i], branch_m=np.asarray(c["branch_m"], dtype=float)[keep], normal_force_N=fn[keep],
        cell_H_m=np.asarray(sim.cell_H_m, dtype=float), cycle=np.asarray(float(cycle)),
        mean_diameter_m=np.asarray(2.0 * float(np.mean(np.asarray(sim.radii_m)))),
        units=np.asarray("m, N; branch from the centre of i to the centre of j")))


def load(path):
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def _segments(net, plane):
    a, b, nrm = PLANES[plane]
    H = net["cell_H_m"]
    mid = 0.5 * (H[:, 0] + H[:, 1] + H[:, 2])          # the cell's centre (walls: the box's)
    half = 0.5 * SLAB_DIAMETERS * float(net["mean_diameter_m"])
    xm = net["centre_i_m"] + 0.5 * net["branch_m"]      # contact point (midpoint of the branch)
    sel = np.abs(xm[:, nrm] - mid[nrm]) <= half
    p0 = net["centre_i_m"][sel]
    p1 = p0 + net["branch_m"][sel]
    return np.stack([p0[:, [a, b]], p1[:, [a, b]]], axis=1), net["normal_force_N"][sel]


def figure(outdir, tags=None, title=""):
    """network.png in outdir from its network/*.npz snapshots (tags: which, in cycle order;
    default the first, the 11th-cycle start when present, and the final one). Returns the path
    or None when there are no snapshots."""
    from matplotlib.collections import LineCollection
    from matplotlib.figure import Figure
    outdir = Path(outdir)
    files = {p.stem: p for p in sorted((outdir / "network").glob("*.npz"))}
    if not files:
        return None
    nets = {t: load(p) for t, p in files.items()}
    if tags is None:
        order = sorted(nets, key=lambda t: float(nets[t]["cycle"]))
        tags = [order[0]] + [t for t in order if 10.0 <= float(nets[t]["cycle"]) <= 10.3][:1] + \
               ([order[-1]] if order[-1] != order[0] else [])
    fig = Figure(figsize=(3.3 * len(tags), 6.6), constrained_layout=True)
    for col, t in enumerate(tags):
        net = nets[t]
        fmean = float(np.mean(net["normal_force_N"])) if len(net["normal_force_N"]) else 1.0
        for row, plane in enumerate(PLANES):
            ax = fig.add_subplot(2, len(tags), row * len(tags) + col + 1)
            seg, fn = _segments(net, plane)
            r = fn / max(fmean, 1e-300)
            lc = LineCollection(seg, linewidths=0.3 + 1.2 * np.minimum(r, 4.0), cmap="inferno_r",
                                norm=None)
            lc.set_array(np.minimum(r, 4.0))
            lc.set_clim(0.0, 4.0)
            ax.add_collection(lc)
            ax.autoscale()
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_xlabel(plane[0] + " →", fontsize=7)
            ax.set_ylabel(plane[1] + " →", fontsize=7)
            ax.set_title(f"{t}: cycle {float(net['cycle']):.2f}, {plane} slab\n{len(fn)} contacts, "
                         f"mean f_n {fmean:.3g} N", fontsize=7)
            if col == len(tags) - 1:
                fig.colorbar(lc, ax=ax, shrink=0.7, label="f_n / mean f_n")
    fig.suptitle(f"{title}: contact network, slab {SLAB_DIAMETERS:g} d thick through the centre, "
                 "width and colour by normal force", fontsize=8)
    out = outdir / "network.png"
    fig.savefig(out, dpi=110)
    return out
