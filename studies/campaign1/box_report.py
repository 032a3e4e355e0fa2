"""The report of the thesis-box study (issue 27): results/campaign1_box/report.json, tables.md
and the figures, from the specimens' reports, the delivered-strain table and the runs' own
files (summary.json, timeseries.csv). Nothing here runs the engine.

    /usr/bin/python3 -m studies.campaign1.box_report [--size quick]

NDE three ways (W / p'0, W = int sigma' : d eps, Eq. 2.2), each at initial liquefaction (or at
the end of a run that did not liquefy, then marked as a bound):
- nominal: the measurement cube's stress against the nominal strain (the walls' F), as the
  thesis computes it; in the periodic cell the cell's stress against the cell's F;
- delivered: the cube's stress against the cube's delivered F (the product of the best-fit
  affine increments between outputs); in the periodic cell, where the particles follow the
  cell's F on average, the nominal value (the delivered-strain table gives the ratio);
- dissipation: the contact dissipation of the engine's energy bookkeeping (normal damping,
  sliding, rolling) per unit volume.
RNDE = NDE / NDE of SHV at the same e, boundary and size."""
from __future__ import annotations

import argparse
import json
import math
import re
import sys
from pathlib import Path

import numpy as np

from engine_ext.atomic_io import atomic_write_text

from studies.campaign1 import box_page, box_study, delivered, thesis_search
from studies.campaign1.thesis_specimen import THESIS_EDGE_M
from studies.core.parameters import THESIS
from studies.core.runner import read_columns

OUT = box_study.OUT
ESRR99_KPA = 1.0     # the measurement cube's p' below 1 kPa (ESRR 0.99): where the thesis's cube would read liquefaction
# the thesis's cycles to liquefaction, read off its appendix II figures (Fig. A.19-A.27) as
# windows, at e = 0.75 (issue 27's table)
THESIS_CYCLES_E075 = {"Rayleigh_RSN0": (12, 14), "Rayleigh_RSN0.25": (12, 14), "Rayleigh_RSN1": (12, 14),
                      "Rayleigh_RSN4": (19, 21), "Love_AR0.25": (71, 73), "Love_AR1": (60, 62), "Love_AR4": (65, 67),
                      "SHH": (76, 78), "SHV": (71, 73)}


read_series = read_columns      # the runner's one reader of its time series


def _tensor(c, prefix, suffix):
    n = len(c["t_s"])
    s = np.zeros((n, 3, 3))
    for name, i, j in (("xx", 0, 0), ("yy", 1, 1), ("zz", 2, 2), ("xy", 0, 1), ("yz", 1, 2), ("zx", 2, 0)):
        s[:, i, j] = s[:, j, i] = c[f"{prefix}{name}{suffix}"]
    return s


def nominal_F(c):
    n = len(c["t_s"])
    F = np.tile(np.eye(3), (n, 1, 1))
    F[:, 0, 0], F[:, 1, 1], F[:, 2, 2] = np.exp(-c["exx"]), np.exp(-c["eyy"]), np.exp(-c["ezz"])
    F[:, 1, 0], F[:, 1, 2], F[:, 0, 2] = c["gxy"], c["gyz"], c["gzx"]
    return F


def nde_three_ways(run_dir):
    """{nominal, delivered, dissipation, engine} NDE at the run's last output, and p'0 (kPa)."""
    run_dir = Path(run_dir)
    s = json.loads((run_dir / "summary.json").read_text())
    c = read_series(run_dir / "timeseries.csv")
    out = dict(engine=float(c["NDE"][-1]))
    if "p_cube9_kPa" in c:
        sig = _tensor(c, "s", "_cube9_kPa")
        p0 = float(c["p_cube9_kPa"][0])
        out["nominal"] = float(delivered.nde_from_rows(c["t_s"], sig, nominal_F(c), p0)[-1])
        Fd = np.stack([np.stack([c[f"Fdel_{i}{j}"] for j in range(3)], -1) for i in range(3)], -2)
        out["delivered"] = float(delivered.nde_from_rows(c["t_s"], sig, Fd, p0)[-1])
        out["dissipation"] = float(c["dissipated_J_m3"][-1] / (p0 * 1e3))
        out["p0_kPa"] = p0
    else:
        sig = _tensor(c, "s", "_kPa")
        p0 = float(c["p_kPa"][0])
        out["nominal"] = float(delivered.nde_from_rows(c["t_s"], sig, nominal_F(c), p0)[-1])
        out["delivered"] = out["nominal"]
        en = s.get("energy_J")
        if en:
            keys = ("dissipated_normal_J", "dissipated_sliding_J", "dissipated_rolling_J")
            D = sum(en["end"][k] - en["start"][k] for k in keys) / en["volume_m3"]
            out["dissipation"] = float(D / (p0 * 1e3))
        else:
            out["dissipation"] = None
        out["p0_kPa"] = p0
    pc = c.get("p_cube9_kPa", c["p_kPa"])
    k = np.nonzero(pc < ESRR99_KPA)[0]
    out["cycle_cube_below_1kPa"] = float(c["cycle"][k[0]]) if len(k) else None
    out["liquefied"] = bool(s["liquefied"])
    out["cycles"] = float(s["cycles_to_liquefaction"] if s["liquefied"] else s["cycles_run"])
    return out, s, c


def runs(size, missing=None):
    """The runs of this size with their time series; a run whose time series is not here (git
    keeps only the summaries) is listed in `missing` instead."""
    root = OUT / "runs"
    found = []
    for boundary, sub in (("six_walls", f"{size}_six_walls"), ("periodic", f"{size}_periodic"),
                          # SHV continued to 200 cycles (the same run as the 100-cycle one up to 100)
                          ("six_walls", f"{size}_six_walls_200"),
                          # the control: the periodic twin at the shear amplitude the box delivers
                          ("periodic_at_delivered_shear", f"{size}_periodic_delivered_amplitude"),
                          # the twin matched to the cube in K0 as well as e (studies.campaign1.k0_twin)
                          ("periodic_K0_matched", f"{size}_periodic_K0match"),
                          # other realisations of seed 0's recipe (box_study tables --tag _seeds)
                          *(("six_walls", s.name) for s in sorted(root.glob(f"{size}_six_walls_s[0-9]*")))):
        m = re.match(rf"{size}_six_walls_s(\d+)", sub)      # <size>_six_walls_s2, or _s2_200 (run on to 200 cycles)
        seed = int(m.group(1)) if m else 0
        for d in sorted((root / sub).glob("*/summary.json")):
            if not (d.parent / "timeseries.csv").is_file():
                if missing is not None:
                    missing.append(str(d.parent))
                continue
            nde, s, c = nde_three_ways(d.parent)
            found.append(dict(boundary=boundary, size=size, dir=str(d.parent.relative_to(OUT)), path=s["path"],
                              e_label=s["e"], n=int(s["n_particles"]), nde=nde, series=c, summary=s, seed=seed))
    return found


def with_rnde(found):
    out = []
    for r in found:
        # SHV's reference: the one that liquefied, else the one that ran longest
        shv = [x for x in found if x["boundary"] == r["boundary"] and x["e_label"] == r["e_label"]
               and x["seed"] == r["seed"] and x["path"] == "SHV"]
        ref = max(shv, key=lambda x: (x["nde"]["liquefied"], x["nde"]["cycles"]), default=None)
        rn = {}
        for way in ("nominal", "delivered", "dissipation"):
            a, b = r["nde"].get(way), None if ref is None else ref["nde"].get(way)
            rn[way] = a / b if a is not None and b and r["nde"]["liquefied"] else None
        r["rnde"] = rn
        # SHV's NDE where it stopped short of liquefaction is a lower bound of its NDE there
        r["rnde_bound"] = (None if ref is None or not r["nde"]["liquefied"] else
                           "exact" if ref["nde"]["liquefied"] else "upper bound: SHV did not liquefy")
        out.append(r)
    return out


def specimen_rows(size):
    rows = {}
    for label in box_study.box_specimens(size):
        rep = box_study.box_report(size, label)
        rg = rep["regions"]
        e = rep["recipe"]["e_label"]
        rows[f"{size}_{label}"] = dict(label=label, knob=rep["search"]["knob"],
            n=rg["box"]["n"], box_edge_m=rep["recipe"]["edge_m"], e_box=rg["box"]["e"], e_cube=rg["cube"]["e"],
            e_wall_layers=rg["wall_layers"]["e"], K0_cube=rg["cube"]["K0"], p_cube_kPa=rg["cube"]["p_kPa"],
            K0_box=rg["box"]["K0"], p_box_kPa=rg["box"]["p_kPa"],
            Z_cube=rg["cube"]["Z"], Zm_cube=rg["cube"]["Zm"], rattlers_cube=rg["cube"]["rattlers"],
            Phi_d_cube=rg["cube"]["Phi_d"], Z_box=rg["box"]["Z"], Zm_box=rg["box"]["Zm"],
            Z_wall_layers=rg["wall_layers"]["Z"], rattlers_wall_layers=rg["wall_layers"]["rattlers"],
            Phi_d_box=rg["box"]["Phi_d"], Phi_d_wall_layers=rg["wall_layers"]["Phi_d"],
            mu_rolling_compaction=rep["recipe"]["mu_rolling_compaction"],
            wall_speed_m_s=rep["compaction"]["wall_speed_m_s"],
            inertial_number_compaction=rep["compaction"]["inertial_number_at_100kPa"],
            bed_top_after_pour_m=rep["pour"]["bed_top_m"], search=rep["search"]["trials"],
            thesis_at_count_of=THESIS[1]["by_e"].get(e), e_profile=rep.get("e_profile"))
    return rows


CUTS_D = (1.0, 1.5, 2.0, 2.5)


def e_conversion(spec_row, e_whole=(0.79, 0.75), box_d=25.0):
    """The interior e of the thesis's 25 d box at its whole-box e, from this specimen's measured
    wall-layer profile instead of the default's chosen cut (studies.campaign1.config.WALL_LAYER):
    for each cut, the solid-fraction deficit of the layer within the cut against the interior
    beyond it (the profile's bins weighted by their volume in this box), carried to 25 d by
    config.interior_e_of_box. The spread over the cuts is the conversion's uncertainty."""
    from studies.campaign1.config import interior_e_of_box, periodic_e_for_thesis_box
    prof = spec_row.get("e_profile")
    if not prof:
        return None
    side = float(np.mean(prof["box_d"]))
    x = np.asarray(prof["distance_d"], float)
    phi = np.asarray(prof["solid_fraction"], float)
    h = 0.5 * float(prof["bin_d"])
    lo, hi = np.clip(x - h, 0, side / 2), np.clip(x + h, 0, side / 2)
    vol = (side - 2 * lo) ** 3 - (side - 2 * hi) ** 3          # each bin's shell volume in this box
    ok = np.isfinite(phi) & (vol > 0)
    out = {}
    for cut in CUTS_D:
        lay, inn = ok & (x < cut), ok & (x >= cut)
        f_layer = float(np.sum(phi[lay] * vol[lay]) / np.sum(vol[lay]))
        f_in = float(np.sum(phi[inn] * vol[inn]) / np.sum(vol[inn]))
        out[f"{cut:g}"] = dict(deficit=f_in - f_layer, e_interior_here=1 / f_in - 1,
                               e_interior_thesis_box={f"{e:g}": interior_e_of_box(e, f_in - f_layer, cut, box_d)
                                                      for e in e_whole})
    spread = {f"{e:g}": [min(v["e_interior_thesis_box"][f"{e:g}"] for v in out.values()),
                         max(v["e_interior_thesis_box"][f"{e:g}"] for v in out.values())] for e in e_whole}
    return dict(by_cut_d=out, range=spread, default_now={f"{e:g}": periodic_e_for_thesis_box(e) for e in e_whole},
                box_d=side, method="studies.campaign1.box_report.e_conversion")


def delivered_rows(size):
    p = OUT / f"delivered_{size}.json"
    if not p.is_file():
        return {}
    t = json.loads(p.read_text())
    out = {}
    for boundary, by_e in t.items():
        for e, by_path in by_e.items():
            for path, rec in by_path.items():
                last = rec["regions"]["cube9"][str(rec["cycles"])]
                out.setdefault(boundary, {}).setdefault(e, {})[path] = dict(
                    gamma_ratio=last["gamma_ratio"], eps_ratio=last["eps_ratio"],
                    components={k: v for k, v in last.items() if k in ("exx", "eyy", "ezz", "gxy", "gyz", "gzx")},
                    half_cube=rec["regions"]["half"][str(rec["cycles"])],
                    off_path=last["delivered_off_path"], p_end_of_cycle_kPa=rec["p_end_of_cycle_kPa"])
    return out


def figures(found, size):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    made = []
    seeds = found
    found = [r for r in found if r["seed"] == 0]          # the other seeds have their own figure (seed_figure)
    made += seed_figure(seeds, size)
    for e in sorted({r["e_label"] for r in found if r["boundary"] == "six_walls"}, reverse=True):
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.5), sharey=True)
        for ax, boundary in zip(axes, ("six_walls", "periodic")):
            for r in sorted(found, key=lambda x: box_study.PATHS.index(x["path"])):
                same_e = r["e_label"] == e if boundary == "six_walls" else True
                if not r["boundary"].startswith(boundary) or not same_e:
                    continue
                c = r["series"]
                p = c.get("p_cube9_kPa", c["p_kPa"])
                extra, ls = {"periodic_at_delivered_shear": (", gamma_SH 0.66 % (as delivered by the box)", "--"),
                             "periodic_K0_matched": (", K0 matched", ":")}.get(r["boundary"], ("", "-"))
                if r["boundary"] == "six_walls" and r["summary"]["cycles_run"] > 100.5:
                    extra = f", run on to {r['summary']['cycles_run']:.0f} cycles"
                ax.semilogy(c["cycle"], np.maximum(p, 1e-4), label=f"{r['path']} (e {r['e_label']:g}{extra})", lw=1,
                            ls=ls, color=f"C{box_study.PATHS.index(r['path'])}")
            ax.set_title(f"{boundary.replace('_', ' ')}" + (" (measurement cube)" if boundary == "six_walls" else
                                                            " (cell, the box cube's e)"))
            ax.set_xlabel("cycle")
            ax.grid(alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(fontsize=7)
            else:       # the reference size's periodic twins are not run yet
                ax.text(0.5, 0.5, "no runs yet", ha="center", va="center", transform=ax.transAxes)
        axes[0].set_ylabel("p' (kPa)")
        fig.suptitle(f"campaign 1, {size} size, thesis-way box specimen at e = {e:g} (whole box)")
        fig.tight_layout()
        name = f"p_vs_cycle_{size}_e{e:g}.png"
        fig.savefig(OUT / name, dpi=110)
        plt.close(fig)
        made.append(name)
    return made


def seed_figure(found, size):
    """The measurement cube's p' against cycles, one panel per seed of the box specimen's recipe."""
    seeds = sorted({r["seed"] for r in found if r["boundary"] == "six_walls"})
    if len(seeds) < 2:
        return []
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(seeds), figsize=(4.5 * len(seeds), 4), sharey=True, squeeze=False)
    longest = box_page.longest_runs([r for r in found if r["boundary"] == "six_walls"], lambda r: (r["seed"], r["path"]),
                                    cycles=lambda r: r["summary"]["cycles_run"])
    for ax, seed in zip(axes[0], seeds):
        for r in sorted(longest.values(), key=lambda x: box_study.PATHS.index(x["path"])):
            if r["seed"] != seed or r["path"] not in SEED_PATHS:
                continue
            c = r["series"]
            ax.semilogy(c["cycle"], np.maximum(c.get("p_cube9_kPa", c["p_kPa"]), 1e-4), lw=1,
                        label=f"{r['path']}" + (f" (to {r['summary']['cycles_run']:.0f})" if r['summary']['cycles_run'] > 100.5 else ""),
                        color=f"C{box_study.PATHS.index(r['path'])}")
        ax.set_title(f"seed {seed}")
        ax.set_xlabel("cycle")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("p' of the measurement cube (kPa)")
    fig.suptitle(f"campaign 1, {size} size, the box specimen's recipe (mu_r,c held) on three seeds")
    fig.tight_layout()
    name = f"p_vs_cycle_{size}_seeds.png"
    fig.savefig(OUT / name, dpi=110)
    plt.close(fig)
    return [name]


SEED_PATHS = ("SHV", "Love_AR1", "Rayleigh_RSN0", "Rayleigh_RSN1")


def seed_rows(rep):
    """Per seed of the box's quick recipe: the cube's p' at the start and N_L(SHV) / N_L(RSN 0),
    by the engine's criterion and by the cube's (a lower bound where SHV did not liquefy)."""
    def n(r):
        return r["cycles_to_liquefaction"] if r["liquefied"] else r["cycles_run"]
    by = {}
    for (seed, path), r in box_page.longest_runs([r for r in rep["runs"] if r["boundary"] == "six_walls"
                                                  and r["size"] == "quick"], lambda r: (r["seed"], r["path"])).items():
        by.setdefault(seed, {})[path] = r
    out = []
    for seed, paths in sorted(by.items()):
        if "SHV" not in paths or "Rayleigh_RSN0" not in paths:
            continue
        shv, rsn = paths["SHV"], paths["Rayleigh_RSN0"]
        spec = rep["specimens"].get(f"quick_{thesis_search.specimen_label(0.79, seed=seed)}", {})
        cube = (shv["cycle_cube_below_1kPa"] or shv["cycles_run"]) / rsn["cycle_cube_below_1kPa"] \
            if rsn["cycle_cube_below_1kPa"] else None
        out.append(dict(seed=seed, p_cube0_kPa=spec.get("p_cube_kPa"), K0_cube=spec.get("K0_cube"),
                        cycles={p: n(r) for p, r in paths.items()}, liquefied={p: r["liquefied"] for p, r in paths.items()},
                        ratio_engine=n(shv) / n(rsn), ratio_cube=cube,
                        bound="exact" if shv["liquefied"] else "lower bound: SHV did not liquefy"))
    return out


def specimen_figures(specimens):
    """e against the distance to the nearest wall, and the search's p' against mu_r,c."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    if not specimens:
        return []
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4.5))
    for label, r in specimens.items():
        prof = r.get("e_profile")
        if prof:
            a.plot(prof["distance_d"], prof["e"], "o-", ms=3, label=f"{label}: e_box {r['e_box']:.3f}")
        tr = sorted(r["search"], key=lambda t: (t["n"], t["mu_rolling_compaction"]))
        b.semilogy([t["mu_rolling_compaction"] for t in tr], [t["p_cube_kPa"] for t in tr], "o", label=label)
    a.axhline(0.79, color="k", ls=":", lw=0.8)
    a.axhline(0.75, color="k", ls="--", lw=0.8)
    a.set_xlabel("distance to the nearest wall (d)")
    a.set_ylabel("e (bin of 0.25 d, Monte-Carlo solid fraction)")
    a.set_ylim(0.3, 2.0)
    a.legend(fontsize=7)
    a.grid(alpha=0.3)
    b.axhline(100.0, color="k", ls=":")
    b.set_xlabel("mu_r during pour and compaction")
    b.set_ylabel("p' in the central 9/10 cube after relaxation (kPa)")
    b.legend(fontsize=7)
    b.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(OUT / "specimens.png", dpi=110)
    plt.close(fig)
    return ["specimens.png"]


def delivered_figure(dl, tag="quick_e0.79"):
    """Delivered-to-imposed ratios per path, the box beside the periodic cell."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    paths = [p for p in box_study.PATHS if any(tag in dl.get(b, {}).get(p, {}) for b in dl)]
    if not paths:
        return []
    fig, ax = plt.subplots(figsize=(11, 4.2))
    x = np.arange(len(paths))
    for k, (boundary, kind, off, col) in enumerate((("six_walls", "gamma_ratio", -0.3, "C0"),
                                                   ("six_walls", "eps_ratio", -0.1, "C1"),
                                                   ("periodic", "gamma_ratio", 0.1, "C2"),
                                                   ("periodic", "eps_ratio", 0.3, "C3"))):
        v = [(dl.get(boundary, {}).get(p, {}).get(tag) or {}).get(kind) for p in paths]
        ax.bar(x[[i for i, y in enumerate(v) if y is not None]] + off, [y for y in v if y is not None], 0.2,
               color=col, label=f"{boundary.replace('_', ' ')}: {'shear' if kind == 'gamma_ratio' else 'normal'}")
    ax.axhline(1.0, color="k", lw=0.8)
    ax.set_xticks(x)
    ax.set_xticklabels(paths, rotation=20, fontsize=8)
    ax.set_ylabel("delivered / imposed (9/10 cube, 2nd full cycle)")
    ax.set_title(f"strain delivered to the interior ({tag.replace('_', ', ')})")
    ax.legend(fontsize=8, ncol=4, loc="lower center")
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(OUT / "delivered.png", dpi=110)
    plt.close(fig)
    return ["delivered.png"]


def _f(x, fmt="{:.3f}"):
    return "-" if x is None else fmt.format(x)


def tables_md(rep):
    """The report's tables as markdown (tables.md): specimens, delivered strain, runs."""
    L = ["# Campaign 1 in the thesis's own specimen: the tables", "",
         "Written by `/usr/bin/python3 -m studies.campaign1.box_report` from report.json. Compression-positive; "
         "e of the cube and the wall layers by volume (Monte-Carlo), of the box exact.", "",
         "## Specimens", "",
         "| specimen | knob | n | edge (mm) | mu_r,c | e box | e cube | e wall layers | p' cube (kPa) | K0 cube | "
         "Z cube | Zm cube | rattlers cube | Phi_d cube | Z wall layers | thesis e, K0 |", "|" + "---|" * 16]
    for label, r in rep["specimens"].items():
        t = r.get("thesis_at_count_of") or {}
        L.append(f"| {label} | {r['knob']} | {r['n']} | {r['box_edge_m'] * 1e3:g} | {r['mu_rolling_compaction']:g} | "
                 f"{_f(r['e_box'], '{:.4f}')} | {_f(r['e_cube'])} | {_f(r['e_wall_layers'])} | {_f(r['p_cube_kPa'], '{:.1f}')} | "
                 f"{_f(r['K0_cube'])} | {_f(r['Z_cube'], '{:.2f}')} | {_f(r['Zm_cube'], '{:.2f}')} | "
                 f"{_f(r['rattlers_cube'])} | {_f(r['Phi_d_cube'])} | {_f(r['Z_wall_layers'], '{:.2f}')} | "
                 f"{t.get('e', '-')}, {t.get('K0', '-')} |")
    L += ["", "## Delivered strain (cube9: the central 9/10 cube; the second cycle at full amplitude, no ramp)", "",
          "| path | specimen | six walls: gamma ratio | six walls: eps ratio | periodic: gamma ratio | periodic: eps ratio |",
          "|---|---|---|---|---|---|"]
    dl = rep["delivered"]
    for path in box_study.PATHS:
        for tag in sorted({k for b in dl.values() for k in b.get(path, {}) if k not in ("gamma_ratio", "eps_ratio")}):
            w = dl.get("six_walls", {}).get(path, {}).get(tag, {})
            p = dl.get("periodic", {}).get(path, {}).get(tag, {})
            L.append(f"| {path} | {tag} | {_f(w.get('gamma_ratio'))} | {_f(w.get('eps_ratio'))} | "
                     f"{_f(p.get('gamma_ratio'))} | {_f(p.get('eps_ratio'))} |")
    L += ["", "## Runs: cycles to liquefaction and RNDE three ways", "",
          "Cycles: the engine's stop (the whole specimen's p' < 1e-3 kPa), or the cycles run; cube < 1 kPa: the first "
          "output at which the 9/10 cube's p' (the cell's, periodic) is below 1 kPa.", "",
          "| boundary | size | e | path | liquefied | cycles | cube < 1 kPa at | RNDE nominal | RNDE delivered | "
          "RNDE dissipation | thesis cycles (e = 0.75) |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in sorted(rep["runs"], key=lambda r: (r["boundary"], r["size"], r.get("seed", 0), -r["e_box"],
                                                box_study.PATHS.index(r["path"]))):
        th = THESIS_CYCLES_E075.get(r["path"])
        le = "<= " if r["rnde_kind"] and r["rnde_kind"].startswith("upper") and r["rnde_nominal"] is not None else ""
        L.append(f"| {box_page.run_where(r)} | {r['size']} | {r['e_box']:g} | {r['path']} | {r['liquefied']} | "
                 f"{_f(r['cycles_to_liquefaction'] if r['liquefied'] else r['cycles_run'], '{:.2f}')}"
                 f"{'' if r['liquefied'] else ' (not liquefied)'} | {_f(r['cycle_cube_below_1kPa'], '{:.2f}')} | {le}{_f(r['rnde_nominal'])} | {le}{_f(r['rnde_delivered'])} | "
                 f"{le}{_f(r['rnde_dissipation'])} | {'-' if th is None else f'{th[0]}-{th[1]}'} |")
    if rep.get("seeds"):
        L += ["", "## Seeds: the box specimen's quick recipe (mu_r,c = 0.003, lid x 50) on three seeds", "",
              "N_L: cycles to the engine's stop (or the cycles run, where a path did not liquefy); by the cube: the "
              "first output with the cube's p' below 1 kPa. The ratio is a lower bound where SHV did not liquefy.", "",
              "| seed | p' cube at start (kPa) | K0 cube | " + " | ".join(f"N_L {p}" for p in SEED_PATHS)
              + " | N_L(SHV) / N_L(RSN 0) | by the cube | |", "|" + "---|" * (len(SEED_PATHS) + 6)]
        for r in rep["seeds"]:
            cyc = [("-" if p not in r["cycles"] else f"{r['cycles'][p]:.1f}" + ("" if r["liquefied"][p] else " (not)"))
                   for p in SEED_PATHS]
            L.append(f"| {r['seed']} | {_f(r['p_cube0_kPa'], '{:.1f}')} | {_f(r['K0_cube'])} | " + " | ".join(cyc)
                     + f" | {_f(r['ratio_engine'], '{:.2f}')} | {_f(r['ratio_cube'], '{:.2f}')} | {r['bound']} |")
    return "\n".join(L) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(prog="studies.campaign1.box_report", description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", nargs="+", default=["quick", "reference"])
    a = ap.parse_args(argv)
    rep = dict(specimens={}, delivered={}, runs=[], thesis_cycles_e075=THESIS_CYCLES_E075,
               thesis_box_edge_m=THESIS_EDGE_M, conventions="compression-positive; kPa; NDE = W / p'0 (Eq. 2.2)",
               figures=[])
    for size in a.size:
        for k, row in specimen_rows(size).items():
            row["e_conversion"] = e_conversion(row)
            rep["specimens"][k] = row
        for boundary, by_e in delivered_rows(size).items():
            for e, by_path in by_e.items():
                for path, d in by_path.items():
                    rep["delivered"].setdefault(boundary, {}).setdefault(path, {})[f"{size}_{e}"] = d
        missing = []
        found = with_rnde(runs(size, missing))
        if missing:
            print(f"[box report] {len(missing)} runs have no time series here (git keeps only their summaries; "
                  f"rerun them to rebuild): {OUT / 'report.json'} is left as it is", flush=True)
            if (OUT / "report.json").is_file():     # the page still follows the committed data
                print(f"[box report] {box_page.write(json.loads((OUT / 'report.json').read_text()), OUT)}", flush=True)
            return 0
        for r in found:
            rep["runs"].append(dict(boundary=r["boundary"], seed=r["seed"], size=size, n=r["n"], e_box=r["e_label"],
                                    path=r["path"],
                                    dir=r["dir"], liquefied=r["nde"]["liquefied"],
                                    cycles_to_liquefaction=r["nde"]["cycles"] if r["nde"]["liquefied"] else None,
                                    cycles_run=r["summary"]["cycles_run"],
                                    cycle_cube_below_1kPa=r["nde"]["cycle_cube_below_1kPa"],
                                    nde={k: r["nde"].get(k) for k in ("nominal", "delivered", "dissipation", "engine")},
                                    rnde_nominal=r["rnde"]["nominal"], rnde_delivered=r["rnde"]["delivered"],
                                    rnde_dissipation=r["rnde"]["dissipation"], rnde_kind=r["rnde_bound"]))
        if found:
            rep["figures"] += figures(found, size)
    # the flat form of delivered[boundary][path]: the quick e = 0.79 entry where there is one
    for boundary, by_path in rep["delivered"].items():
        for path, by in by_path.items():
            first = by.get("quick_e0.79") or next(iter(by.values()))
            by["gamma_ratio"], by["eps_ratio"] = first["gamma_ratio"], first["eps_ratio"]
    rep["seeds"] = seed_rows(rep)
    OUT.mkdir(parents=True, exist_ok=True)
    rep["figures"] += specimen_figures(rep["specimens"]) + delivered_figure(rep["delivered"])
    atomic_write_text(OUT / "report.json", json.dumps(rep, indent=1, default=_json))
    atomic_write_text(OUT / "tables.md", tables_md(rep))
    box_page.write(rep, OUT)
    print(f"[box report] {OUT / 'report.json'}: {len(rep['specimens'])} specimens, {len(rep['runs'])} runs", flush=True)
    return 0


def _json(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    raise TypeError(type(x))


if __name__ == "__main__":
    sys.exit(main())
