"""Campaign 3's outputs: a branch's summary.json, README.md and figure; the campaign folder's
summary.json (the issue's keys), the C_r table beside the thesis's table 6.1 / 6.2 and the
campaign figures. Stresses in kPa, compression-positive; e between the walls."""
from __future__ import annotations

import json
import math

import numpy as np

from engine_ext import atomic_io
from studies.campaign2.figures import pyplot, save
from studies.campaign3 import config as C3
from studies.campaign3.analysis import envelope
from studies.campaign3.columns import COL


def _s(v, f="{:.4g}"):
    return "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f.format(v)


def write_branch(out, b, summ, rows, figures=True):
    atomic_io.atomic_write_text(out / "summary.json", json.dumps(summ, indent=1, default=float))
    lines = [f"# {b.title}", "", f"- start: sigma'_v {summ['sigma_v_start_kPa']:.4g} kPa, e0 {summ['e0']:.5f}, Zm "
             f"{summ['Zm_start']:.3f}; end: e {summ['e_final']:.5f}, Zm {summ['Zm_end']:.3f}, K0 {summ['K0_after']:.3f}",
             f"- Delta e {summ['delta_e']:.5f} = liquefied {summ['delta_e_liquefied']:.5f} + solidified "
             f"{summ['delta_e_solidified']:.5f}; solidified from {_s(summ['solidified_entry_kPa'])} kPa; C_r "
             f"{_s(summ['C_r'])}; E_s ~ sigma'_v^m, m = {_s(summ['m_exponent'], '{:.3f}')}",
             f"- D_c {summ['D_c_start']:.4f} -> {summ['D_c_end']:.4f}; stop {summ['stop']}, {summ['steps']} steps, "
             f"{summ['wall_time_s']:.0f} s", "", "Files: timeseries.csv (columns with units in its header), "
             "summary.json, reconsolidation.png."] + [f"- note: {n}" for n in summ["notes"]]
    atomic_io.atomic_write_text(out / "README.md", "\n".join(lines) + "\n")
    if figures:
        branch_figure(out, b.title, np.asarray(rows, dtype=float), summ)
    return summ


def branch_figure(out, title, R, summ):
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    raw = np.maximum(R[:, COL["sv_kPa"]], 1e-4)
    s = np.maximum(envelope(R[:, COL["sv_kPa"]]), 1e-4)     # the stress the specimen holds from then on
    ax[0].semilogx(raw, R[:, COL["e"]], lw=0.5, c="0.75", label="sigma'_v as measured")
    ax[0].semilogx(s, R[:, COL["e"]], lw=1.2, c="C0", label="its monotone envelope")
    if summ["solidified_entry_kPa"]:
        ax[0].axvline(summ["solidified_entry_kPa"], ls="--", c="k", lw=0.8, label="solidified from")
    ax[0].legend(fontsize=7)
    ax[0].set(xlabel="sigma'_v (kPa, region)", ylabel="e (between the walls)")
    ax[1].semilogx(s, R[:, COL["Zm"]], label="Zm")
    ax[1].set(xlabel="sigma'_v envelope (kPa)", ylabel="Zm")
    t = ax[1].twinx()
    t.semilogx(s, R[:, COL["unstable_frac"]], c="C3", label="(N0+N1)/N")
    t.set_ylabel("(N0 + N1) / N", color="C3")
    bins = summ["E_s_bins_kPa"]
    if bins:
        bx, by = np.asarray(bins).T
        ax[2].loglog(bx, by / 1e3, "o", ms=3, label="E_s (bins)")
        if summ["m_exponent"] is not None:
            xs = np.logspace(math.log10(summ["solidified_entry_kPa"] or bx.min()), math.log10(bx.max()), 20)
            ax[2].loglog(xs, 10 ** summ["fit_log10_A"] * xs ** summ["m_exponent"] / 1e3, "-", label="fit")
        ax[2].set(xlabel="sigma'_v (kPa)", ylabel="E_s = d sigma'_v / d eps_v (MPa)",
                  title=f"m = {_s(summ['m_exponent'], '{:.3f}')}")
    fig.suptitle(title, fontsize=8)
    save(plt, fig, out / "reconsolidation.png")


def campaign_summary(ccfg, stage, branches):
    """The campaign folder's summary.json (the issue's keys, and more); wall_time_s is the cyclic
    stage's and every branch's, summed."""
    main = [b for b in branches if C3.is_main_rate(ccfg, b["rate_per_s"])]
    wall_branches = sum(b["wall_time_s"] for b in branches)
    main.sort(key=lambda b: (b["k"] == "liq", b["k"] if b["k"] != "liq" else 0))
    liq = next((b for b in main if b["k"] == "liq"), None)
    fit = liq or (min(main, key=lambda b: b["sigma_v_start_kPa"]) if main else None)
    rec = stage["specimen_record"]
    keys = ("k", "sigma_v_start_kPa", "e0", "e_final", "C_r", "delta_e_liquefied", "delta_e_solidified", "K0_after",
            "Zm_start", "Zm_end", "delta_e", "log10_sigma_ratio", "solidified_entry_kPa", "m_exponent", "D_c_start",
            "D_c_end", "unstable_start", "unstable_end", "unstable_max", "Z_by_class_start", "Z_by_class_end",
            "eps_v_final", "stop", "wall_time_s", "I_at_1kPa", "I_at_0p1kPa")
    return dict(
        specimen=ccfg["specimen"], mode=ccfg["mode"], label=ccfg["label"],
        sigma_v0_kPa=rec["sigma_v_cube_Pa"] / 1e3, cycle_of_liquefaction=stage["cycle_of_liquefaction"],
        cycles_run=stage["cycles_run"], wall_time_s=stage["wall_time_s"] + wall_branches,
        wall_time_cyclic_stage_s=stage["wall_time_s"], wall_time_branches_s=wall_branches,
        branches=[{k: b.get(k) for k in keys} for b in main],
        m_exponent=fit["m_exponent"] if fit else None, m_from_branch=fit["k"] if fit else None,
        solidified_entry_kPa=fit["solidified_entry_kPa"] if fit else None,
        rate_study=[{k: b.get(k) for k in ("k", "rate_per_s", "delta_e", "delta_e_liquefied", "delta_e_solidified",
                                              "C_r", "solidified_entry_kPa", "m_exponent", "K0_after", "Zm_end",
                                              "wall_time_s")} for b in sorted(branches, key=lambda b: (str(b["k"]),
                                                                                                     b["rate_per_s"]))],
        specimen_record=rec, Z_by_class_before_shear=stage.get("Z_by_class_start"),
        sv_end_of_cycle_kPa=stage["sv_end_of_cycle_kPa"], thesis=C3.THESIS[ccfg["specimen"]],
        config=ccfg, notes=ccfg["notes"],
        conventions="compression-positive stresses in kPa; e between the walls; sigma'_v of the measurement region")


def cr_table(summ):
    """Markdown: this run's C_r beside the thesis's table 6.1 (mono) / 6.2 (poly)."""
    th = {r[0]: r for r in summ["thesis"]["table"]}
    t = "6.1" if summ["specimen"] == "mono" else "6.2"
    out = [f"| after | e0 - e (thesis {t}) | this run | log10(s'v0/s'v) thesis | this run | C_r thesis | this run | "
           "s'v start (kPa) | liquefied / solidified De |", "|---|---|---|---|---|---|---|---|---|"]
    ks = sorted({b["k"] for b in summ["branches"] if b["k"] != "liq"} | set(th))
    by = {b["k"]: b for b in summ["branches"]}
    for k in ks + (["liq"] if "liq" in by else []):
        b, r = by.get(k), th.get(k)
        name = "liquefaction" if k == "liq" else f"{k} cycle{'s' if k != 1 else ''}"
        out.append(f"| {name} | {_s(r[1] if r else None, '{:.5f}')} | {_s(b['delta_e'] if b else None, '{:.5f}')} | "
                   f"{_s(r[2] if r else None, '{:.3f}')} | {_s(b['log10_sigma_ratio'] if b else None, '{:.3f}')} | "
                   f"{_s(r[3] if r else None)} | {_s(b['C_r'] if b else None)} | "
                   f"{_s(b['sigma_v_start_kPa'] if b else None)} | "
                   + (f"{b['delta_e_liquefied']:.5f} / {b['delta_e_solidified']:.5f} |" if b else "– |"))
    return "\n".join(out)


def at_thesis_stress(summ):
    """Markdown: this run's Delta e and C_r interpolated (in log sigma'_v) at the thesis's stresses
    at the start of reconsolidation, the comparison at the same residual stress rather than the
    same cycle count."""
    b = sorted((x for x in summ["branches"] if x["C_r"] is not None and x["sigma_v_start_kPa"] > 0),
               key=lambda x: x["sigma_v_start_kPa"])
    if len(b) < 2:
        return ""
    ls = np.log10([x["sigma_v_start_kPa"] for x in b])
    s0 = summ["thesis"]["sigma_v0_kPa"]
    out = ["| thesis k | s'v start (kPa) | e0 - e thesis | this run | C_r thesis | this run |", "|---|---|---|---|---|---|"]
    for k, de, lr, cr in summ["thesis"]["table"]:
        s = s0 / 10 ** lr
        if not ls[0] <= math.log10(s) <= ls[-1]:
            out.append(f"| {k} | {s:.1f} | {de:.5f} | outside this run's range | {cr:.4f} | – |")
            continue
        de_r = float(np.interp(math.log10(s), ls, [x["delta_e"] for x in b]))
        cr_r = float(np.interp(math.log10(s), ls, [x["C_r"] for x in b]))
        out.append(f"| {k} | {s:.1f} | {de:.5f} | {de_r:.5f} | {cr:.4f} | {cr_r:.4f} |")
    return "\n".join(out)


def campaign_figure(out, summ, series):
    """e - log sigma'_v of every branch (main rate), and C_r against the residual stress."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    for k, R in series:
        s = np.maximum(envelope(R[:, COL["sv_kPa"]]), 1e-4)
        ax[0].semilogx(s, R[0, COL["e"]] - R[:, COL["e"]], lw=1, label=f"k = {k}")
        ax[1].semilogx(s, R[:, COL["Zm"]], lw=1)
    ax[0].set(xlabel="sigma'_v, monotone envelope (kPa)", ylabel="e0 - e",
              title=f"{summ['label']}: reconsolidation branches")
    if series:
        ax[0].legend(fontsize=7)
    ax[1].set(xlabel="sigma'_v (kPa)", ylabel="Zm")
    b = [x for x in summ["branches"] if x["C_r"] is not None]
    if b:
        ax[2].plot([x["sigma_v_start_kPa"] for x in b], [x["C_r"] for x in b], "o-", label="this run")
    th = summ["thesis"]
    s0 = th["sigma_v0_kPa"]
    ax[2].plot([s0 / 10 ** r[2] for r in th["table"]], [r[3] for r in th["table"]], "s--", label="thesis")
    ax[2].set(xlabel="sigma'_v at the start (kPa)", ylabel="C_r")
    ax[2].legend(fontsize=8)
    save(plt, fig, out / "campaign.png")
